#pragma once
/// @file
/// Logging set-up (spdlog): an asynchronous console/file logger for the services, and an
/// asynchronous JSON-lines event log. Nothing here blocks the control path: records go to a
/// preallocated queue and a background thread writes them.

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>

#include <spdlog/spdlog.h>

#include "rt/mpsc_queue.h"

namespace segway::logging {

/// Parses "trace|debug|info|warn|error|critical|off".
/// @throws std::invalid_argument naming the level.
spdlog::level::level_enum parse_level(const std::string& level);

/// Creates the process's default logger, asynchronous, to stderr (and to log_file if given).
void setup(const std::string& name, const std::string& level, const std::string& log_file = "");

/// Flushes and stops the asynchronous loggers (call before exit).
void shutdown();

/// JSON-lines event log: one object per line with "t" (wall clock when written, ISO 8601
/// with µs), "mono_ns" (CLOCK_MONOTONIC when the event happened), "process", "event" and the
/// event's fields.
///
/// post() is for the control path and DDS listener threads: it copies the event into a
/// preallocated lock-free queue (no allocation, no lock; dropped and counted when full) and
/// a background thread writes it. emit() formats and hands over at once, for set-up code.
class EventLog {
 public:
  static constexpr std::size_t kMaxEvent = 32;    ///< longest event name (truncated beyond)
  static constexpr std::size_t kMaxFields = 216;  ///< longest fields text (truncated beyond)

  /// Empty path: events go nowhere (but are still counted by the caller).
  EventLog(const std::string& process, const std::string& path);
  ~EventLog();
  // Owns a writer thread that reads this object.
  EventLog(const EventLog&) = delete;
  EventLog& operator=(const EventLog&) = delete;

  /// fields_json: the rest of the object without braces, e.g. R"("topic":"x","count":3)".
  void emit(std::string_view event, std::string_view fields_json = {});
  /// Lock-free, allocation-free; any thread.
  void post(std::string_view event, std::string_view fields_json = {}) noexcept;
  /// Writes everything posted so far.
  void flush();
  std::uint64_t dropped() const { return queue_.dropped(); }

 private:
  struct Record {
    std::int64_t mono_ns;
    char event[kMaxEvent];
    char fields[kMaxFields];
  };
  void write(std::int64_t mono_ns, std::string_view event, std::string_view fields);
  void drain();

  std::string process_;
  std::shared_ptr<spdlog::logger> logger_;
  rt::MpscQueue<Record> queue_{1024};
  std::mutex drain_mutex_;
  std::atomic<bool> stop_{false};
  std::thread writer_;
};

/// Whether the n-th event of a kind (from 1) is written: the first 20, then one in every 1000,
/// so that a flood of bad input cannot flood the log (the counters count every one).
constexpr bool worth_reporting(std::uint64_t n) { return n <= 20 || n % 1000 == 0; }

/// Escapes a string for a JSON string literal (without the quotes).
std::string json_escape(std::string_view s);
/// json_escape into a fixed buffer, for listener threads: never allocates; what does not
/// fit is cut at a character boundary of the escaped text. Returns out.
const char* json_escape_to(char* out, std::size_t cap, std::string_view s) noexcept;

}  // namespace segway::logging
