#!/usr/bin/env bash
# Runs the benchmarks and reports each as a ratio to BM_Baseline of the same run.
#   tools/dev/bench.sh [OUT_DIR]
#   tools/dev/bench.sh --loop [--rates 100,1000,2000,5000,10000] [--seconds N] [--rt-priority P]
#                   [--qos-profile default|udp] [--variants LIST] [--out DIR]
#   tools/dev/bench.sh --parts [--rates 1000] [--seconds N] [--rounds R] [--rt-priority P] [--out DIR]
# --loop also runs the real plant, controller and supervisor at each rate, and in the same
# run at the same rate, priority and payload three baselines: a raw UDP ping-pong, a bare
# Fast DDS ping-pong with the loop's types and QoS, and Cyclone DDS's ddsperf ping-pong
# (tools/dev/bench_loop.py; docs/performance.md).
# --parts takes the bare Fast DDS round trip apart instead: each part (deadline, liveliness,
# data-sharing, transport, WaitSet) left out or changed on its own, R rounds, beside raw UDP and
# Cyclone; OUT/parts.json and a table.
# Google Benchmark's output: OUT/gbench.json; the loop's: OUT/bench.json and OUT/bench_loop.png.
set -euo pipefail
. "$(dirname "$0")/lib.sh"
loop=0 parts=0 out="" loop_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --loop) loop=1; shift ;;
    --parts) parts=1; loop_args+=(--parts); shift ;;
    --out) out=$2; shift 2 ;;
    --rates|--seconds|--rt-priority|--qos-profile|--variants|--rounds) loop_args+=("$1" "$2"); shift 2 ;;
    -h|--help) sed -n '2,14p' "$0" | sed -E 's/^# ?//'; exit 0 ;;
    -*) echo "bench.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) out=$1; shift ;;
  esac
done
[ "$loop" = 1 ] || [ "$parts" = 1 ] || [ ${#loop_args[@]} -eq 0 ] ||
  { echo "bench.sh: ${loop_args[0]} needs --loop or --parts" >&2; exit 2; }
[ "$loop" = 0 ] || [ "$parts" = 0 ] || { echo "bench.sh: --loop and --parts are two runs: one at a time" >&2; exit 2; }
out=${out:-runs/bench-$(date +%Y%m%d-%H%M%S)}
mkdir -p "$out"
segway_prepare --quiet
if [ "$parts" = 1 ]; then
  exec /usr/bin/python3 tools/dev/bench_loop.py --out "$out" "${loop_args[@]}"
fi
build/bench/segway_bench --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
  --benchmark_format=json --benchmark_out="$out/gbench.json" --benchmark_out_format=json >/dev/null
/usr/bin/python3 tools/dev/report.py gbench "$out/gbench.json"
if [ "$loop" = 1 ]; then
  /usr/bin/python3 tools/dev/bench_loop.py --out "$out" "${loop_args[@]}"
fi
