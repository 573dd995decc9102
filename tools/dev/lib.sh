# What the developer scripts share (bench, faults, figures here; deploy/demo.sh and deploy/test.sh,
# the README's two commands). Source it first:
#   . "$(dirname "$0")/lib.sh"   (from deploy/: . "$(dirname "$0")/../tools/dev/lib.sh")
# It moves to the checkout's root, where every path in these scripts starts.
cd "$(dirname "${BASH_SOURCE[0]}")/../.."

# Installs what is missing (Debian's packages, the npm clients) and builds Release into build/.
# --quiet keeps their output off the terminal (errors still reach it).
segway_prepare() {
  if [ "${1:-}" = --quiet ]; then
    tools/dev/install-deps.sh >/dev/null
    tools/dev/build.sh >/dev/null
  else
    tools/dev/install-deps.sh
    tools/dev/build.sh
  fi
}

# Removes Fast DDS shared-memory segments that a killed run left behind.
segway_shm_clean() { fastdds shm clean >/dev/null 2>&1 || true; }

# Network namespaces need root: says so, naming the script, and exits 1 when it is not.
segway_need_netns() {
  [ "$(id -u)" = 0 ] && return 0
  echo "$1: --hosts netns needs root (network namespaces)" >&2
  exit 1
}
