#!/usr/bin/env bash
# Three "hosts" on this machine: network namespaces for the plant, the controller and the
# supervisor, each with one veth pair onto a bridge, on a private test subnet that exists only
# inside these namespaces (the bridge lives in a fourth namespace, so the machine's own
# network is never touched).
#
#   deploy/hosts.sh up|down|status [--prefix P] [--subnet A.B.C] [--neigh static|dynamic] [--outsider]
#   deploy/hosts.sh addr plant|ctl|sup|out [--prefix P] [--subnet A.B.C]   # print one host's address
#   deploy/hosts.sh ns   plant|ctl|sup|out [--prefix P]                    # print one host's namespace
#
# Defaults: --prefix segway (namespaces segway-plant, segway-ctl, segway-sup, and segway-net
# holding the bridge), --subnet 10.77.0 (plant .1, controller .2, supervisor .3, /24).
# The environment SEGWAY_NETNS_PREFIX / SEGWAY_NETNS_SUBNET set the same. `up` and `down` are
# idempotent; `up` repairs a half-made set. Needs root (CAP_NET_ADMIN) and iproute2.
# --neigh static (default): each host knows the others' MAC addresses (permanent neighbour
# entries), as on a fixed control network; dynamic: ARP as the kernel does it by default,
# where a link that loses carrier flushes the entries and the first ARP retry after the link
# returns comes up to 1 s later (docs/deployment.md has the measured difference).
#
# --outsider: a fourth host on the same bridge, out (.4), for a participant that is not one of
# the loop's (the secured-loop tests put an outsider there).
# A link fault between hosts: ip -n segway-net link set ctl down; sleep 0.2; ip -n segway-net link set ctl up
set -euo pipefail
cmd=${1:-status}
shift || true
prefix=${SEGWAY_NETNS_PREFIX:-segway} subnet=${SEGWAY_NETNS_SUBNET:-10.77.0} who="" neigh=static outsider=0
while [ $# -gt 0 ]; do
  case "$1" in
    --prefix) prefix=$2; shift 2 ;;
    --subnet) subnet=$2; shift 2 ;;
    --neigh) neigh=$2; shift 2 ;;
    --outsider) outsider=1; shift ;;
    plant|ctl|sup|out) who=$1; shift ;;
    -h|--help) sed -n '2,23p' "$0" | sed -E 's/^# ?//'; exit 0 ;;
    *) echo "hosts.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
if ! [[ "$subnet" =~ ^[0-9]{1,3}\.[0-9]{1,3}\.[0-9]{1,3}$ ]]; then
  echo "hosts.sh: --subnet must be the first three octets of a /24, e.g. 10.77.0 (got '$subnet')" >&2
  exit 2
fi
if ! [[ "$prefix" =~ ^[a-z][a-z0-9-]{0,15}$ ]]; then
  echo "hosts.sh: --prefix must be lowercase letters, digits and '-', at most 16 (got '$prefix')" >&2
  exit 2
fi
case "$neigh" in static|dynamic) ;; *) echo "hosts.sh: --neigh static|dynamic (got '$neigh')" >&2; exit 2 ;; esac
hosts=(plant ctl sup)
[ "$outsider" = 1 ] && hosts+=(out)
declare -A octet=([plant]=1 [ctl]=2 [sup]=3 [out]=4)
sw="$prefix-net"
ns_of() { echo "$prefix-$1"; }
addr_of() { echo "$subnet.${octet[$1]}"; }

case "$cmd" in
  addr) [ -n "$who" ] || { echo "hosts.sh: addr plant|ctl|sup|out" >&2; exit 2; }; addr_of "$who"; exit 0 ;;
  ns) [ -n "$who" ] || { echo "hosts.sh: ns plant|ctl|sup|out" >&2; exit 2; }; ns_of "$who"; exit 0 ;;
  up|down|status) ;;
  *) echo "hosts.sh: unknown command $cmd (up, down, status, addr, ns)" >&2; exit 2 ;;
esac

if ! command -v ip >/dev/null 2>&1; then
  echo "hosts.sh: 'ip' (iproute2) is not installed: apt-get install iproute2" >&2
  exit 1
