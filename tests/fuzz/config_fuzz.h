#pragma once
/// @file
/// The config loader's fuzz target, shared by the libFuzzer entry point (config_fuzzer.cpp,
/// built with clang when SEGWAY_FUZZER=ON) and the generated-corpus test that CI runs
/// (tests/unit/test_config_fuzz.cpp). An input is YAML text, optionally followed by a line
/// "--set" and one key.path=value override per line.

#include <cstdlib>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

#include "config/config.h"

namespace segway::fuzz {

enum class Outcome { kAccepted, kRefused };

/// Loads the input. Anything but a value or a ConfigError whose message names its key is a
/// bug: it aborts (so libFuzzer and the test both see it).
inline Outcome check_config_input(std::string_view data) {
  std::string yaml(data);
  std::vector<std::string> sets;
  if (const auto at = yaml.find("\n--set\n"); at != std::string::npos) {
    std::string rest = yaml.substr(at + 7);
    yaml.resize(at);
    for (std::size_t b = 0; b <= rest.size();) {
      const auto e = rest.find('\n', b);
      const std::string line = rest.substr(b, e == std::string::npos ? std::string::npos : e - b);
      if (!line.empty()) sets.push_back(line);
      if (e == std::string::npos) break;
      b = e + 1;
    }
  }
  try {
    const config::SegwayConfig c = config::parse_config(yaml, sets);
    (void)c;
    return Outcome::kAccepted;
  } catch (const config::ConfigError& e) {
    const std::string what = e.what();
    if (e.key().empty() || what.rfind(e.key() + ": ", 0) != 0 || what.size() <= e.key().size() + 2) {
      std::fprintf(stderr, "refusal does not name its key: key '%s', message '%s'\n", e.key().c_str(), what.c_str());
      std::abort();
    }
    return Outcome::kRefused;
  }
  // Any other exception escapes and terminates: also a bug.
}

}  // namespace segway::fuzz
