// Baseline for the loop's round trip: a bare Fast DDS ping-pong between two processes with
// the loop's own types, topics, QoS family and deadlines, and no control work: the "ping"
// publishes a PlantState at a fixed rate (as the plant does), the "pong" answers each with a
// VoltageCommand echoing seq and stamp (as a controller does, from the listener), and the
// ping measures the round trip on arrival (as the plant's command listener does).
// deploy/bench.sh --loop runs it beside the real loop at the same rate and priority.
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "dds/participant.h"
#include "rt/latency_histogram.h"
#include "segway.h"
#include "segwayPubSubTypes.h"
#include "timing/periodic.h"

namespace sd = segway::dds;
namespace msg = segway::msg;
using segway::timing::monotonic_ns;

namespace {

class Pong final : public sd::CountingReaderListener {
 public:
  Pong() : CountingReaderListener(sd::kStateTopic, nullptr) {}
  sd::fdds::DataWriter* writer = nullptr;
  void on_data_available(sd::fdds::DataReader* reader) override {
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

class PingReader final : public sd::CountingReaderListener {
 public:
  PingReader() : CountingReaderListener(sd::kCommandTopic, nullptr), rtt(200000) {}
  segway::rt::LatencyHistogram rtt;
  std::atomic<std::uint64_t> answered{0};
  void on_data_available(sd::fdds::DataReader* reader) override {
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

int run_pong(int domain, const std::string& family, bool data_sharing, std::int64_t deadline_ns, double seconds) {
  sd::CountingWriterListener wl(sd::kCommandTopic, nullptr);
  Pong pong;
  sd::Participant p(domain, family, "pingpong-pong");
  p.set_data_sharing(data_sharing);
  auto* st = p.topic(sd::kStateTopic, sd::fdds::TypeSupport(new msg::PlantStatePubSubType()));
  auto* ct = p.topic(sd::kCommandTopic, sd::fdds::TypeSupport(new msg::VoltageCommandPubSubType()));
  pong.writer = p.writer(ct, "command.writer", &wl, deadline_ns);
  p.reader(st, "state.reader", &pong, deadline_ns);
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
  bool no_data_sharing = false;
  app.add_flag("--no-data-sharing", no_data_sharing, "data-sharing off (as dds.data_sharing: false)");
  CLI11_PARSE(app, argc, argv);
  try {
    sd::load_profiles(qos_file);
    sd::check_profiles(qos_file, family);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dds_pingpong: %s\n", e.what());
    return 2;
  }
  const auto period = static_cast<std::int64_t>(1e9 / rate);
  const std::int64_t deadline = period + 2000000;  // as loop.deadline_us defaults: period + 2 ms
  const pid_t child = fork();
  if (child == 0) _exit(run_pong(domain, family, !no_data_sharing, deadline, duration + 8));

  int rc = 0;
  {
    sd::CountingWriterListener wl(sd::kStateTopic, nullptr);
    PingReader pr;
    sd::Participant p(domain, family, "pingpong-ping");
    p.set_data_sharing(!no_data_sharing);
    auto* st = p.topic(sd::kStateTopic, sd::fdds::TypeSupport(new msg::PlantStatePubSubType()));
    auto* ct = p.topic(sd::kCommandTopic, sd::fdds::TypeSupport(new msg::VoltageCommandPubSubType()));
    auto* writer = p.writer(st, "state.writer", &wl, deadline);
    p.reader(ct, "command.reader", &pr, deadline);
    const std::int64_t give_up = monotonic_ns() + 10000000000LL;
    while ((wl.counters.matched.load() == 0 || pr.counters.matched.load() == 0) && monotonic_ns() < give_up)
      segway::timing::sleep_until_ns(monotonic_ns() + 5000000);
    segway::timing::sleep_until_ns(monotonic_ns() + 200000000);  // the pong sees us too
    msg::PlantState s{};
    segway::timing::PeriodicTimer timer(period);
    const long pings = std::lround(duration * rate);
    for (long k = 0; k < pings; ++k) {
      timer.wait();
      s.seq(static_cast<std::uint64_t>(k));
      s.stamp_ns(monotonic_ns());
      writer->write(&s);
    }
    segway::timing::sleep_until_ns(monotonic_ns() + 50000000);  // the last answers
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
    std::printf("]}\n");
    if (got == 0) rc = 1;
  }
  kill(child, SIGTERM);
  waitpid(child, nullptr, 0);
  return rc;
}
