#!/usr/bin/env bash
# Runs the benchmarks and reports each as a ratio to BM_Baseline of the same run.
#   deploy/bench.sh [--loop] [OUT_DIR]   --loop also compares the three-process loop's round
#   trip with a raw UDP ping-pong baseline, both at 1 kHz in the same run.
set -euo pipefail
cd "$(dirname "$0")/.."
loop=0
[ "${1:-}" = --loop ] && { loop=1; shift; }
out=${1:-runs/bench-$(date +%Y%m%d-%H%M%S)}
mkdir -p "$out"
deploy/install-deps.sh >/dev/null
deploy/build.sh >/dev/null
build/bench/segway_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
  --benchmark_format=json --benchmark_out="$out/bench.json" --benchmark_out_format=json >/dev/null
/usr/bin/python3 - "$out/bench.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
rows = {b["run_name"]: b for b in j["benchmarks"] if b.get("aggregate_name") == "median"}
unit = {"ns": 1, "us": 1e3, "ms": 1e6}
ns = {k: b["real_time"] * unit[b["time_unit"]] for k, b in rows.items()}
base = ns["BM_Baseline"]
def human(v):
    return f"{v:.1f} ns" if v < 1e4 else (f"{v / 1e3:.1f} us" if v < 1e7 else f"{v / 1e6:.1f} ms")
print(f"{'benchmark':44s} {'median':>12s} {'x baseline':>14s}")
for k, v in ns.items():
    print(f"{k:44s} {human(v):>12s} {v / base:14.1f}")
print(f"(baseline: 6x6 matrix-vector product, {base:.1f} ns on this machine now; host: {j['context']['host_name']},"
      f" {j['context']['num_cpus']} cpus)")
PY
if [ "$loop" = 1 ]; then
  # The loop's round trip against a raw UDP ping-pong between two processes, both at 1 kHz,
  # in this same session, at normal priority and at SCHED_FIFO 20 (where permitted).
  for rt in 0 20; do
    pre=()
    if [ "$rt" -gt 0 ]; then chrt -f "$rt" true 2>/dev/null || continue; pre=(chrt -f "$rt"); fi
    "${pre[@]}" build/bench/udp_pingpong --rate 1000 --duration 10 >"$out/udp_rt$rt.json"
    deploy/demo.sh --duration 10 --out "$out/loop_rt$rt" --rt-priority "$rt" >/dev/null
    /usr/bin/python3 - "$out/udp_rt$rt.json" "$out/loop_rt$rt/summary.json" "$rt" <<'PY'
import json, sys
u = json.load(open(sys.argv[1]))
d = json.load(open(sys.argv[2]))["rtt_us"]
prio = "SCHED_FIFO " + sys.argv[3] if sys.argv[3] != "0" else "normal priority"
print(f"loop round trip at 1 kHz, {prio}:")
print(f"  raw UDP ping-pong (baseline): p50 {u['p50_us']:.0f} us, p99 {u['p99_us']:.0f} us, max {u['max_us']:.0f} us ({u['lost']} lost)")
print(f"  DDS state->command->plant   : p50 {d['p50']:.0f} us, p99 {d['p99']:.0f} us, max {d['max']:.0f} us")
print(f"  ratio to baseline           : p50 {d['p50'] / u['p50_us']:.1f}x, p99 {d['p99'] / u['p99_us']:.1f}x")
PY
  done
fi
