#!/usr/bin/env bash
# Configures (once) and builds. Used by demo.sh and test.sh.
#   tools/dev/build.sh          Release into build/
#   tools/dev/build.sh asan     AddressSanitizer + UndefinedBehaviorSanitizer into build-asan/
#   tools/dev/build.sh tsan     ThreadSanitizer into build-tsan/
# The sanitizer builds are -O1 (fast enough for the 1 kHz loop, quick to compile) and skip
# the benchmarks.
set -euo pipefail
cd "$(dirname "$0")/../.."
kind=${1:-release}
# A compiler cache when there is one; paths relative to the source tree, so a fresh clone
# elsewhere on the same machine hits the cache too.
launcher=()
if command -v ccache >/dev/null 2>&1; then
  export CCACHE_BASEDIR="$PWD" CCACHE_NOHASHDIR=1
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
case "$kind" in
  release)
    if [ ! -f build/build.ninja ]; then cmake --preset release "${launcher[@]}" >/dev/null; fi
    cmake --build build -j "$(nproc)"
    ;;
  asan|tsan)
    dir=build-$kind
    if [ "$kind" = asan ]; then
      flags="-O1 -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"
      link="-fsanitize=address,undefined"
    else
      flags="-O1 -fsanitize=thread -fno-omit-frame-pointer"
      link="-fsanitize=thread"
    fi
    if [ ! -f "$dir/build.ninja" ]; then
      cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=None -DSEGWAY_BUILD_BENCHMARKS=OFF "${launcher[@]}" \
        "-DCMAKE_CXX_FLAGS=$flags" "-DCMAKE_EXE_LINKER_FLAGS=$link" >/dev/null
    fi
    cmake --build "$dir" -j "$(nproc)"
    ;;
  *) echo "build.sh: unknown build '$kind' (release, asan, tsan)" >&2; exit 2 ;;
esac
