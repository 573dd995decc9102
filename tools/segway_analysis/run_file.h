#pragma once
/// @file
/// A recorded run read for identification: segway-plant's telemetry.csv, or segway-bridge's
/// MCAP recording (run.mcap). Every refusal names the file and what is wrong.

#include <string>

#include "identify/identify.h"

namespace segway::identify {

/// `path`: a run directory (its telemetry.csv, else its run.mcap), a .csv or a .mcap file.
/// @throws std::invalid_argument: no such file, a directory with neither, a CSV without the
/// columns t, phi0, phi1, phi2, omega0, omega1, omega2 and u (naming the missing ones), a
/// field that is not a number (its line and column), a recording whose states skip a seq.
Run read_run(const std::string& path);

/// telemetry.csv of segway-plant (columns by name; rtt_us and flags when present).
Run read_telemetry(const std::string& path);

}  // namespace segway::identify
