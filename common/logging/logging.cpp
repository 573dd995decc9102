#include "logging/logging.h"

#include <atomic>
#include <stdexcept>

#include <spdlog/async.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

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
  std::call_once(once, [] { spdlog::init_thread_pool(8192, 1); });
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
  spdlog::default_logger()->flush();
  spdlog::shutdown();
}

std::string json_escape(std::string_view s) {
  std::string out;
  out.reserve(s.size() + 8);
  for (const char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", c);
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out;
}

EventLog::EventLog(const std::string& process, const std::string& path) : process_(process) {
  if (path.empty()) return;
  ensure_thread_pool();
  static std::atomic<int> counter{0};
  auto sink = std::make_shared<spdlog::sinks::basic_file_sink_mt>(path, true);
  logger_ = std::make_shared<spdlog::async_logger>("events-" + process + "-" + std::to_string(counter++), sink,
                                                   spdlog::thread_pool(), spdlog::async_overflow_policy::block);
  logger_->set_pattern(R"({"t":"%Y-%m-%dT%H:%M:%S.%fZ",%v})", spdlog::pattern_time_type::utc);
  logger_->set_level(spdlog::level::info);
  logger_->flush_on(spdlog::level::info);
}

EventLog::~EventLog() { flush(); }

void EventLog::emit(std::string_view event, std::string_view fields_json) {
  if (!logger_) return;
  const std::int64_t mono = timing::monotonic_ns();
  if (fields_json.empty())
    logger_->info(R"("mono_ns":{},"process":"{}","event":"{}")", mono, process_, event);
  else
    logger_->info(R"("mono_ns":{},"process":"{}","event":"{}",{})", mono, process_, event, fields_json);
}

void EventLog::flush() {
  if (logger_) logger_->flush();
}

}  // namespace segway::logging
