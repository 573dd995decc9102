#!/usr/bin/env bash
# The soak: the loop with hot standby for M minutes and, with --faults random, a fault from the
# fault table at random (seeded) intervals: SIGSTOP/SIGKILL of either controller and its
# restart, a supervisor restart, a plant restart, a 10 kHz garbage flood, a push on the rider,
# a CPU hog. Writes OUT/soak.json (every fault, per-minute resources of every process, the
# totals of every period) and OUT/soak.png, prints the table and a verdict; exit 0 when it held.
#
#   tools/dev/soak.sh --minutes M [--faults random|none] [--seed N] [--rate HZ] [--out DIR]
#                  [--mean-interval S] [--kinds a,b,...] [--domain N] [--bin BUILD_DIR] [--no-record]
#                  [--set KEY=VALUE ...]
# By default segway-bridge records OUT/run.mcap beside the loop, as launch.sh ships it.
#
# Needs a built tree (tools/dev/build.sh). --help lists every option and the fault kinds.
set -euo pipefail
exec /usr/bin/python3 "$(dirname "$0")/soak.py" "$@"
