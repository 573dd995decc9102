// Baseline for the loop's round trip: a bare Fast DDS ping-pong between two processes with
// the loop's own types, topics, QoS family and deadlines, and no control work: the "ping"
// publishes a PlantState at a fixed rate (as the plant does), the "pong" answers each with a
// VoltageCommand echoing seq and stamp (as a controller does, from the listener), and the
// ping measures the round trip on arrival (as the plant's command listener does).
// tools/dev/bench.sh --loop runs it beside the real loop at the same rate and priority;
// tools/dev/bench.sh --parts runs it once for each part of the round trip taken away or changed
// (--no-deadline, --liveliness, --data-sharing, --shm-transport, --waitset, --housekeeping), and it
// reports how often each process's threads were switched per round trip (from /proc): the
// wake-ups a round trip costs.
#include <dirent.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <map>
#include <optional>
#include <memory>
#include <string>
#include <thread>

#include <fastdds/dds/core/condition/GuardCondition.hpp>
#include <fastdds/dds/core/condition/WaitSet.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>

#include <CLI/CLI.hpp>

#include "dds/participant.h"
#include "rt/latency_histogram.h"
#include "rt/thread.h"
#include "segway.h"
#include "segwayPubSubTypes.h"
#include "timing/periodic.h"

namespace sd = segway::dds;
namespace msg = segway::msg;
using segway::timing::monotonic_ns;

namespace {

/// --housekeeping: what the threads that deliver samples take on their first one (as the
/// services' listeners do).
segway::rt::FifoAdoption g_adoption;

/// Answers each state with a command, from the listener or (waitset) from a thread of its own.
class Pong final : public sd::CountingReaderListener {
 public:
  Pong() : CountingReaderListener(sd::kStateTopic, nullptr) {}
  sd::fdds::DataWriter* writer = nullptr;
  void on_data_available(sd::fdds::DataReader* reader) override { take(reader); }
  void take(sd::fdds::DataReader* reader) {
    g_adoption.on_this_thread();
    sd::fdds::SampleInfo info;
    while (reader->read_next_sample(&state_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      command_.voltage(0.0);
      command_.state_seq(state_.seq());
      command_.state_stamp_ns(state_.stamp_ns());
      command_.command_seq(command_.command_seq() + 1);
      command_.controller_id(1);
      if (writer) writer->write(&command_);
    }
  }

 private:
  msg::PlantState state_{};
  msg::VoltageCommand command_{};
};

/// A thread that waits on a reader's data_available and hands it to `take` (as the
/// controller's dispatch=waitset does); stopped by a GuardCondition.
class WaitLoop {
 public:
  template <class Take>
  WaitLoop(sd::fdds::DataReader* reader, Take take) {
    auto& condition = reader->get_statuscondition();
    condition.set_enabled_statuses(sd::fdds::StatusMask::data_available());
    waitset_.attach_condition(condition);
    waitset_.attach_condition(stop_);
    thread_ = std::thread([this, reader, take] {
      sd::fdds::ConditionSeq active;
      active.reserve(4);
      const eprosima::fastrtps::Duration_t forever(eprosima::fastrtps::c_TimeInfinite);
      while (!stopping_.load()) {
        if (waitset_.wait(active, forever) == ReturnCode_t::RETCODE_OK && !stopping_.load()) take(reader);
      }
    });
  }
  ~WaitLoop() {
    stopping_.store(true);
    stop_.set_trigger_value(true);
    thread_.join();
  }
  WaitLoop(const WaitLoop&) = delete;
  WaitLoop& operator=(const WaitLoop&) = delete;

