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

/// What apply_to_this_thread_noexcept could not do, as bits.
enum SetupFailure : unsigned { kFifoFailed = 1u, kCpuFailed = 2u, kLockFailed = 4u };

/// Applies `s` to the calling thread without allocating (for a thread met on the control path,
/// such as the Fast DDS thread a listener runs on). Returns the SetupFailure bits.
inline unsigned apply_to_this_thread_noexcept(const ThreadSetup& s) noexcept {
  unsigned failed = 0;
  if (s.fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = s.fifo_priority;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) failed |= kFifoFailed;
  }
  if (s.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(s.cpu, &set);
    if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) != 0) failed |= kCpuFailed;
  }
  if (s.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0) failed |= kLockFailed;
  return failed;
}

/// The SetupFailure bits in words ("" when none).
inline std::string describe_setup_failures(unsigned failed, const ThreadSetup& s) {
  std::string out;
  auto note = [&](const std::string& what) { out += (out.empty() ? "" : "; ") + what; };
  if (failed & kFifoFailed) note("SCHED_FIFO " + std::to_string(s.fifo_priority) + " not permitted (needs CAP_SYS_NICE)");
  if (failed & kCpuFailed) note("cannot pin to CPU " + std::to_string(s.cpu));
  if (failed & kLockFailed) note("mlockall failed (page faults may delay the loop)");
  return out;
}

/// Applies `s` to the calling thread. Returns what failed, in words ("" when all worked).
inline std::string apply_to_this_thread(const ThreadSetup& s) {
  return describe_setup_failures(apply_to_this_thread_noexcept(s), s);
}

/// The calling thread's scheduling as the kernel has it: policy, priority and the CPU it runs on.
struct ThreadSched {
  int policy = SCHED_OTHER;
  int priority = 0;
  int cpu = -1;
  int allowed_cpus = 0;  ///< how many CPUs its affinity mask allows
};
inline ThreadSched this_thread_sched() noexcept {
  ThreadSched t;
  sched_param sp{};
  if (pthread_getschedparam(pthread_self(), &t.policy, &sp) == 0) t.priority = sp.sched_priority;
  t.cpu = sched_getcpu();
  cpu_set_t set;
  CPU_ZERO(&set);
  if (pthread_getaffinity_np(pthread_self(), sizeof set, &set) == 0) t.allowed_cpus = CPU_COUNT(&set);
  return t;
}

/// Takes the calling thread out of the real-time class (SCHED_OTHER, nice 0). For the helper
/// threads of a process started under chrt (log, event and telemetry writers): inheriting
/// SCHED_FIFO, a writer formatting a batch of rows held off the Fast DDS threads of the same
/// priority that receive the commands. Lowering needs no privilege.
inline void leave_real_time() noexcept {
  sched_param sp{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
}

/// Names the calling thread (at most 15 characters), as `top -H` and /proc/PID/task/TID/comm show it.
inline void name_this_thread(const char* name) noexcept { pthread_setname_np(pthread_self(), name); }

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