fi
need_root() {
  if [ "$(id -u)" != 0 ]; then
    echo "hosts.sh: '$cmd' needs root (network namespaces need CAP_NET_ADMIN): sudo $0 $cmd" >&2
    exit 1
  fi
}
has_ns() { ip netns list 2>/dev/null | awk '{print $1}' | grep -qx "$1"; }

up() {
  need_root
  has_ns "$sw" || ip netns add "$sw"
  ip -n "$sw" link set lo up
  ip -n "$sw" link show br0 >/dev/null 2>&1 || ip -n "$sw" link add br0 type bridge
  # Forward at once (no STP listening/learning delay), and not through the host's firewall.
  ip -n "$sw" link set br0 type bridge stp_state 0 forward_delay 0 2>/dev/null || true
  ip -n "$sw" link set br0 up
  for h in "${hosts[@]}"; do
    local ns
    ns=$(ns_of "$h")
    has_ns "$ns" || ip netns add "$ns"
    ip -n "$ns" link set lo up
    # The pair: "$h" on the bridge, eth0 inside the host's namespace.
    if ! ip -n "$ns" link show eth0 >/dev/null 2>&1; then
      ip -n "$sw" link del "$h" >/dev/null 2>&1 || true
      ip -n "$sw" link add "$h" type veth peer name eth0 netns "$ns"
    fi
    ip -n "$sw" link set "$h" master br0
    ip -n "$sw" link set "$h" up
    ip -n "$ns" addr replace "$(addr_of "$h")/24" dev eth0
    ip -n "$ns" link set eth0 up
  done
  for h in "${hosts[@]}"; do
    for o in "${hosts[@]}"; do
      [ "$h" = "$o" ] && continue
      if [ "$neigh" = static ]; then
        local mac
        mac=$(ip -n "$(ns_of "$o")" -o link show eth0 | grep -o 'link/ether [0-9a-f:]*' | cut -d' ' -f2)
        ip -n "$(ns_of "$h")" neigh replace "$(addr_of "$o")" lladdr "$mac" dev eth0 nud permanent
      else
        ip -n "$(ns_of "$h")" neigh del "$(addr_of "$o")" dev eth0 2>/dev/null || true
      fi
    done
  done
}

down() {
  need_root
  for h in plant ctl sup out; do  # the outsider's too, whether or not --outsider is given
    local ns
    ns=$(ns_of "$h")
    if has_ns "$ns"; then ip netns del "$ns"; fi
  done
  if has_ns "$sw"; then ip netns del "$sw"; fi  # takes the bridge and any veth end with it
}

status() {
  local ok=1
  for h in "${hosts[@]}"; do
    local ns state
    ns=$(ns_of "$h")
    if has_ns "$ns" && ip -n "$ns" -4 addr show dev eth0 2>/dev/null | grep -q "inet $(addr_of "$h")/"; then
      state=$(ip -n "$ns" -o link show eth0 | grep -o 'state [A-Z]*' || true)
      local n
      n=$(ip -n "$ns" neigh show dev eth0 nud permanent | grep -c . || true)
      echo "$ns: $(addr_of "$h") (eth0 ${state#state }, $n static neighbours)"
    else
      echo "$ns: absent"
      ok=0
    fi
  done
  if has_ns "$sw" && ip -n "$sw" link show br0 >/dev/null 2>&1; then echo "$sw: bridge br0"; else echo "$sw: absent"; ok=0; fi
  [ "$ok" = 1 ]
}

case "$cmd" in
  up)
    up
    # veth carrier comes up asynchronously: wait until every host's eth0 and bridge port is UP.
    all=0
    for _ in $(seq 50); do
      all=1
      for h in "${hosts[@]}"; do
        ip -n "$(ns_of "$h")" -o link show eth0 | grep -q 'state UP' || all=0
        ip -n "$sw" -o link show "$h" | grep -q 'state UP' || all=0
      done
      [ "$all" = 1 ] && break
      sleep 0.1
    done
    [ "$all" = 1 ] || { echo "hosts.sh: the links did not come up" >&2; status >&2 || true; exit 1; }
    status
    ;;
  down) down ;;
  status)
    if status; then exit 0; else exit 3; fi
    ;;
esac
