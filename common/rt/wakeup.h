#pragma once
/// @file
/// A wake-up from a DDS listener to the loop thread: a POSIX semaphore on CLOCK_MONOTONIC.
/// post() is async-signal-safe, never blocks and never allocates; wait_until() sleeps until
/// a post or a deadline. Many posts before a wait wake it once each, so the loop drains.

#include <semaphore.h>

#include <cerrno>
#include <cstdint>
#include <ctime>

namespace segway::rt {

class Wakeup {
 public:
  Wakeup() { sem_init(&sem_, 0, 0); }
  ~Wakeup() { sem_destroy(&sem_); }
  Wakeup(const Wakeup&) = delete;
  Wakeup& operator=(const Wakeup&) = delete;

  void post() noexcept { sem_post(&sem_); }

  /// Returns true when woken by a post, false at the deadline (CLOCK_MONOTONIC ns).
  bool wait_until(std::int64_t deadline_ns) noexcept {
    timespec ts{static_cast<time_t>(deadline_ns / 1000000000), static_cast<long>(deadline_ns % 1000000000)};
    for (;;) {
      if (sem_clockwait(&sem_, CLOCK_MONOTONIC, &ts) == 0) return true;
      if (errno != EINTR) return false;
    }
  }

  /// Forgets posts already made (returns how many).
  int drain() noexcept {
    int n = 0;
    while (sem_trywait(&sem_) == 0) ++n;
    return n;
  }

 private:
  sem_t sem_;
};

}  // namespace segway::rt
