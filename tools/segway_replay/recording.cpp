#include "recording.h"

#include <algorithm>
#include <cstdio>
#include <stdexcept>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "mcap/mcap.h"
#include "segwayPubSubTypes.h"

namespace segway::recording {

namespace {

std::optional<std::uint16_t> find_channel(const mcap::Reader& r, const std::string& base, const std::string& schema) {
  for (const std::string& topic : {base, "rt/" + base}) {
    const auto id = r.channel_by_topic(topic);
    if (!id) continue;
    const mcap::Channel& c = r.channels().at(*id);
    const auto s = r.schemas().find(c.schema_id);
    if (c.message_encoding == "cdr" && s != r.schemas().end() && s->second.name == schema) return id;
  }
  return std::nullopt;
}

/// One type's samples from their CDR payloads, through one type support and one buffer for
/// every message (not a new pair for each).
template <class T, class PubSub>
class Decoder {
 public:
  bool operator()(const mcap::Message& m, T& out) {
    const auto size = static_cast<std::uint32_t>(m.data.size());
    if (payload_.max_size < size) payload_.reserve(size);
    std::copy(m.data.begin(), m.data.end(), reinterpret_cast<std::byte*>(payload_.data));
    payload_.length = size;
    payload_.pos = 0;
    return type_.deserialize(&payload_, &out);
  }

 private:
  PubSub type_;
  eprosima::fastrtps::rtps::SerializedPayload_t payload_;
};

}  // namespace

std::string epoch_hex(std::uint64_t epoch) {
  char b[17];
  std::snprintf(b, sizeof b, "%016llx", static_cast<unsigned long long>(epoch));
  return b;
}

RecordedRun load(const std::string& path, std::optional<std::uint64_t> epoch) {
  RecordedRun run;
  run.file = path;
  try {
    const mcap::Reader reader(path);
    const auto state_channel = find_channel(reader, "segway/state", "segway::msg::PlantState");
    if (!state_channel) {
      std::string there;
      for (const auto& [id, c] : reader.channels()) there += (there.empty() ? "" : ", ") + c.topic;
      throw std::invalid_argument(path + ": no segway/state channel of cdr segway::msg::PlantState (channels: " +
                                  (there.empty() ? "none" : there) + ")");
    }
    const auto command_channel = find_channel(reader, "segway/command", "segway::msg::VoltageCommand");
    std::map<std::uint64_t, std::vector<msg::PlantState>> by_epoch;
    std::vector<msg::VoltageCommand> commands;
    std::uint64_t bad = 0;
    Decoder<msg::PlantState, msg::PlantStatePubSubType> decode_state;
    Decoder<msg::VoltageCommand, msg::VoltageCommandPubSubType> decode_command;
    reader.for_each([&](const mcap::Message& m) {
      if (m.channel_id == *state_channel) {
        msg::PlantState s;
        if (!decode_state(m, s)) {
          ++bad;
          return;
        }
        if (!by_epoch.count(s.plant_epoch())) run.epochs.push_back(s.plant_epoch());
        by_epoch[s.plant_epoch()].push_back(s);
      } else if (command_channel && m.channel_id == *command_channel) {
        msg::VoltageCommand c;
        if (decode_command(m, c)) commands.push_back(c);
      }
    });
    if (bad) throw std::invalid_argument(path + ": " + std::to_string(bad) + " states do not decode as segway::msg::PlantState");
    if (by_epoch.empty()) throw std::invalid_argument(path + ": no state recorded");
    std::string all;
    for (std::uint64_t e : run.epochs) all += (all.empty() ? "" : ", ") + epoch_hex(e);
    if (epoch) {
      if (!by_epoch.count(*epoch))
        throw std::invalid_argument(path + ": no plant run of epoch " + epoch_hex(*epoch) + " (the file holds " + all + ")");
      run.plant_epoch = *epoch;
    } else if (by_epoch.size() > 1) {
      throw std::invalid_argument(path + ": " + std::to_string(by_epoch.size()) + " plant runs (" + all +
                                  "): choose one with --epoch");
    } else {
      run.plant_epoch = by_epoch.begin()->first;
    }
    run.states = std::move(by_epoch[run.plant_epoch]);
    std::sort(run.states.begin(), run.states.end(), [](const auto& a, const auto& b) { return a.seq() < b.seq(); });
    run.missing = run.states.back().seq() - run.states.front().seq() + 1 - run.states.size();
    // The controller in command for state k is the one the plant names in state k + 1.
    // A command answers this run's state when it echoes its seq and its stamp (commands carry
    // no epoch: the stamp tells another run's state of the same seq apart).
    std::map<std::uint64_t, std::uint32_t> in_command;
    std::map<std::uint64_t, std::int64_t> stamp;
    for (std::size_t i = 0; i < run.states.size(); ++i) {
      stamp[run.states[i].seq()] = run.states[i].stamp_ns();
      if (i + 1 < run.states.size()) in_command[run.states[i].seq()] = run.states[i + 1].controller_id();
    }
    for (const msg::VoltageCommand& c : commands) {
      const auto s_it = stamp.find(c.state_seq());
      if (s_it == stamp.end() || s_it->second != c.state_stamp_ns()) continue;
      const auto it = in_command.find(c.state_seq());
      const bool preferred = it != in_command.end() && it->second == c.controller_id();
      auto [slot, inserted] = run.commands.emplace(c.state_seq(), c);
      if (!inserted && preferred) slot->second = c;
    }
  } catch (const std::runtime_error& e) {  // mcap::FormatError is one
    throw std::invalid_argument(e.what());
  }
  return run;
}

}  // namespace segway::recording
