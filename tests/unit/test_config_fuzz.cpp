// The config loader against a large generated corpus of mutated YAML and --set overrides:
// no crash, no hang, every refusal names its key (the same target libFuzzer runs:
// tests/fuzz/config_fuzz.h). Deterministic: a fixed seed, so a failure reproduces.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "config_fuzz.h"

namespace {

std::vector<std::string> seeds() {
  std::vector<std::string> out;
  for (const auto& f : std::filesystem::directory_iterator(SEGWAY_SOURCE_DIR "/tests/fuzz/corpus")) {
    std::ifstream in(f.path());
    out.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  std::sort(out.begin(), out.end());
  return out;
}

const std::vector<std::string> kTokens = {
    ".nan", "-.inf", "1e308", "-1", "0", "4294967296", "9e99999", "abc", "[]", "{}", "[1, 2", "{a: }", "~", "null",
    "true", "\"quoted\"", "'x'", "!!binary AAAA", "*undefined", "&a 1", "? complex", "- item", "|\n  block", ">-",
    "0x1F", "1_000", "+.5", "1:2", "#comment", "%YAML 1.2", "---", "...", "\t", "\xff\xfe", "[[[[[[[[]]]]]]]]",
    "controllers: [1, 2, 2]", "law: bang_bang", "poles: [[-1], -2]", "q: [1, 2, 3, 4, 5, 6, 7]"};

const std::vector<std::string> kPaths = {
    "plant.spring.stiffness", "plant.motor.u0", "plant.motor.nameplate.stall_torque", "controller.law",
    "controller.lqr.q", "controller.maxdoa.wheel_authority", "controller.pole_placement.poles", "loop.period_us",
    "loop.controllers", "loop.failback_states", "supervisor.recovery_horizon_ms", "dds.domain",
    "simulation.initial_state.phi1_deg", "plant", "plant.gravity.x", "a..b", ".", "x", "controller.lqr.q.0",
    std::string(300, 'k'), "loop.controllers[0]"};

std::string mutate(std::string s, std::mt19937_64& rng) {
  auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  const int n_mutations = 1 + int(pick(4));
  for (int m = 0; m < n_mutations && !s.empty(); ++m) {
    switch (pick(8)) {
      case 0: s[pick(s.size())] = ":{}[],#&*!|>'\"%@` \t\n-?"[pick(22)]; break;   // a structural byte
      case 1: s.insert(pick(s.size()), kTokens[pick(kTokens.size())]); break;      // a hostile token
      case 2: s.resize(pick(s.size())); break;                                     // truncated
      case 3: {                                                                    // a line deleted
        const auto b = s.rfind('\n', pick(s.size()));
        const auto e = s.find('\n', b == std::string::npos ? 0 : b + 1);
        s.erase(b == std::string::npos ? 0 : b, e == std::string::npos ? std::string::npos : e - (b == std::string::npos ? 0 : b));
        break;
      }
      case 4: {  // a number replaced
        const auto at = s.find_first_of("0123456789", pick(s.size()));
        if (at != std::string::npos) s.replace(at, 1, kTokens[pick(kTokens.size())]);
        break;
      }
      case 5: s.insert(pick(s.size()), "\n" + std::string(pick(40), ' ') + "unknown_" + std::to_string(pick(9)) + ": 1\n"); break;
      case 6: s.insert(pick(s.size()), s.substr(pick(s.size()), pick(200))); break;  // a chunk duplicated
      case 7: {  // overrides
        s += "\n--set\n";
        for (std::size_t k = 0, n = 1 + pick(3); k < n; ++k)
          s += kPaths[pick(kPaths.size())] + "=" + kTokens[pick(kTokens.size())] + "\n";
        break;
      }
    }
  }
  return s;
}

}  // namespace

TEST(ConfigFuzz, TheSeedsBehave) {
  for (const auto& s : seeds()) segway::fuzz::check_config_input(s);  // aborts on a bug
}

TEST(ConfigFuzz, TwentyThousandMutationsNeitherCrashNorHangAndEveryRefusalNamesItsKey) {
  const auto corpus = seeds();
  ASSERT_GE(corpus.size(), 4u);
  std::mt19937_64 rng(20261212);
  int accepted = 0, refused = 0;
  double slowest_ms = 0;
  for (int i = 0; i < 20000; ++i) {
    const std::string input = mutate(corpus[std::size_t(i) % corpus.size()], rng);
    const auto t0 = std::chrono::steady_clock::now();
    const auto outcome = segway::fuzz::check_config_input(input);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    slowest_ms = std::max(slowest_ms, ms);
    ASSERT_LT(ms, 1000.0) << "a hang-like parse for input " << i << ":\n" << input;
    (outcome == segway::fuzz::Outcome::kAccepted ? accepted : refused)++;
  }
  std::printf("20000 mutated configs: %d accepted, %d refused with the key named; slowest %.2f ms\n", accepted,
              refused, slowest_ms);
  EXPECT_GT(refused, 1000);
  EXPECT_GT(accepted, 100) << "mutations that stay valid are parsed, not all refused";
}

TEST(ConfigFuzz, DeepNestingIsRefusedNotAStackOverflow) {
  for (const std::string open : {"[", "{a: "}) {
    std::string deep = "plant: ";
    for (int i = 0; i < 100000; ++i) deep += open;
    EXPECT_EQ(segway::fuzz::check_config_input(deep), segway::fuzz::Outcome::kRefused);
  }
  std::string block = "plant:\n";
  for (int i = 1; i < 5000; ++i) block += std::string(std::size_t(i), ' ') + "k" + std::to_string(i) + ":\n";
  EXPECT_EQ(segway::fuzz::check_config_input(block), segway::fuzz::Outcome::kRefused);
}
