#pragma once
/// @file
/// A recording of the loop (an MCAP file of segway-bridge) read back as the loop's own types:
/// one plant run's states, in order, and the commands that answered them. For segway-replay
/// and for the analysis of a recorded run.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "segway.h"

namespace segway::recording {

/// One plant run (epoch) of a recording.
struct RecordedRun {
  std::string file;
  std::uint64_t plant_epoch = 0;
  std::vector<msg::PlantState> states;  ///< by seq, as recorded
  /// The recorded command of the controller in command for each state seq answered: the
  /// controller the plant named in its next state (its controller_id), else the first seen.
  std::map<std::uint64_t, msg::VoltageCommand> commands;
  std::vector<std::uint64_t> epochs;  ///< every plant epoch the file holds, in order of first state
  std::uint64_t missing = 0;          ///< seqs absent between this run's first and last state
};

/// Reads `path`: the channel of the states (topic segway/state or rt/segway/state, schema
/// segway::msg::PlantState, cdr) and of the commands, and one plant run: `epoch`, or the only
/// one the file holds.
/// @throws std::invalid_argument naming the file and what is wrong: not an MCAP file, truncated
/// or corrupt (the reader's message), no state channel (naming the channels there are), a
/// state that does not decode, no such epoch or several and none chosen (naming them), no state.
RecordedRun load(const std::string& path, std::optional<std::uint64_t> epoch = {});

/// "3dffd18f10352e38": an epoch as the summaries and the bridge write it.
std::string epoch_hex(std::uint64_t epoch);

}  // namespace segway::recording
