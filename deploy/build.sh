#!/usr/bin/env bash
# Configures (once) and builds Release into build/. Used by demo.sh and test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f build/build.ninja ]; then
  cmake --preset release >/dev/null
fi
cmake --build build -j "$(nproc)"
