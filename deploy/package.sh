#!/usr/bin/env bash
# Builds the Debian package of a host (build/segway-rt_<version>_<arch>.deb) and checks it:
# installed into a scratch root with `dpkg -x`, the executables start there (--help), the
# installed config loads with its QoS file from /etc/segway/qos, the installed executables
# run a 5 s loop from a folder that is no checkout with the config they find themselves
# (<root>/etc/segway/segway.yaml), and the units point at the installed executables.
#
#   deploy/package.sh [--check-only DEB]
#
# On a host: apt install ./segway-rt_*.deb (docs/deployment.md).
set -euo pipefail
cd "$(dirname "$0")/.."
deb=""
if [ "${1:-}" = --check-only ]; then deb=$2; else
  tools/dev/build.sh
  (cd build && cpack -G DEB >/dev/null)
  deb=$(ls -t build/segway-rt_*.deb | head -1)
fi
root=$(mktemp -d)
trap 'rm -rf "$root"' EXIT
dpkg-deb -f "$deb" Package Version Depends Recommends
dpkg -x "$deb" "$root"
fail() { echo "package.sh: $*" >&2; exit 1; }
for exe in segway-plant segway-controller segway-supervisor segway-config segway-board-sim segway-analysis; do
  [ -x "$root/opt/segway-rt/bin/$exe" ] || fail "no executable $exe"
  "$root/opt/segway-rt/bin/$exe" --help >/dev/null || fail "$exe --help failed"
done
for f in etc/segway/segway.yaml etc/segway/qos/segway_qos.xml etc/segway/qos/discovery_server.xml etc/default/segway \
         lib/systemd/system/segway-plant.service lib/systemd/system/segway-controller@.service \
         lib/systemd/system/segway-supervisor.service opt/segway-rt/share/security/make-pki.sh opt/segway-rt/share/hosts.sh \
         opt/segway-rt/README.md opt/segway-rt/idl/README.md opt/segway-rt/docs/deployment.md; do
  [ -e "$root/$f" ] || fail "missing /$f"
done
# The installed config, as a host reads it (its QoS file relative to /etc/segway).
"$root/opt/segway-rt/bin/segway-config" check "$root/etc/segway/segway.yaml" >/dev/null || fail "the installed config is refused"
grep -q "qos_file: qos/segway_qos.xml" "$root/etc/segway/segway.yaml" || fail "the installed config's qos_file"
# The installed executables find the installed config and QoS file by themselves: run from a
# folder that is no checkout, with no --config and no $SEGWAY_CONFIG, a 5 s loop of the three
# (a private domain; near upright, so that 5 s is enough to settle). Its plant summary must say
# the loop ran 5 s and stabilized.
bin="$root/opt/segway-rt/bin"
mkdir "$root/elsewhere"
near=(--set simulation.initial_state.phi1_deg=1 --set simulation.initial_state.phi2_deg=0
      --set simulation.initial_state.omega0=0)
(
  cd "$root/elsewhere"
  unset SEGWAY_CONFIG
  "$bin/segway-supervisor" --domain 229 --log-level debug "${near[@]}" >sup.log 2>&1 &
  sup=$!
  "$bin/segway-controller" --domain 229 "${near[@]}" >ctl.log 2>&1 &
  ctl=$!
  prc=0
  "$bin/segway-plant" --domain 229 --duration 5 --wait-for-supervisor --summary plant.json "${near[@]}" >plant.log 2>&1 ||
    prc=$?
  kill -INT "$ctl" "$sup" 2>/dev/null || true
  crc=0; src=0
  wait "$ctl" || crc=$?
  wait "$sup" || src=$?
  [ "$prc" = 0 ] || { cat plant.log >&2; fail "segway-plant from the package exited $prc"; }
  [ "$crc" = 0 ] || { cat ctl.log >&2; fail "segway-controller from the package exited $crc"; }
  [ "$src" = 0 ] || { cat sup.log >&2; fail "segway-supervisor from the package exited $src"; }
  grep -q "config: $root/etc/segway/segway.yaml" sup.log || { cat sup.log >&2; fail "the supervisor did not load /etc/segway/segway.yaml of the package"; }
  # A sanitizer build (deploy/test.sh --sanitizers packages it too) runs 2-10x slower: there the
  # loop must run its 5 s and not fall; a release build must settle.
  timed=1
  if ldd "$bin/segway-plant" | grep -q 'libasan\|libtsan'; then timed=0; fi
  /usr/bin/python3 - plant.json "$timed" <<'PY' || fail "the installed loop did not run 5 s and stabilize (plant.json above)"
import json, sys
j = json.load(open(sys.argv[1]))
timed = sys.argv[2] == "1"
ended = j["outcome"] == "stabilized" if timed else j["outcome"] in ("stabilized", "unsettled")
# Every period of the 5 s is accounted for: a state published, or a period the plant's timer
# overran (a loaded machine starves the package's processes, which run at normal priority:
# how many states that leaves is this machine's figure, not the package's).
periods = j["states_published"] + j.get("loop_overruns", 0)
ok = ended and j["loop_ran"] and j["final_state"]["t"] >= 4.99 and periods >= 4990 and j["states_published"] >= 500
print(f"package.sh: installed loop: outcome {j['outcome']} ({j['reason'] or 'upright and at rest'}), "
      f"{j['states_published']} states, t = {j['final_state']['t'] if j['final_state'] else None} s", file=sys.stderr)
if not ok:
    print(json.dumps(j, indent=2), file=sys.stderr)
sys.exit(0 if ok else 1)
PY
)
# Away from a checkout and from the package's layout, with no config anywhere: refused, and
# the message names where it looked.
cp "$bin/segway-supervisor" "$root/elsewhere/segway-supervisor"
rc=0
(cd "$root/elsewhere" && unset SEGWAY_CONFIG && ./segway-supervisor --domain 229 >nocfg.log 2>&1) || rc=$?
if [ ! -e /etc/segway/segway.yaml ]; then
  [ "$rc" = 2 ] || fail "a supervisor with no config to find exited $rc, not 2"
  grep -q "no config file" "$root/elsewhere/nocfg.log" || fail "the refusal does not say that no config was found"
fi
grep -q '^ExecStart=/opt/segway-rt/bin/segway-plant ' "$root/lib/systemd/system/segway-plant.service" || fail "plant unit ExecStart"
# A PKI from the installed script.
"$root/opt/segway-rt/share/security/make-pki.sh" "$root/pki" --domain 7 >/dev/null || fail "make-pki.sh from the package"
echo "package.sh: $deb installs into a scratch root; its executables find its config and QoS, run a 5 s loop that stabilizes; units and PKI script work"
