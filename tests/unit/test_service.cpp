// What every service shares: the outcome vocabulary and its exit codes, the summary's common
// fields, and where an executable finds its config (service/outcome.h, service/service.h).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <filesystem>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "refusal.h"
#include "service/outcome.h"
#include "service/service.h"

namespace fs = std::filesystem;
using segway::service::Outcome;

TEST(Outcome, EveryOutcomeHasItsOwnNameAndOnlyARunThatEndedAsAskedExitsZero) {
  std::set<std::string> names;
  for (const Outcome o : segway::service::kAllOutcomes) {
    const std::string n = segway::service::outcome_name(o);
    EXPECT_TRUE(names.insert(n).second) << "two outcomes are called " << n;
    const int rc = segway::service::exit_code(o);
    const bool ended_as_asked = o == Outcome::kStabilized || o == Outcome::kUnsettled || o == Outcome::kSafeStop ||
                                o == Outcome::kServed || o == Outcome::kStopped;
    EXPECT_EQ(rc == 0, ended_as_asked) << n << " exits " << rc;
  }
  EXPECT_EQ(segway::service::exit_code(Outcome::kNoPeer), segway::service::kExitFailure);
  EXPECT_EQ(segway::service::exit_code(Outcome::kConfigError), segway::service::kExitUsage);
  EXPECT_EQ(segway::service::exit_code(Outcome::kBackendFault), segway::service::kExitBackendFault);
  EXPECT_EQ(segway::service::exit_code(Outcome::kFell), segway::service::kExitFell);
}

TEST(Outcome, TheCommonFieldsSayTheOutcomeItsReasonAndTheExitCode) {
  const auto j = nlohmann::json::parse(
      segway::service::failure_summary("plant", {Outcome::kNoPeer, "no controller matched within 5 ms"}));
  EXPECT_EQ(j["process"], "plant");
  EXPECT_EQ(j["outcome"], "no_peer");
  EXPECT_EQ(j["reason"], "no controller matched within 5 ms");
  EXPECT_EQ(j["exit_code"], 1);
  EXPECT_TRUE(j["config_digest"].is_null());
  EXPECT_FALSE(j.contains("stabilized")) << "a summary of a failure claims no result";
}

namespace {
/// Runs f in a fresh empty folder with $SEGWAY_CONFIG set to env (nullptr: unset), then
/// restores both.
template <typename F>
void in_empty_folder(const char* env, F f) {
  const fs::path before = fs::current_path();
  const fs::path dir = fs::temp_directory_path() / ("segway-find-config-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const char* old = std::getenv(segway::service::kConfigEnv);
  const std::string saved = old ? old : "";
  if (env) ::setenv(segway::service::kConfigEnv, env, 1);
  else ::unsetenv(segway::service::kConfigEnv);
  fs::current_path(dir);
  f(dir);
  fs::current_path(before);
  if (old) ::setenv(segway::service::kConfigEnv, saved.c_str(), 1);
  else ::unsetenv(segway::service::kConfigEnv);
  fs::remove_all(dir);
}
}  // namespace

TEST(FindConfig, TheOptionComesFirstThenTheEnvironment) {
  in_empty_folder("/nonexistent/env.yaml", [](const fs::path&) {
    EXPECT_EQ(segway::service::find_config("given.yaml"), "given.yaml");
    const std::string what = segway::test::refusal([] { segway::service::find_config(""); });
    EXPECT_NE(what.find("$SEGWAY_CONFIG"), std::string::npos) << what;
    EXPECT_NE(what.find("/nonexistent/env.yaml"), std::string::npos) << what;
  });
  const std::string shipped = SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml";
  in_empty_folder(shipped.c_str(), [&](const fs::path&) { EXPECT_EQ(segway::service::find_config(""), shipped); });
}

TEST(FindConfig, ACheckoutAsTheWorkingFolderThenTheBuildTreesOwnCheckout) {
  in_empty_folder(nullptr, [](const fs::path& dir) {
    // This test runs from the build tree: away from any checkout it finds the one it was built from.
    EXPECT_TRUE(fs::equivalent(segway::service::find_config(""), SEGWAY_SOURCE_DIR "/deploy/config/segway.yaml"));
    fs::create_directories(dir / "deploy/config");
    std::ofstream(dir / "deploy/config/segway.yaml") << "{}\n";
    EXPECT_EQ(segway::service::find_config(""), "deploy/config/segway.yaml") << "the working folder's checkout first";
  });
}
