#pragma once
/// @file
/// Real-time set-up of a thread a service owns: SCHED_FIFO, CPU affinity, locked memory, and
/// the PM QoS request that keeps idle CPUs out of deep sleep states (/dev/cpu_dma_latency, as
/// cyclictest uses it). Each step fails softly: the caller gets what did not work, to warn
/// once, and the loop runs on without it.

#include <dirent.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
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
inline void leave_real_time() noexcept;

/// May this process put a thread back into SCHED_FIFO `priority` after leaving it? Root,
/// CAP_SYS_NICE in the effective set, or RLIMIT_RTPRIO at least `priority`.
inline bool may_regain_fifo(int priority) noexcept {
  if (::geteuid() == 0) return true;
  rlimit r{};
  if (::getrlimit(RLIMIT_RTPRIO, &r) == 0 && (r.rlim_cur == RLIM_INFINITY || r.rlim_cur >= static_cast<rlim_t>(priority)))
    return true;
  FILE* f = std::fopen("/proc/self/status", "r");
  if (!f) return false;
  char line[128];
  unsigned long long eff = 0;
  bool found = false;
  while (!found && std::fgets(line, sizeof line, f)) found = std::sscanf(line, "CapEff: %llx", &eff) == 1;
  std::fclose(f);
  return found && (eff >> 23 & 1ULL);  // CAP_SYS_NICE is capability 23
}

/// The nice value of a start-up at normal priority (DeferredRealtime): the highest, so that
/// the start-up takes its CPU from every ordinary task but not from the kernel's workers, which
/// a waking sleeper's credit lets preempt it at once. It also marks the threads to return.
inline constexpr int kStartUpNice = -20;

/// A service started under SCHED_FIFO or SCHED_RR (launch.sh, the systemd units and the tests
/// start it with chrt) computes its start-up at normal priority: the config, the law's design,
/// the region, the rider's schedule, the backend. A real-time task that computes for tens of
/// ms holds every SCHED_OTHER task of its CPU off, the kernel's workers among them, and those
/// carry a serial line's bytes (a pty's or a USB adapter's: flush_to_ldisc, on events_unbound):
/// a controller restarting at SCHED_FIFO held the motor board's frames off for 5 ms and more,
/// a dead board by the bridge's rule (the serial soak, docs/faults.md). At nice -20 the
/// start-up takes its CPU from every ordinary task, and a kernel worker, woken with a
/// sleeper's credit, preempts it at once.
///
/// The constructor (the main thread, before any other thread) drops to SCHED_OTHER at
/// kStartUpNice; the threads made meanwhile inherit that. resume() gives every thread of the
/// process still at SCHED_OTHER and kStartUpNice the policy and priority the process started
/// with, and its nice back; a thread that set its own class (a loop thread at --rt-priority)
/// or left the real-time class for good (leave_real_time: the log and event writers) keeps
/// what it has. A service resumes before it makes its DDS participant (service::Runtime::
/// ready): a participant made at normal priority and then resumed found its peers' endpoints
/// ~75 ms late in 2 of 3 restarts (the restarted controller's first state 110-147 ms after its
/// main() began, 25 at FIFO; not understood), and making it takes ~7 ms. Nothing is deferred
/// when the thread is not real-time, when the process could not return to its class
/// (may_regain_fifo), or when it cannot take nice -20: the start-up runs in its class then.
class DeferredRealtime {
 public:
  DeferredRealtime() noexcept {
    sched_param sp{};
    const int policy = sched_getscheduler(0);
    if ((policy != SCHED_FIFO && policy != SCHED_RR) || sched_getparam(0, &sp) != 0) return;
    if (!may_regain_fifo(sp.sched_priority)) return;
    const pid_t tid = ::gettid();
    errno = 0;
    const int nice_before = ::getpriority(PRIO_PROCESS, static_cast<id_t>(tid));
    if (errno != 0) return;
    sched_param other{};
    if (sched_setscheduler(0, SCHED_OTHER, &other) != 0) return;
    if (::setpriority(PRIO_PROCESS, static_cast<id_t>(tid), kStartUpNice) != 0) {
      sched_setscheduler(0, policy, &sp);  // no nice -20 here: the start-up stays in its class
      return;
    }
    state().nice_before = nice_before;
    state().policy = policy;
    state().priority.store(sp.sched_priority);
  }
  DeferredRealtime(const DeferredRealtime&) = delete;
  DeferredRealtime& operator=(const DeferredRealtime&) = delete;

