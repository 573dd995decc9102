#pragma once
/// @file
/// Real-time set-up of a thread a service owns: SCHED_FIFO, CPU affinity, locked memory, and
/// the PM QoS request that keeps idle CPUs out of deep sleep states (/dev/cpu_dma_latency, as
/// cyclictest uses it). Each step fails softly: the caller gets what did not work, to warn
/// once, and the loop runs on without it.

#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <string>

namespace segway::rt {

struct ThreadSetup {
  int fifo_priority = 0;  ///< SCHED_FIFO priority (0: leave the scheduling class alone)
  int cpu = -1;           ///< pin to this CPU (-1: any)
  bool lock_memory = false;  ///< mlockall(MCL_CURRENT | MCL_FUTURE)
};

/// Applies `s` to the calling thread. Returns what failed, in words ("" when all worked).
inline std::string apply_to_this_thread(const ThreadSetup& s) {
  std::string failed;
  auto note = [&](const std::string& what) { failed += (failed.empty() ? "" : "; ") + what; };
  if (s.fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = s.fifo_priority;
    if (const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); e != 0)
      note("SCHED_FIFO " + std::to_string(s.fifo_priority) + " not permitted (needs CAP_SYS_NICE)");
  }
  if (s.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(s.cpu, &set);
    if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) != 0) note("cannot pin to CPU " + std::to_string(s.cpu));
  }
  if (s.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) note("mlockall failed (page faults may delay the loop)");
  return failed;
}

/// A PM QoS request for the CPUs' wake-up latency, held while the object lives (the kernel
/// drops it when the file is closed). latency_us < 0: no request.
class CpuLatencyRequest {
 public:
  explicit CpuLatencyRequest(int latency_us) {
    if (latency_us < 0) return;
    fd_ = ::open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
    if (fd_ < 0) return;
    const std::int32_t v = latency_us;
    if (::write(fd_, &v, sizeof v) != static_cast<ssize_t>(sizeof v)) {
      ::close(fd_);
      fd_ = -1;
    }
  }
  ~CpuLatencyRequest() {
    if (fd_ >= 0) ::close(fd_);
  }
  CpuLatencyRequest(const CpuLatencyRequest&) = delete;
  CpuLatencyRequest& operator=(const CpuLatencyRequest&) = delete;
  /// True when the request is in force.
  bool active() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

}  // namespace segway::rt
