// Benchmarks of the math on the control path and of the basin map. Run by tools/dev/bench.sh,
// which reports every result as a ratio to BM_Baseline measured in the same run (the
// machines are shared and noisy; ratios travel better than nanoseconds).
#include <benchmark/benchmark.h>

#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "studies/basin.h"
#include "control/law_factory.h"
#include "control/rider.h"
#include "mcap/mcap.h"
#include "model/paper_scenarios.h"
#include "sim/simulator.h"

using namespace segway;

// The unit of machine speed: a 6x6 matrix-vector product and a dot product.
static void BM_Baseline(benchmark::State& state) {
  Matrix6 A = Matrix6::Random();
  Vector6 x = Vector6::Random();
  for (auto _ : state) {
    x = (A * x).normalized();
    benchmark::DoNotOptimize(x);
  }
}
BENCHMARK(BM_Baseline);

static void BM_RhsEvaluation(benchmark::State& state) {
  const SegwayModel m{SegwayParams{}};
  Vector6 x = fig4_initial_state();
  for (auto _ : state) {
    Vector6 dx = m.derivative(x, 3.0);
    benchmark::DoNotOptimize(dx);
    x[kOmega2] += 1e-12;
  }
}
BENCHMARK(BM_RhsEvaluation);

// One law's voltage for one state.
static void law_step(benchmark::State& state, const ControllerSpec& spec) {
  const SegwayModel m{SegwayParams{}};
  const auto law = make_control_law(m, spec);
  Vector6 x = fig4_initial_state();
  for (auto _ : state) {
    double u = law->voltage(x);
    benchmark::DoNotOptimize(u);
    x[kOmega2] += 1e-12;
  }
}
static void BM_ControllerStep(benchmark::State& state) { law_step(state, pole_placement_spec(2.0, true)); }
BENCHMARK(BM_ControllerStep);
// The shipped law (maxdoa) for one state: what the rider online's cost is compared with.
static void BM_MaxdoaStep(benchmark::State& state) { law_step(state, ControllerSpec{}); }
BENCHMARK(BM_MaxdoaStep);

// The rider's fit alone, one period (issue 16): the model's residual at m2 = 1 and 2.
static void BM_RiderEstimatorUpdate(benchmark::State& state) {
  RiderEstimator e(SegwayParams{}, RiderSpec{});
  Vector6 a = fig4_initial_state(), b = a;
  b[kOmega1] += 1e-3;
  for (auto _ : state) {
    e.update(a, b, 3.0, 1e-3);
    benchmark::DoNotOptimize(e.fit());
    b[kOmega2] += 1e-12;
  }
}
BENCHMARK(BM_RiderEstimatorUpdate);

// What the controller runs per state with controller.rider.online: the estimator (`fit`, or
// `ekf`: eight RK4 steps of the model a period and a 7-state covariance update), the schedule's
// blend of two laws of the grid (35-125 kg), the voltage.
static void rider_online_step(benchmark::State& state, const char* estimator) {
  ControllerSpec spec;
  spec.rider.online = true;
  spec.rider.estimator = estimator;
  RiderOnline rider(SegwayParams{}, spec);
  Vector6 x = fig4_initial_state();
  double t = 0;
  std::uint64_t seq = 0;
  for (auto _ : state) {
    t += 1e-3;
    x[kOmega1] += 1e-6;
    double u = rider.voltage(x, t, ++seq, 3.0);
    benchmark::DoNotOptimize(u);
  }
}
static void BM_RiderOnlineStep(benchmark::State& state) { rider_online_step(state, "fit"); }
BENCHMARK(BM_RiderOnlineStep);
static void BM_RiderEkfStep(benchmark::State& state) { rider_online_step(state, "ekf"); }
BENCHMARK(BM_RiderEkfStep);

// The plant benchmarks' closed loop: pole placement at -2 (saturated), from Fig. 4's state.
struct ClosedLoop {
  explicit ClosedLoop(Integrator integrator) : sim(m, {.integrator = integrator}) { reset(); }
  void reset() { sim.reset(0.0, fig4_initial_state()); }
  const SegwayModel m{SegwayParams{}};
  const std::unique_ptr<ControlLaw> law = make_control_law(m, pole_placement_spec(2.0, true));
  Simulator sim;
};

