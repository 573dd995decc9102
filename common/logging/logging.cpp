#include "logging/logging.h"

#include <algorithm>
#include <atomic>
#include <cstring>
#include <mutex>
#include <stdexcept>

#include <spdlog/async.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include "rt/thread.h"
#include "timing/periodic.h"

namespace segway::logging {

spdlog::level::level_enum parse_level(const std::string& level) {
  const auto l = spdlog::level::from_str(level);
  if (l == spdlog::level::off && level != "off")
    throw std::invalid_argument("--log-level: unknown level '" + level + "' (trace, debug, info, warn, error, critical, off)");
  return l;
}

namespace {
void ensure_thread_pool() {
  static std::once_flag once;
  // The pool's worker writes files: never in the real-time class a service may run in.
  std::call_once(once, [] { spdlog::init_thread_pool(8192, 1, [] {
      rt::name_this_thread("log");
      rt::leave_real_time();
    }); });
}
}  // namespace

void setup(const std::string& name, const std::string& level, const std::string& log_file) {
  const auto lvl = parse_level(level);
  ensure_thread_pool();
  std::vector<spdlog::sink_ptr> sinks;
  sinks.push_back(std::make_shared<spdlog::sinks::stderr_color_sink_mt>());
  if (!log_file.empty()) sinks.push_back(std::make_shared<spdlog::sinks::basic_file_sink_mt>(log_file, true));
  auto logger = std::make_shared<spdlog::async_logger>(name, sinks.begin(), sinks.end(), spdlog::thread_pool(),
                                                       spdlog::async_overflow_policy::overrun_oldest);
  logger->set_level(lvl);
  logger->set_pattern("%Y-%m-%dT%H:%M:%S.%f %n %^%l%$ %v");
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(logger);
}

void shutdown() {
  // Hold the logger while spdlog joins its thread pool: otherwise the pool's worker can drop
  // the last reference (inside an in-flight message) and destroy the logger on its own thread
  // while this one is still in spdlog::shutdown(). Destroyed here, after the join, the logger
  // dies on the thread that made it.
  std::shared_ptr<spdlog::logger> keep = spdlog::default_logger();
  keep->flush();
  spdlog::shutdown();
  keep.reset();
}

namespace {
/// The JSON escape of c into esc (at most 6 characters); returns its length.
std::size_t escape_char(char c, char (&esc)[8]) noexcept {
  switch (c) {
    case '"': esc[0] = '\\'; esc[1] = '"'; return 2;
    case '\\': esc[0] = '\\'; esc[1] = '\\'; return 2;
    case '\n': esc[0] = '\\'; esc[1] = 'n'; return 2;
    case '\t': esc[0] = '\\'; esc[1] = 't'; return 2;
    default:
      if (static_cast<unsigned char>(c) < 0x20) return static_cast<std::size_t>(std::snprintf(esc, sizeof esc, "\\u%04x", c));
      esc[0] = c;
      return 1;
  }
}
}  // namespace

std::string json_escape(std::string_view s) {
  std::string out;
  out.reserve(s.size() + 8);
  char esc[8];
  for (const char c : s) out.append(esc, escape_char(c, esc));
  return out;
}

const char* json_escape_to(char* out, std::size_t cap, std::string_view s) noexcept {
  if (cap == 0) return out;
  std::size_t n = 0;
  char esc[8];
  for (const char c : s) {
    const std::size_t len = escape_char(c, esc);
    if (n + len >= cap) break;
    std::memcpy(out + n, esc, len);
    n += len;
  }
  out[n] = '\0';
  return out;
}

EventLog::EventLog(const std::string& process, const std::string& path) : process_(process) {
  if (path.empty()) return;
  // Synchronous file logger: only the writer thread below (and emit() in set-up code) write
  // through it; the control path only posts to the lock-free queue.
  static std::atomic<int> counter{0};
  auto sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(path, true);
  logger_ = std::make_shared<spdlog::logger>("events-" + process + "-" + std::to_string(counter++), sink);
  logger_->set_pattern(R"({"t":"%Y-%m-%dT%H:%M:%S.%fZ",%v})", spdlog::pattern_time_type::utc);
  logger_->set_level(spdlog::level::info);
  writer_ = std::thread([this] {
    rt::name_this_thread("events");
    rt::leave_real_time();  // a file writer: not real-time work
    while (!stop_.load()) {
      drain();
      logger_->flush();
      timing::sleep_until_ns(timing::monotonic_ns() + 5000000);
    }
  });
}

EventLog::~EventLog() {
  stop_.store(true);
  if (writer_.joinable()) writer_.join();
  drain();
  if (logger_) logger_->flush();
}

void EventLog::write(std::int64_t mono_ns, std::string_view event, std::string_view fields) {
  if (fields.empty())
    logger_->info(R"("mono_ns":{},"process":"{}","event":"{}")", mono_ns, process_, event);
  else
    logger_->info(R"("mono_ns":{},"process":"{}","event":"{}",{})", mono_ns, process_, event, fields);
}

void EventLog::emit(std::string_view event, std::string_view fields_json) {
  if (logger_) write(timing::monotonic_ns(), event, fields_json);
}

void EventLog::post(std::string_view event, std::string_view fields_json) noexcept {
  if (!logger_) return;
  Record r;
  r.mono_ns = timing::monotonic_ns();
  // memcpy from the null data() of an empty view is undefined even for 0 bytes.
  const std::size_t ne = std::min(event.size(), kMaxEvent - 1);
  if (ne) std::memcpy(r.event, event.data(), ne);
  r.event[ne] = '\0';
  const std::size_t nf = std::min(fields_json.size(), kMaxFields - 1);
  if (nf) std::memcpy(r.fields, fields_json.data(), nf);
  r.fields[nf] = '\0';
  queue_.push(r);
}

void EventLog::drain() {
  // The queue has one consumer at a time: the writer thread, or flush(). Producers never
  // take this lock.
  const std::lock_guard<std::mutex> lock(drain_mutex_);
  Record r;
  while (queue_.pop(r)) write(r.mono_ns, r.event, r.fields);
}

void EventLog::flush() {
  if (!logger_) return;
  drain();
  logger_->flush();
}

}  // namespace segway::logging
