#pragma once
/// @file
/// The field's own clients (tests/clients, Node.js): where they are, how to start one, and the
/// live page in a real browser with the budget of this build.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "loop_fixture.h"
#include "process.h"
#include "timed.h"

namespace segway::test {

inline const std::string kClients = SEGWAY_SOURCE_DIR "/tests/clients";

/// The field's npm packages are installed (tools/dev/install-deps.sh runs npm ci there).
inline void require_clients() {
  ASSERT_TRUE(fs::exists(SEGWAY_NODE_BIN)) << "Node.js was not found when configuring: install it (tools/dev/install-deps.sh)";
  ASSERT_TRUE(fs::exists(kClients + "/node_modules/@foxglove/ws-protocol"))
      << "the client tests need the npm packages: npm ci --prefix tests/clients (tools/dev/install-deps.sh does it)";
}

/// node SCRIPT ARGS...
inline std::vector<std::string> node(const std::string& script, std::vector<std::string> args) {
  std::vector<std::string> a{SEGWAY_NODE_BIN, kClients + "/" + script};
  a.insert(a.end(), args.begin(), args.end());
  return a;
}

/// Runs browser_view.mjs on `url` (behind `prefix`, e.g. ip netns exec NS) until it is done and
/// returns its exit code; `shot` empty: no screenshot. How long the browser may take is a
/// figure of the machine and the build, not of the page: under a sanitizer the services take
/// both cores and chromium draws a sample every few seconds (68 s for 8 samples under TSan
/// here, over 90 s on a CI machine), so its budget is wider there. A browser out of time is
/// killed (-1), so that what follows reads a finished run.
inline int run_browser(std::vector<std::string> prefix, const std::string& url, const std::string& out_json,
                       const std::string& shot, const std::string& log) {
  const int sampling_s = kTimed ? 60 : 200;
  std::vector<std::string> args{"--url", url, "--seconds", "3", "--max-seconds", std::to_string(sampling_s), "--out",
                                out_json};
  if (!shot.empty()) args.insert(args.end(), {"--screenshot", shot});
  for (auto& a : node("browser_view.mjs", args)) prefix.push_back(a);
  Process browser(prefix, log);
  const int rc = browser.wait(sampling_s + 60);
  if (rc == -1) browser.signal(SIGKILL);
  return rc;
}

}  // namespace segway::test