// One 1 ms plant step of the closed loop: the voltage changes every step, so CVODE is
// re-initialised every step, as in the plant service.
static void plant_step_1ms(benchmark::State& state, Integrator integrator) {
  ClosedLoop loop(integrator);
  long k = 0;
  for (auto _ : state) {
    if (++k % 10000 == 0) loop.reset();  // stay in the interesting part
    benchmark::DoNotOptimize(loop.sim.step(loop.law->voltage(loop.sim.state()), 1e-3));
  }
}
static void BM_PlantStep1ms(benchmark::State& state) { plant_step_1ms(state, Integrator::kCvode); }
BENCHMARK(BM_PlantStep1ms);
// The same 1 ms step by the fixed-step RK4 path (20 sub-steps of 50 µs), the cheap
// integrator for a real-time plant at high rates (simulation.integrator: rk4).
static void BM_PlantStep1msRk4(benchmark::State& state) { plant_step_1ms(state, Integrator::kRk4); }
BENCHMARK(BM_PlantStep1msRk4);

// At 5 kHz the simulated plant integrates twice a period (to the command's arrival, then to
// the tick): two 100 µs steps, each a re-initialisation for CVODE.
static void BM_PlantPeriod5kHz(benchmark::State& state) {
  ClosedLoop loop(state.range(0) ? Integrator::kRk4 : Integrator::kCvode);
  long k = 0;
  double u = 0;
  for (auto _ : state) {
    if (++k % 50000 == 0) loop.reset();
    benchmark::DoNotOptimize(loop.sim.step(u, 3e-5));
    u = loop.law->voltage(loop.sim.state());
    benchmark::DoNotOptimize(loop.sim.step(u, 1.7e-4));
  }
  state.SetLabel(state.range(0) ? "rk4" : "cvode");
}
BENCHMARK(BM_PlantPeriod5kHz)->Arg(0)->Arg(1);

static void BM_BasinMap101x101(benchmark::State& state) {
  const SegwayModel m{SegwayParams{}};
  const auto law = make_control_law(m, pole_placement_spec(3.0, true));
  const auto strip = *analyze_controllability(m).strip;
  const BasinGrid g = BasinGrid::around(strip, 101, 101);  // 2 threads, 20 s: the defaults
  double coverage = 0;
  for (auto _ : state) coverage = compute_basin(m, *law, strip, g).coverage();
  state.counters["coverage"] = coverage;
}
BENCHMARK(BM_BasinMap101x101)->Unit(benchmark::kMillisecond)->Iterations(2)->UseRealTime();

BENCHMARK_MAIN();

// The recorder's writer (common/mcap, as segway-bridge --record runs it): one PlantState-sized
// message (164 B: the 4-byte CDR header and the fields of idl/segway.idl's PlantState, a
// counter and a slowly moving state) into a zstd-chunked, indexed file in /tmp; the chunk
// compression and the file writes amortised over the messages. Its file size per message is
// reported as bytes_per_message.
static void BM_McapWriteState(benchmark::State& state) {
  const std::string path = "/tmp/segway_bench_" + std::to_string(::getpid()) + ".mcap";
  std::uint64_t messages = 0, bytes = 0;
  {
    mcap::Writer w(path);
    w.add_schema({1, "segway::msg::PlantState", "omgidl", "module segway { module msg { struct PlantState { double sim_time; }; }; };"});
    w.add_channel({1, 1, "segway/state", "cdr", {}});
    std::array<std::uint8_t, 164> cdr{0, 1, 0, 0};
    auto put = [&](std::size_t at, auto v) { std::memcpy(cdr.data() + at, &v, sizeof v); };
    put(4, std::uint64_t{0x1234abcd5678ef01ull});  // plant_epoch
    put(156, std::uint64_t{0x0badc0ffee0ddf00ull});  // config_digest
    std::uint64_t seq = 0;
    for (auto _ : state) {
      ++seq;
      const double t = double(seq) * 1e-3;
      put(12, seq);
      put(20, std::int64_t(1'000'000'000'000 + seq * 1'000'000));
      put(28, t);
      for (int i = 0; i < 3; ++i) {
        put(36 + 8 * std::size_t(i), 0.1 * std::sin(t + i));
        put(84 + 8 * std::size_t(i), 0.1 * std::cos(t + i));
      }
      put(132, 2.0 * std::sin(3 * t));
      put(140, std::int64_t(120'000 + (seq * 7919) % 40'000));  // round_trip_ns
      put(148, std::uint32_t{0});
      put(152, std::uint32_t{1});
      const std::uint64_t stamp = 1'000'000'000'000 + seq * 1'000'000;
      w.write(1, std::uint32_t(seq), stamp + 150'000, stamp, cdr.data(), cdr.size());
    }
    w.close();
    messages = w.messages();
    bytes = w.bytes_written();
  }
  std::remove(path.c_str());
  state.SetItemsProcessed(state.iterations());
  state.counters["bytes_per_message"] = messages ? double(bytes) / double(messages) : 0;
}
BENCHMARK(BM_McapWriteState)->MinTime(1.0);
