#pragma once
/// @file
/// Periodic execution on CLOCK_MONOTONIC with absolute deadlines (no drift accumulates).

#include <cerrno>
#include <cstdint>
#include <ctime>

namespace segway::timing {

/// Monotonic time in nanoseconds.
inline std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// Wall-clock time (CLOCK_REALTIME) in nanoseconds since the Unix epoch: the time stamps of
/// what the field's tools show (MCAP log times, Foxglove's receive times), never for periods.
inline std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

/// Sleeps until an absolute CLOCK_MONOTONIC time (retries on EINTR only).
inline void sleep_until_ns(std::int64_t t_ns) {
  timespec ts{static_cast<time_t>(t_ns / 1'000'000'000), static_cast<long>(t_ns % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

/// Wakes every period at start + k·period. When the caller overruns, the missed wake-ups
/// are skipped (counted in overruns()) rather than fired in a burst.
class PeriodicTimer {
 public:
  explicit PeriodicTimer(std::int64_t period_ns, std::int64_t start_ns = monotonic_ns())
      : period_ns_(period_ns), next_ns_(start_ns + period_ns) {}

  /// Sleeps to the next deadline; returns its time.
  std::int64_t wait() {
    const std::int64_t now = monotonic_ns();
    if (now > next_ns_) {  // overran: skip to the next future deadline
      const std::int64_t missed = (now - next_ns_) / period_ns_ + 1;
      overruns_ += static_cast<std::uint64_t>(missed);
      next_ns_ += missed * period_ns_;
    }
    sleep_until_ns(next_ns_);
    const std::int64_t t = next_ns_;
    next_ns_ += period_ns_;
    return t;
  }
  std::uint64_t overruns() const { return overruns_; }

 private:
  std::int64_t period_ns_;
  std::int64_t next_ns_;
  std::uint64_t overruns_ = 0;
};

}  // namespace segway::timing
