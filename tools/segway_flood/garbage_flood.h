#pragma once
/// @file
/// A flood of garbage on segway/command: NaN, 1e9 V, wrong echoes and an unlisted id, in turn,
/// everything the plant's command rules must reject (idl/README.md). Used by segway-flood (the
/// soak's fault) and by the flood case of tests/integration/test_faults.cpp.

#include <cstdint>
#include <functional>

namespace eprosima::fastdds::dds {
class DataWriter;
}

namespace segway::flood {

/// Writes garbage VoltageCommands with `writer` at `hz` until `stop()` is true: bursts of
/// hz/1000 samples every millisecond (the rate without a busy wait taking a core).
/// Returns how many it wrote.
std::uint64_t garbage_flood(eprosima::fastdds::dds::DataWriter* writer, double hz, const std::function<bool()>& stop);

}  // namespace segway::flood
