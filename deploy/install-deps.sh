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
  stress-ng                                 # the loaded-machine case of deploy/bench.sh --loop
  cyclonedds-tools                          # ddsperf: the other DDS's round trip, a baseline of deploy/bench.sh
  iproute2                                  # deploy/hosts.sh: network-namespace hosts
  openssl libssl-dev                        # deploy/security/make-pki.sh; the PKI checks of common/dds
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
