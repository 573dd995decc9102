#!/usr/bin/env bash
# The fault table: runs every fault scenario against the real processes (ctest label
# `faults`: hot standby SIGKILL and SIGSTOP, restarts of each process, a garbage flood) and
# writes OUT/faults.json, a list of {"fault", "survived", "recovery_ms", "extra_tilt_deg",
# "unanswered_states", ...; null where a case did not measure it}, then prints it as a table.
# Exits non-zero when a case failed or none reported a row.
#
#   tools/dev/faults.sh [--out DIR]   (default runs/faults-<time>; about 2 minutes)
set -euo pipefail
. "$(dirname "$0")/lib.sh"
out="runs/faults-$(date +%Y%m%d-%H%M%S)"
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    -h|--help) sed -n '2,8p' "$0" | sed -E 's/^# ?//'; exit 0 ;;
    *) echo "faults.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
segway_prepare --quiet
mkdir -p "$out"
out=$(cd "$out" && pwd)
rm -f "$out/faults.jsonl"
segway_shm_clean
rc=0
(cd build && SEGWAY_FAULTS_OUT="$out" ctest -L faults --no-tests=error --output-on-failure >"$out/ctest.log" 2>&1) || rc=$?
/usr/bin/python3 tools/dev/report.py faults "$out" || rc=1
[ "$rc" -eq 0 ] || echo "faults.sh: some fault tests failed (see $out/ctest.log)" >&2
exit "$rc"
