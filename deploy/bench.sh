#!/usr/bin/env bash
# Runs the benchmarks and reports each as a ratio to BM_Baseline of the same run.
#   deploy/bench.sh [--loop] [OUT_DIR]   --loop also times a 10 s three-process run (RTT).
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
  deploy/demo.sh --duration 10 --out "$out/loop" | tail -n +1 | grep -E "round trip|deadline|loop:"
fi