 private:
  sd::fdds::WaitSet waitset_;
  sd::fdds::GuardCondition stop_;
  std::atomic<bool> stopping_{false};
  std::thread thread_;
};

/// The parts of the round trip a run leaves out or changes.
struct Parts {
  bool deadline = true, data_sharing = false, shm_transport = false;
  /// profile: the family's (since 2026-12-24 none on the state and command topics); none:
  /// AUTOMATIC, infinite lease; manual: MANUAL_BY_TOPIC, 100 ms (the loop's until then);
  /// automatic: AUTOMATIC, 100 ms.
  std::string liveliness = "profile";
  bool housekeeping = false;
  bool waitset_ping = false, waitset_pong = false;
};

sd::QosOverrides overrides(const Parts& parts) {
  sd::QosOverrides o;
  if (parts.liveliness != "profile") {
    const bool automatic = parts.liveliness != "manual";
    const auto lease = parts.liveliness == "none" ? eprosima::fastrtps::c_TimeInfinite : sd::duration_ns(100'000'000);
    // Manual: every write asserts it. Automatic: Fast DDS asserts it from a timer (it wants the
    // announcement period under the lease). Either way a finite lease re-arms the reader's timer
    // on every sample received.
    auto both = [automatic, lease](auto& q) {  // the writer's and the reader's
      q.liveliness().kind = automatic ? sd::fdds::AUTOMATIC_LIVELINESS_QOS : sd::fdds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
      q.liveliness().lease_duration = lease;
    };
    o.writer = [both, lease](sd::fdds::DataWriterQos& q) {
      both(q);
      q.liveliness().announcement_period =
          lease == eprosima::fastrtps::c_TimeInfinite ? lease : sd::duration_ns(lease.to_ns() / 4);
    };
    o.reader = both;
  }
  if (parts.shm_transport) {
    // User data over Fast DDS's shared-memory transport; discovery stays on loopback UDP.
    o.participant = [](sd::fdds::DomainParticipantQos& q) {
      auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
      udp->interfaceWhiteList.emplace_back("127.0.0.1");
      q.transport().user_transports.clear();
      q.transport().user_transports.push_back(std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>());
      q.transport().user_transports.push_back(udp);
      q.transport().use_builtin_transports = false;
    };
  }
  return o;
}

/// Context switches (voluntary + involuntary) of every thread of a process, by thread id.
std::map<int, std::pair<std::string, long>> thread_switches(pid_t pid) {
  std::map<int, std::pair<std::string, long>> out;
  const std::string dir = "/proc/" + std::to_string(pid) + "/task";
  DIR* d = opendir(dir.c_str());
  if (!d) return out;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    FILE* f = std::fopen((dir + "/" + e->d_name + "/status").c_str(), "r");
    if (!f) continue;
    char line[256], name[64] = "?";
    long n = 0, v = 0;
    while (std::fgets(line, sizeof line, f)) {
      if (std::sscanf(line, "Name: %63s", name) == 1) continue;
      if (std::sscanf(line, "voluntary_ctxt_switches: %ld", &v) == 1) n += v;
      else if (std::sscanf(line, "nonvoluntary_ctxt_switches: %ld", &v) == 1) n += v;
    }
    std::fclose(f);
    out[std::atoi(e->d_name)] = {name, n};
  }
  closedir(d);
  return out;
}

/// {"total": switches per round trip, "threads": [per thread that switched at least once in
/// ten round trips]} between two snapshots.
std::string switches_json(const std::map<int, std::pair<std::string, long>>& a,
                          const std::map<int, std::pair<std::string, long>>& b, double round_trips, int main_tid) {
  std::string threads;
  double total = 0;
  for (const auto& [tid, v] : b) {
    const auto it = a.find(tid);
    const double per = double(v.second - (it == a.end() ? 0 : it->second.second)) / std::max(1.0, round_trips);
    total += per;
    if (per < 0.1) continue;
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s{\"tid\": %d, \"name\": \"%s\", \"main\": %s, \"per_round_trip\": %.2f}",
                  threads.empty() ? "" : ", ", tid, v.first.c_str(), tid == main_tid ? "true" : "false", per);
    threads += buf;
  }
  char head[64];
  std::snprintf(head, sizeof head, "{\"total\": %.2f, \"threads\": [", total);
  return head + threads + "]}";
}

class PingReader final : public sd::CountingReaderListener {
 public:
  PingReader() : CountingReaderListener(sd::kCommandTopic, nullptr), rtt(200000) {}
  segway::rt::LatencyHistogram rtt;
  std::atomic<std::uint64_t> answered{0};
  void on_data_available(sd::fdds::DataReader* reader) override { take(reader); }
  void take(sd::fdds::DataReader* reader) {
    g_adoption.on_this_thread();
    sd::fdds::SampleInfo info;
    while (reader->read_next_sample(&command_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      rtt.record(monotonic_ns() - command_.state_stamp_ns());
      ++answered;
    }
  }

 private:
  msg::VoltageCommand command_{};
};

/// A reader's status mask: all, or all but data_available when a WaitSet serves its data.
sd::fdds::StatusMask mask_for(bool waitset) {
  sd::fdds::StatusMask m = sd::fdds::StatusMask::all();
  if (waitset) m >> sd::fdds::StatusMask::data_available();
  return m;
}

int run_pong(int domain, const std::string& family, const Parts& parts, std::int64_t deadline_ns, double seconds) {
  sd::CountingWriterListener wl(sd::kCommandTopic, nullptr);
  Pong pong;
  std::optional<segway::rt::HousekeepingScope> normal;
  if (parts.housekeeping) normal.emplace(true);
  if (normal) g_adoption.set({normal->fifo_priority(), -1, false});
  sd::Participant p(domain, family, "pingpong-pong", {}, overrides(parts));
  p.set_data_sharing(parts.data_sharing);
  auto* st = p.topic(sd::kStateTopic, sd::fdds::TypeSupport(new msg::PlantStatePubSubType()));
  auto* ct = p.topic(sd::kCommandTopic, sd::fdds::TypeSupport(new msg::VoltageCommandPubSubType()));
  pong.writer = p.writer(ct, "command.writer", &wl, deadline_ns);
  auto* reader = p.reader(st, "state.reader", &pong, deadline_ns, mask_for(parts.waitset_pong));
  normal.reset();
  std::unique_ptr<WaitLoop> loop;
  if (parts.waitset_pong) loop = std::make_unique<WaitLoop>(reader, [&pong](sd::fdds::DataReader* r) { pong.take(r); });
  const std::int64_t until = monotonic_ns() + static_cast<std::int64_t>(seconds * 1e9);
  while (monotonic_ns() < until) segway::timing::sleep_until_ns(monotonic_ns() + 20000000);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"dds_pingpong: a bare Fast DDS ping-pong with the loop's types and QoS (the loop's baseline)"};
  double rate = 1000, duration = 10;
  int domain = 230;
  std::string qos_file = "deploy/qos/segway_qos.xml", family = "default";
  app.add_option("--rate", rate, "pings per second")->check(CLI::Range(1.0, 100000.0))->capture_default_str();
  app.add_option("--duration", duration, "seconds of pings")->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--domain", domain, "DDS domain")->check(CLI::Range(0, 232))->capture_default_str();
  app.add_option("--qos-file", qos_file, "QoS XML")->capture_default_str();
  app.add_option("--qos-profile", family, "profile family")->capture_default_str();
  Parts parts;
  bool no_deadline = false;
  std::string waitset = "none";
  app.add_flag("--data-sharing", parts.data_sharing,
               "data-sharing on where the family's QoS allow (as dds.data_sharing: true; the loop's default is off)");
  app.add_flag("--no-deadline", no_deadline, "no deadline QoS on either side (the loop's: period + 2 ms)");
  app.add_option("--liveliness", parts.liveliness,
                 "the state and command topics' liveliness: profile (the family's: none since 2026-12-24), none "
                 "(AUTOMATIC, infinite lease), manual (MANUAL_BY_TOPIC, 100 ms lease: the loop's until then), "
                 "automatic (AUTOMATIC, 100 ms lease)")
      ->check(CLI::IsMember({"profile", "none", "manual", "automatic"}))
      ->capture_default_str();
  app.add_flag("--housekeeping", parts.housekeeping,
               "under SCHED_FIFO, as dds.housekeeping_normal: create the participant and endpoints at normal "
               "scheduling, so that Fast DDS's threads inherit it, and give the real-time class back only to the "
               "threads that deliver samples, on their first one (rt::HousekeepingScope)");
  app.add_flag("--shm-transport", parts.shm_transport,
               "user data over Fast DDS's shared-memory transport instead of the profile's (discovery stays on UDP); "
               "with --data-sharing, the states still go by data-sharing");
  app.add_option("--waitset", waitset, "which side reads from a WaitSet thread instead of the listener")
      ->check(CLI::IsMember({"none", "ping", "pong", "both"}))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  parts.deadline = !no_deadline;
  parts.waitset_ping = waitset == "ping" || waitset == "both";
  parts.waitset_pong = waitset == "pong" || waitset == "both";
  try {
    sd::load_profiles(qos_file);
    sd::check_profiles(qos_file, family);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dds_pingpong: %s\n", e.what());
    return 2;
  }
  const auto period = static_cast<std::int64_t>(1e9 / rate);
  // as loop.deadline_us defaults: period + 2 ms; 0: none
  const std::int64_t deadline = parts.deadline ? period + 2000000 : 0;
  const pid_t child = fork();
  if (child == 0) _exit(run_pong(domain, family, parts, deadline, duration + 8));

