#!/usr/bin/env bash
# Installs every Debian 12 package the project needs. Idempotent: when all are present it
# only checks (a second or so) and touches nothing.
set -euo pipefail

packages=(
  g++ cmake ninja-build ccache              # toolchain (ccache: the sanitizer builds are slow)
  libeigen3-dev                             # linear algebra (common/)
  libsundials-dev                           # CVODE integrator (common/sim)
  libyaml-cpp-dev                           # config
  libspdlog-dev                             # logging
  libcli11-dev                              # --help and options of every executable
  nlohmann-json3-dev                        # JSON output (analysis, summaries)
  libfastrtps-dev fastddsgen fastdds-tools  # Fast DDS 2.9, IDL code generator, `fastdds shm clean`
  libgtest-dev libgmock-dev                 # tests
  libbenchmark-dev                          # benchmarks
  python3-matplotlib                        # PNG figures
  stress-ng                                 # the loaded-machine case of tools/dev/bench.sh --loop
  cyclonedds-tools                          # ddsperf: the other DDS's round trip, a baseline of tools/dev/bench.sh
  iproute2                                  # deploy/hosts.sh: network-namespace hosts
  openssl libssl-dev                        # deploy/security/make-pki.sh; the PKI checks of common/dds
  libboost-dev                              # Boost.Beast: segway-bridge's HTTP and WebSocket server
  libzstd-dev zlib1g-dev pkg-config         # MCAP recordings: zstd chunks, CRC32
  libceres-dev                              # segway-analysis identify: the output-error fit (Ceres Solver)
  chromium                                  # the live page's test in a real browser (tests/clients)
)
# Node.js and npm run the field's own clients in the tests (tests/clients): Debian's, unless
# the machine has a Node.js of its own already (node >= 18).
command -v node >/dev/null 2>&1 && command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
else
  echo "install-deps: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The npm packages of the client tests, exactly as the committed lock file pins them; again
# only when the lock changed since the last install.
clients="$(cd "$(dirname "$0")/../.." && pwd)/tests/clients"
stamp="$clients/node_modules/.segway-lock.sha256"
want=$(sha256sum "$clients/package-lock.json" | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  echo "install-deps: npm packages of tests/clients present"
else
  echo "install-deps: npm ci in tests/clients"
  (cd "$clients" && npm ci --no-audit --no-fund --loglevel=error)
  echo "$want" > "$stamp"
fi
