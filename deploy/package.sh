#!/usr/bin/env bash
# Builds the Debian package of a host (build/segway-rt_<version>_<arch>.deb) and checks it:
# installed into a scratch root with `dpkg -x`, the executables start there (--help), the
# installed config loads with its QoS file from /etc/segway/qos, and the units point at
# the installed executables.
#
#   deploy/package.sh [--check-only DEB]
#
# On a host: apt install ./segway-rt_*.deb (docs/deployment.md).
set -euo pipefail
cd "$(dirname "$0")/.."
deb=""
if [ "${1:-}" = --check-only ]; then deb=$2; else
  deploy/build.sh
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
# The supervisor runs on the installed config and QoS file (a private domain, one second).
"$root/opt/segway-rt/bin/segway-supervisor" --config "$root/etc/segway/segway.yaml" --domain 231 >"$root/sup.log" 2>&1 &
sup=$!
sleep 1
kill -INT "$sup" 2>/dev/null || true
rc=0
wait "$sup" || rc=$?
[ "$rc" = 0 ] || { cat "$root/sup.log" >&2; fail "segway-supervisor on the installed config exited $rc"; }
grep -q '^ExecStart=/opt/segway-rt/bin/segway-plant ' "$root/lib/systemd/system/segway-plant.service" || fail "plant unit ExecStart"
# A PKI from the installed script.
"$root/opt/segway-rt/share/security/make-pki.sh" "$root/pki" --domain 7 >/dev/null || fail "make-pki.sh from the package"
echo "package.sh: $deb installs into a scratch root and its executables, config, QoS, units and PKI script work"
