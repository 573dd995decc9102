#pragma once
/// @file
/// A service started under SCHED_FIFO or SCHED_RR (launch.sh, the systemd units and the tests
/// start it with chrt) does its start-up at normal priority: the law's design, the region, the
/// DDS participant and its endpoints. A real-time task that computes for tens of ms holds off
/// every SCHED_OTHER task of its CPU, the kernel's per-CPU workers among them, and those carry
/// a serial line's bytes (a pty's or a USB adapter's): a controller restarting at SCHED_FIFO
/// held the motor board's frames off for 5 ms, a dead board by the bridge's rule (the serial
/// soak, docs/faults.md). resume() then gives every thread of the process that is still at
/// SCHED_OTHER the policy and priority the process started with; a thread that set its own
/// (a loop thread at --rt-priority) keeps it.

#include <dirent.h>
#include <sched.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cstdlib>

namespace segway::service {

class DeferredRealtime {
 public:
  /// Drops the calling (main) thread to SCHED_OTHER when it runs real-time; threads it creates
  /// from here inherit SCHED_OTHER.
  DeferredRealtime() noexcept {
    sched_param sp{};
    const int policy = sched_getscheduler(0);
    if ((policy != SCHED_FIFO && policy != SCHED_RR) || sched_getparam(0, &sp) != 0) return;
    policy_ = policy;
    priority_ = sp.sched_priority;
    sched_param other{};
    if (sched_setscheduler(0, SCHED_OTHER, &other) != 0) policy_ = -1;  // stays real-time: nothing to resume
  }
  DeferredRealtime(const DeferredRealtime&) = delete;
  DeferredRealtime& operator=(const DeferredRealtime&) = delete;

  /// True when the process started real-time and start-up ran at normal priority.
  bool deferred() const noexcept { return policy_ >= 0; }
  int priority() const noexcept { return priority_; }

  /// Every thread still at SCHED_OTHER back to the start's policy and priority. Returns how
  /// many threads it could not set (0: all, or nothing was deferred).
  int resume() noexcept {
    if (policy_ < 0) return 0;
    int failed = 0;
    if (DIR* d = opendir("/proc/self/task")) {
      while (const dirent* e = readdir(d)) {
        const pid_t tid = static_cast<pid_t>(std::atol(e->d_name));
        if (tid <= 0 || sched_getscheduler(tid) != SCHED_OTHER) continue;
        sched_param sp{};
        sp.sched_priority = priority_;
        failed += sched_setscheduler(tid, policy_, &sp) != 0;
      }
      closedir(d);
    }
    policy_ = -1;
    return failed;
  }

 private:
  int policy_ = -1;
  int priority_ = 0;
};

}  // namespace segway::service