  int rc = 0;
  {
    sd::CountingWriterListener wl(sd::kStateTopic, nullptr);
    PingReader pr;
    std::optional<segway::rt::HousekeepingScope> normal;
    if (parts.housekeeping) normal.emplace(true);
    if (normal) g_adoption.set({normal->fifo_priority(), -1, false});
    sd::Participant p(domain, family, "pingpong-ping", {}, overrides(parts));
    p.set_data_sharing(parts.data_sharing);
    auto* st = p.topic(sd::kStateTopic, sd::fdds::TypeSupport(new msg::PlantStatePubSubType()));
    auto* ct = p.topic(sd::kCommandTopic, sd::fdds::TypeSupport(new msg::VoltageCommandPubSubType()));
    auto* writer = p.writer(st, "state.writer", &wl, deadline);
    auto* reader = p.reader(ct, "command.reader", &pr, deadline, mask_for(parts.waitset_ping));
    normal.reset();
    std::unique_ptr<WaitLoop> loop;
    if (parts.waitset_ping) loop = std::make_unique<WaitLoop>(reader, [&pr](sd::fdds::DataReader* r) { pr.take(r); });
    const std::int64_t give_up = monotonic_ns() + 10000000000LL;
    while ((wl.counters.matched.load() == 0 || pr.counters.matched.load() == 0) && monotonic_ns() < give_up)
      segway::timing::sleep_until_ns(monotonic_ns() + 5000000);
    segway::timing::sleep_until_ns(monotonic_ns() + 200000000);  // the pong sees us too
    msg::PlantState s{};
    segway::timing::PeriodicTimer timer(period);
    const long pings = std::lround(duration * rate);
    const auto ping_before = thread_switches(getpid()), pong_before = thread_switches(child);
    for (long k = 0; k < pings; ++k) {
      timer.wait();
      s.seq(static_cast<std::uint64_t>(k));
      s.stamp_ns(monotonic_ns());
      writer->write(&s);
    }
    segway::timing::sleep_until_ns(monotonic_ns() + 50000000);  // the last answers
    const auto ping_after = thread_switches(getpid()), pong_after = thread_switches(child);
    const auto& h = pr.rtt;
    const auto n = static_cast<unsigned long long>(pings);
    const auto got = static_cast<unsigned long long>(pr.answered.load());
    std::printf("{\"rate_hz\": %.0f, \"family\": \"%s\", \"count\": %llu, \"answered\": %llu, \"lost\": %llu, "
                "\"p50_us\": %.1f, \"p90_us\": %.1f, \"p99_us\": %.1f, \"p999_us\": %.1f, \"max_us\": %.1f, "
                "\"overruns\": %llu, \"quantiles\": [",
                rate, family.c_str(), n, got, got < n ? n - got : 0ULL, h.quantile_us(0.5), h.quantile_us(0.9),
                h.quantile_us(0.99), h.quantile_us(0.999), h.max_us(), static_cast<unsigned long long>(timer.overruns()));
    const double qs[] = {0.001, 0.01, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99, 0.995, 0.999};
    for (std::size_t i = 0; i < sizeof qs / sizeof qs[0]; ++i)
      std::printf("%s[%g, %.1f]", i ? ", " : "", qs[i], h.count() ? h.quantile_us(qs[i]) : 0.0);
    const double rts = double(pr.answered.load());
    std::printf("], \"parts\": {\"deadline\": %s, \"liveliness\": \"%s\", \"data_sharing\": %s, \"shm_transport\": %s, "
                "\"waitset\": \"%s\", \"housekeeping\": %s}, \"switches\": {\"ping\": %s, \"pong\": %s}}\n",
                parts.deadline ? "true" : "false",
                parts.liveliness.c_str(), parts.data_sharing ? "true" : "false",
                parts.shm_transport ? "true" : "false", waitset.c_str(), parts.housekeeping ? "true" : "false",
                switches_json(ping_before, ping_after, rts, static_cast<int>(gettid())).c_str(),
                switches_json(pong_before, pong_after, rts, -1).c_str());
    if (got == 0) rc = 1;
  }
  kill(child, SIGTERM);
  waitpid(child, nullptr, 0);
  return rc;
}