  /// The priority the start-up is deferring (0: none in effect), process-wide.
  static int active_priority() noexcept { return state().priority.load(); }
  /// The nice value the process had before (when one is in effect).
  static int nice_before() noexcept { return state().nice_before; }
  /// Is the calling thread at the start-up's normal priority (SCHED_OTHER, kStartUpNice)?
  static bool this_thread_deferred() noexcept {
    if (active_priority() == 0 || sched_getscheduler(0) != SCHED_OTHER) return false;
    errno = 0;
    const int nice = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()));
    return errno == 0 && nice == kStartUpNice;
  }

  /// Every thread at the start-up's normal priority back to the start's policy and priority.
  /// Returns how many threads it could not set (0: all, or nothing was deferred).
  /// The deferral stays in effect while it scans (a writer leaving the class meanwhile sees it),
  /// and it scans again while a pass found a thread to set: one made during the pass by a
  /// thread not yet set.
  int resume() noexcept {
    const int priority = state().priority.load();
    if (priority == 0) return 0;
    int failed = 0;
    for (int pass = 0, set = 1; set > 0 && pass < 4; ++pass) {
      set = 0;
      DIR* d = opendir("/proc/self/task");
      if (!d) break;
      while (const dirent* e = readdir(d)) {
        const pid_t tid = static_cast<pid_t>(std::atol(e->d_name));
        if (tid <= 0 || sched_getscheduler(tid) != SCHED_OTHER) continue;
        errno = 0;
        if (::getpriority(PRIO_PROCESS, static_cast<id_t>(tid)) != kStartUpNice || errno != 0) continue;
        sched_param sp{};
        sp.sched_priority = priority;
        ::setpriority(PRIO_PROCESS, static_cast<id_t>(tid), state().nice_before);
        const bool ok = sched_setscheduler(tid, state().policy, &sp) == 0;
        failed += !ok;
        set += ok;
      }
      closedir(d);
    }
    state().priority.store(0);
    return failed;
  }

 private:
  struct State {
    std::atomic<int> priority{0};
    int policy = SCHED_OTHER;
    int nice_before = 0;
  };
  static State& state() noexcept {
    static State s;
    return s;
  }
};

/// Takes the calling thread out of the real-time class (SCHED_OTHER, and during a deferred
/// start-up the process's nice from before it, so that DeferredRealtime::resume passes it by).
/// The nice first: a resume() running meanwhile either passes the thread by or has put it in
/// the class already, and the second step takes it out.
inline void leave_real_time() noexcept {
  if (DeferredRealtime::this_thread_deferred())
    ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), DeferredRealtime::nice_before());
  sched_param sp{};
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
}

/// The real-time class only where the loop's data goes (dds.housekeeping_normal). A service
/// started under SCHED_FIFO (chrt, a systemd unit) creates its DDS participant and endpoints
/// inside this scope: when `on`, the calling thread runs SCHED_OTHER meanwhile, so that the
/// threads Fast DDS creates then (its timed-event thread, which every sample with a deadline or
/// a liveliness lease wakes; the discovery and receive threads; the data-sharing listeners)
/// inherit normal scheduling, and the destructor gives the thread its class back. The threads
/// that deliver the loop's samples take the class back on their first one (FifoAdoption).
/// What it gains and costs (discovery at normal priority): docs/performance.md, "The round
/// trip taken apart". Nothing is done when off, when the thread is not real-time, or when the
/// process could not return to the class (may_regain_fifo). (One priority below instead of
/// SCHED_OTHER gained nothing: a real-time wake-up of a sleeping vCPU is the cost, not the order.)
class HousekeepingScope {
 public:
  explicit HousekeepingScope(bool on) noexcept {
    if (!on || pthread_getschedparam(pthread_self(), &policy_, &param_) != 0) return;
    if ((policy_ != SCHED_FIFO && policy_ != SCHED_RR) || !may_regain_fifo(param_.sched_priority)) return;
    sched_param normal{};
    demoted_ = pthread_setschedparam(pthread_self(), SCHED_OTHER, &normal) == 0;
  }
  ~HousekeepingScope() { restore(); }
  HousekeepingScope(const HousekeepingScope&) = delete;
  HousekeepingScope& operator=(const HousekeepingScope&) = delete;
  /// Gives the thread its class back now (the destructor does otherwise); true when it has it.
  bool restore() noexcept {
    if (!demoted_) return true;
    demoted_ = false;
    restored_ = pthread_setschedparam(pthread_self(), policy_, &param_) == 0;
    return restored_;
  }
  /// The SCHED_FIFO priority the threads that deliver samples are to take back (0: the scope
  /// changed nothing, they keep the class they were created with).
  int fifo_priority() const noexcept { return demoted_ || restored_ ? param_.sched_priority : 0; }

 private:
  int policy_ = SCHED_OTHER;
  sched_param param_{};
  bool demoted_ = false, restored_ = false;
};

/// A listener's real-time set-up of the Fast DDS thread that calls it: applied the first time
/// each thread delivers (the thread id is cached per thread), allocation-free, for the control
/// path. The failures are SetupFailure bits, to word later.
class FifoAdoption {
 public:
  void set(const ThreadSetup& s) noexcept { setup_ = s; }
  /// On the delivering thread, at each sample: the set-up the first time this thread comes.
  /// True then (the caller may report the thread), false on every later sample.
  bool on_this_thread() noexcept {
    static thread_local const int tid = static_cast<int>(::gettid());
    if (tid_.load(std::memory_order_relaxed) == tid) return false;
    tid_.store(tid, std::memory_order_relaxed);
    if (setup_.fifo_priority > 0 || setup_.cpu >= 0) failures_.fetch_or(apply_to_this_thread_noexcept(setup_));
    return true;
  }
  int tid() const noexcept { return tid_.load(std::memory_order_relaxed); }
  unsigned failures() const noexcept { return failures_.load(); }
  const ThreadSetup& setup() const noexcept { return setup_; }

 private:
  ThreadSetup setup_{};
  std::atomic<int> tid_{0};
  std::atomic<unsigned> failures_{0};
};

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
