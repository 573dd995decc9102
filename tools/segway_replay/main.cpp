// segway-replay: a recorded run played back into a domain as its plant published it, so that any
// controller (another law, a changed build) answers the same states; --compare writes, per
// state, the recorded voltage beside the new answer: a regression check of a controller change
// against recorded runs.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <mutex>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "dds/participant.h"
#include "recording.h"
#include "service/runtime.h"
#include "timing/periodic.h"

namespace segway {
namespace {

/// The answers, by the seq they answer: the first answer of each state.
class AnswerListener : public dds::CountingReaderListener {
 public:
  AnswerListener(dds::EventSink events) : CountingReaderListener(dds::kCommandTopic, events) {}
  void on_data_available(dds::fdds::DataReader* reader) override {
    msg::VoltageCommand c;
    dds::fdds::SampleInfo info;
    while (reader->take_next_sample(&c, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      note_sample();
      std::lock_guard<std::mutex> lock(mutex_);
      answers_.emplace(c.state_seq(), c);
    }
  }
  bool answered(std::uint64_t seq) {
    std::lock_guard<std::mutex> lock(mutex_);
    return answers_.count(seq) != 0;
  }
  std::map<std::uint64_t, msg::VoltageCommand> answers() {
    std::lock_guard<std::mutex> lock(mutex_);
    return answers_;
  }

 private:
  std::mutex mutex_;
  std::map<std::uint64_t, msg::VoltageCommand> answers_;
};

}  // namespace
}  // namespace segway

int main(int argc, char** argv) {
  using namespace segway;
  service::Runtime runtime("replay",
                           "segway-replay: publishes a recorded run's states (an MCAP file of segway-bridge) into a "
                           "domain as its plant did, and compares the answers with the recorded voltages",
                           "plant");
  CLI::App& app = runtime.app();
  std::string file, speed = "1", compare, epoch_text;
  double match_timeout = 10, answer_timeout_ms = 100;
  app.add_option("file", file, "the recording (run.mcap)")->required();
  app.add_option("--speed", speed, "1: as recorded; N: N times faster; max: each state once the last is answered "
                                   "(or after --answer-timeout-ms)")
      ->capture_default_str();
  app.add_option("--epoch", epoch_text, "the plant run to replay (hex, as the bridge's summary names it; needed when "
                                        "the file holds several)");
  app.add_option("--compare", compare, "write seq, sim_time, recorded and replayed voltage per state to this CSV");
  app.add_option("--match-timeout", match_timeout, "wait this long for a controller [s]")
      ->check(CLI::PositiveNumber)->capture_default_str();
  app.add_option("--answer-timeout-ms", answer_timeout_ms, "--speed max: give up on a state's answer after this long")
      ->check(CLI::PositiveNumber)->capture_default_str();
  runtime.footer("The states go out as recorded (seq, stamp, epoch, digest), on the loop's state topic of this "
                 "config's naming; the controller answers them as a plant's. Exit codes: 0 served; 1 no_peer (no "
                 "controller matched) or error; 2 config_error (also: a file that is not a readable recording, has no "
                 "state channel, or not the plant run named).");
  recording::RecordedRun run;
  double factor = 1;
  runtime.check([&](const config::SegwayConfig&) {
    // strtod's and strtoull's number: the whole text, and in range.
    char* end = nullptr;
    auto whole = [&end](const std::string& text) {
      return !text.empty() && end == text.c_str() + text.size() && errno == 0;
    };
    errno = 0;
    factor = speed == "max" ? 0 : std::strtod(speed.c_str(), &end);
    if (speed != "max" && (!whole(speed) || !(factor > 0) || !std::isfinite(factor)))
      throw std::invalid_argument("--speed " + speed + ": a positive number or max");
    std::optional<std::uint64_t> epoch;
    if (!epoch_text.empty()) {
      errno = 0;
      epoch = std::strtoull(epoch_text.c_str(), &end, 16);
      if (!whole(epoch_text)) throw std::invalid_argument("--epoch " + epoch_text + ": not a hex number");
    }
    run = recording::load(file, epoch);
  });
  return runtime.run(argc, argv, [&](const config::SegwayConfig& cfg, logging::EventLog& events) {
    segway::dds::CountingWriterListener writer_listener(segway::dds::kStateTopic, &events);
    AnswerListener answers(&events);
    service::LoopEndpoints endpoints(cfg, runtime.process(), runtime.identity());
    auto* writer = endpoints.state_writer(&writer_listener);
    endpoints.command_reader(&answers);
    spdlog::info("segway-replay: {}: plant run {} with {} states (seq {}..{}), {} recorded answers; waiting for a "
                 "controller",
                 file, recording::epoch_hex(run.plant_epoch), run.states.size(), run.states.front().seq(),
                 run.states.back().seq(), run.commands.size());
    const std::int64_t wait_end = timing::monotonic_ns() + std::llround(match_timeout * 1e9);
    while ((writer_listener.counters.matched.load() == 0 || answers.counters.matched.load() == 0) &&
           !service::stop_requested() && timing::monotonic_ns() < wait_end)
      timing::sleep_until_ns(timing::monotonic_ns() + 10'000'000);
    service::RunResult result{service::Outcome::kServed, ""};
    std::uint64_t published = 0;
    if (writer_listener.counters.matched.load() == 0 || answers.counters.matched.load() == 0) {
      result = service::stop_requested() ? service::RunResult{service::Outcome::kStopped, "stopped before a controller matched"}
                                         : service::RunResult{service::Outcome::kNoPeer, "no controller matched within " +
                                                                                            std::to_string(match_timeout) + " s"};
    } else {
      timing::sleep_until_ns(timing::monotonic_ns() + 200'000'000);  // let the controller see us too
      const std::int64_t start = timing::monotonic_ns();
      const std::int64_t t0 = run.states.front().stamp_ns();
      for (msg::PlantState& s : run.states) {
        if (service::stop_requested()) break;
        if (factor > 0) {
          timing::sleep_until_ns(start + std::llround(double(s.stamp_ns() - t0) / factor));
        }
        writer->write(&s);
        ++published;
        if (factor == 0) {
          const std::int64_t give_up = timing::monotonic_ns() + std::llround(answer_timeout_ms * 1e6);
          while (!answers.answered(s.seq()) && timing::monotonic_ns() < give_up)
            timing::sleep_until_ns(timing::monotonic_ns() + 20'000);
        }
      }
      timing::sleep_until_ns(timing::monotonic_ns() + 100'000'000);  // the last answers
    }
    const auto got = answers.answers();
    std::uint64_t answered = 0, compared = 0;
    double max_diff = 0, sum_sq = 0;
    std::ofstream csv;
    if (!compare.empty()) {
      csv.open(compare);
      if (!csv) throw std::runtime_error("cannot write " + compare);
      csv << "seq,sim_time,recorded_voltage,replayed_voltage,difference,replayed_controller_id\n";
    }
    for (std::size_t i = 0; i < published; ++i) {
      const msg::PlantState& s = run.states[i];
      const auto a = got.find(s.seq());
      const auto r = run.commands.find(s.seq());
      if (a != got.end()) ++answered;
      const double recorded = r != run.commands.end() ? r->second.voltage() : NAN;
      const double replayed = a != got.end() ? a->second.voltage() : NAN;
      const double diff = replayed - recorded;
      if (std::isfinite(diff)) {
        ++compared;
        max_diff = std::max(max_diff, std::abs(diff));
        sum_sq += diff * diff;
      }
      if (csv.is_open()) {
        char line[256];
        std::snprintf(line, sizeof line, "%llu,%.17g,%.17g,%.17g,%.17g,%u\n", static_cast<unsigned long long>(s.seq()),
                      s.sim_time(), recorded, replayed, diff, a != got.end() ? a->second.controller_id() : 0u);
        csv << line;
      }
    }
    if (result.outcome == service::Outcome::kServed && answered == 0)
      result = {service::Outcome::kNoPeer, "no state was answered"};
    nlohmann::json j;
    service::write_common_fields(j, "replay", result, config::digest_hex(config::model_digest(cfg)), events.dropped());
    j["file"] = file;
    j["plant_epoch"] = recording::epoch_hex(run.plant_epoch);
    j["epochs_in_file"] = run.epochs.size();
    j["states_in_run"] = run.states.size();
    j["states_missing_in_recording"] = run.missing;
    j["states_published"] = published;
    j["states_answered"] = answered;
    j["recorded_answers"] = run.commands.size();
    j["compared"] = compared;
    j["max_abs_difference_v"] = compared ? nlohmann::json(max_diff) : nlohmann::json(nullptr);
    j["rms_difference_v"] = compared ? nlohmann::json(std::sqrt(sum_sq / double(compared))) : nlohmann::json(nullptr);
    j["speed"] = speed;
    spdlog::info("segway-replay: {} of {} states answered; against the recording: max |dU| {:.3g} V over {} states",
                 answered, published, max_diff, compared);
    return service::Ran{service::exit_code(result.outcome), j.dump(2) + "\n"};
  });
}
