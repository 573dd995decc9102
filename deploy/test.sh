#!/usr/bin/env bash
# README command 2: install what is missing, build, run every test (unit, integration, the
# real-time loop and the fault cases).
#
#   deploy/test.sh [--sanitizers] [ctest arguments ...]
#
# --sanitizers (what CI runs) then builds build-asan/ (AddressSanitizer + UndefinedBehavior-
# Sanitizer) and build-tsan/ (ThreadSanitizer) and runs the unit and integration tests in
# each; suppressions and the reasons for them: tools/dev/sanitizers/ and docs/faults.md.
# The default run takes ~5 minutes on 2 cores from a warm build; with --sanitizers the first
# run on a machine compiles twice more (~30-40 minutes, a compiler cache makes later ones fast).
set -euo pipefail
. "$(dirname "$0")/../tools/dev/lib.sh"
sanitizers=0
if [ "${1:-}" = "--sanitizers" ]; then sanitizers=1; shift; fi
segway_prepare

# Runs ctest in build dir $1 with the rest as its arguments. The real-time cases (labels
# integration-rt*, integration-netns) measure this machine as well as the code, and a shared
# VM freezes a SCHED_FIFO process for 20 ms or more now and then: when only such cases
# failed, they are run once more on their own and named here, so every retry is in the log.
# Any other failure, or a timing case failing twice, fails the run.
run_ctest() {
  local dir=$1
  shift
  (cd "$dir" && ctest --output-on-failure -j "$(nproc)" "$@") && return 0
  local failed="$dir/Testing/Temporary/LastTestsFailed.log" timed
  [ -s "$failed" ] || return 1
  timed=$(cd "$dir" && ctest -N -L 'integration-rt|integration-netns' | sed -n 's/^ *Test *#[0-9]*: //p')
  while IFS=: read -r _ name; do
    if ! grep -qxF "$name" <<<"$timed"; then
      echo "deploy/test.sh: $name failed and is not a timing case: no retry" >&2
      return 1
    fi
  done <"$failed"
  echo "deploy/test.sh: RETRY (timing cases, once, on their own):" >&2
  sed 's/^[0-9]*:/  /' "$failed" >&2
  segway_shm_clean
  (cd "$dir" && ctest --output-on-failure --rerun-failed)
}

# Stale Fast DDS shared-memory segments from killed processes would confuse discovery.
segway_shm_clean
run_ctest build "$@"
[ "$sanitizers" = 1 ] || exit 0

san=$(pwd)/tools/dev/sanitizers
for kind in asan tsan; do
  echo "== the tests under ${kind}"
  tools/dev/build.sh "$kind"
  segway_shm_clean
  (
    # new_delete_type_mismatch=0: Fast DDS 2.9.1 itself (see tools/dev/sanitizers/README.md).
    export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:new_delete_type_mismatch=0:suppressions=$san/asan.supp"
    export LSAN_OPTIONS="suppressions=$san/lsan.supp:print_suppressions=0"
    export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:suppressions=$san/ubsan.supp"
    export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$san/tsan.supp"
    # Both leave out the soak (its RSS target is the release build's: a sanitizer's quarantine
    # grows the heap by design) and the package (it packs the tree's binaries, and what ships is
    # the release build; 48 s under ASan); TSan the model cases too (label integration-rt-model,
    # tools/dev/sanitizers/README.md).
    # TSan also leaves out what has no thread of its own to watch: identification's cases (one
    # thread; Ceres runs on it) and the two that drive a browser against the bridge (the page's
    # script; the bridge's threads are the WebSocket cases', which stay). 2.5 min of the run.
    exclude=(-LE 'integration-rt-soak|integration-package')
    [ "$kind" = tsan ] && exclude=(-LE 'integration-rt-model|integration-rt-soak|integration-package'
                                   -E '^Identify\.|Browser')
    run_ctest "build-$kind" -L "unit|integration" "${exclude[@]}" "$@"
  )
done
