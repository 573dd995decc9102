#pragma once
/// @file
/// Logging set-up (spdlog): an asynchronous console/file logger for the services, and an
/// asynchronous JSON-lines event log. Nothing here blocks the control path: records go to a
/// preallocated queue and a background thread writes them.

#include <memory>
#include <string>
#include <string_view>

#include <spdlog/spdlog.h>

namespace segway::logging {

/// Parses "trace|debug|info|warn|error|critical|off".
/// @throws std::invalid_argument naming the level.
spdlog::level::level_enum parse_level(const std::string& level);

/// Creates the process's default logger, asynchronous, to stderr (and to log_file if given).
void setup(const std::string& name, const std::string& level, const std::string& log_file = "");

/// Flushes and stops the asynchronous loggers (call before exit).
void shutdown();

/// JSON-lines event log: one object per line with "t" (wall clock, ISO 8601 with µs),
/// "mono_ns" (CLOCK_MONOTONIC), "process", "event" and the event's fields.
class EventLog {
 public:
  /// Empty path: events go nowhere (but are still counted by the caller).
  EventLog(const std::string& process, const std::string& path);
  ~EventLog();
  EventLog(const EventLog&) = delete;
  EventLog& operator=(const EventLog&) = delete;

  /// fields_json: the rest of the object without braces, e.g. R"("topic":"x","count":3)".
  void emit(std::string_view event, std::string_view fields_json = {});
  void flush();

 private:
  std::string process_;
  std::shared_ptr<spdlog::logger> logger_;
};

/// Escapes a string for a JSON string literal (without the quotes).
std::string json_escape(std::string_view s);

}  // namespace segway::logging
