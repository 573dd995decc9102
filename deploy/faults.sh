#!/usr/bin/env bash
# The fault table: runs every fault scenario against the real processes (ctest label
# `faults`: hot standby SIGKILL and SIGSTOP, restarts of each process, a garbage flood) and
# writes OUT/faults.json, a list of {"fault", "survived", "recovery_ms", "extra_tilt_deg",
# "unanswered_states", ...; null where a case did not measure it}, then prints it as a table.
# Exits non-zero when a case failed or none reported a row.
#
#   deploy/faults.sh [--out DIR]   (default runs/faults-<time>; about 2 minutes)
set -euo pipefail
cd "$(dirname "$0")/.."
out="runs/faults-$(date +%Y%m%d-%H%M%S)"
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    -h|--help) sed -n '2,8p' "$0" | sed -E 's/^# ?//'; exit 0 ;;
    *) echo "faults.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
deploy/install-deps.sh >/dev/null
deploy/build.sh >/dev/null
mkdir -p "$out"
out=$(cd "$out" && pwd)
rm -f "$out/faults.jsonl"
fastdds shm clean >/dev/null 2>&1 || true
rc=0
(cd build && SEGWAY_FAULTS_OUT="$out" ctest -L faults --no-tests=error --output-on-failure >"$out/ctest.log" 2>&1) || rc=$?
/usr/bin/python3 - "$out" <<'PY' || rc=1
import json, os, sys
out = sys.argv[1]
path = os.path.join(out, "faults.jsonl")
rows = [json.loads(l) for l in open(path)] if os.path.exists(path) else []
json.dump(rows, open(os.path.join(out, "faults.json"), "w"), indent=2)
def f(v, fmt):
    return "-" if v is None else fmt.format(v)
print(f"{'fault':<66} {'survived':>8} {'recovery ms':>11} {'extra tilt':>10} {'unanswered':>10}")
for r in rows:
    print(f"{r['fault']:<66} {('yes' if r['survived'] else 'NO'):>8} {f(r['recovery_ms'], '{:.2f}'):>11}"
          f" {f(r['extra_tilt_deg'], '{:.3f}'):>10} {f(r['unanswered_states'], '{}'):>10}")
print(f"wrote {os.path.join(out, 'faults.json')} ({len(rows)} faults); ctest log: {os.path.join(out, 'ctest.log')}")
if not rows:
    # No fault case reported a row: an empty table is no evidence that faults are survived.
    sys.exit(f"faults.sh: no fault case reported a result (see {os.path.join(out, 'ctest.log')})")
PY
[ "$rc" -eq 0 ] || echo "faults.sh: some fault tests failed (see $out/ctest.log)" >&2
exit "$rc"
