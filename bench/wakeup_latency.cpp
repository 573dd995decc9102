// What the machine gives a periodic sleeper, as cyclictest measures it: the lateness of each
// wake-up from clock_nanosleep(TIMER_ABSTIME) on CLOCK_MONOTONIC at a fixed rate. It is the
// floor under every loop here: no process can react sooner than it is woken.
// tools/dev/bench.sh --loop runs it at each rate and priority beside the loop.
#include <algorithm>
#include <cstdio>

#include <CLI/CLI.hpp>

#include "rt/latency_histogram.h"
#include "timing/periodic.h"

int main(int argc, char** argv) {
  CLI::App app{"wakeup_latency: lateness of periodic wake-ups on this machine (cyclictest-style)"};
  double rate = 1000, duration = 10;
  app.add_option("--rate", rate, "wake-ups per second")->check(CLI::Range(1.0, 100000.0))->capture_default_str();
  app.add_option("--duration", duration, "seconds")->check(CLI::PositiveNumber)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  namespace t = segway::timing;
  segway::rt::LatencyHistogram late(200000);
  const auto period = static_cast<std::int64_t>(1e9 / rate);
  const long n = std::lround(duration * rate);
  std::int64_t next = t::monotonic_ns();
  long over_period = 0;
  for (long k = 0; k < n; ++k) {
    next += period;
    t::sleep_until_ns(next);
    const std::int64_t d = t::monotonic_ns() - next;
    late.record(d);
    over_period += d > period;
    if (d > period) next += (d / period) * period;  // do not pile up after a stall
  }
  std::printf("{\"rate_hz\": %.0f, \"count\": %llu, \"p50_us\": %.1f, \"p99_us\": %.1f, \"p999_us\": %.1f, "
              "\"max_us\": %.1f, \"later_than_a_period\": %ld}\n",
              rate, static_cast<unsigned long long>(late.count()), late.quantile_us(0.5), late.quantile_us(0.99),
              late.quantile_us(0.999), late.max_us(), over_period);
  return 0;
}
