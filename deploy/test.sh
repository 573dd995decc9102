#!/usr/bin/env bash
# README command 2: install what is missing, build, run every test (unit and integration).
set -euo pipefail
cd "$(dirname "$0")/.."
deploy/install-deps.sh
deploy/build.sh
# Stale Fast DDS shared-memory segments from killed processes would confuse discovery.
fastdds shm clean >/dev/null 2>&1 || true
cd build
ctest --output-on-failure -j "$(nproc)" "$@"
