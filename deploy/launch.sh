#!/usr/bin/env bash
# Starts the three services as separate processes, the way they run on a real machine:
# supervisor first, then the controller, then the plant (which waits for both).
#
#   deploy/launch.sh run   RUN_DIR [options] [-- --set key=value ...]   # start, wait for the plant, stop the rest
#   deploy/launch.sh start RUN_DIR [options] [-- ...]                   # start and return
#   deploy/launch.sh stop  RUN_DIR                                      # SIGINT each (plant first)
# options: --domain N (default 0)  --config FILE  --duration S (plant time; 0: until stopped)
#          --bin BUILD_DIR (default build/)  --qos-profile NAME
#          --rt-priority P  run plant and controllers (all their threads; with
#                           dds.housekeeping_normal Fast DDS's own ones leave: docs/performance.md)
#                           at SCHED_FIFO P with chrt, their loop threads at P+1,
#                           and the supervisor at nice -10 outside the real-time class, when
#                           permitted (root or CAP_SYS_NICE); 0: normal scheduling
#          --standby        also start a backup controller (id 2) on the same command topic, and
#                           run every service with loop.controllers=[1, 2] (docs/faults.md);
#                           it writes controller-backup.{pid,log,jsonl,json}
#          --plant serial   the plant is the serial bridge to a motor board: starts the board
#                           emulator segway-board-sim on a pty (RUN_DIR/board.tty) and runs
#                           segway-plant --backend serial against it (docs/hardware.md); it
#                           writes board-sim.{pid,log,jsonl,json}. With --rt-priority P the
#                           emulator (the machine) runs at SCHED_FIFO P+2, above the loop threads
#          --board-args "ARGS"  extra options for segway-board-sim (imperfections, faults)
#          --plant-args "ARGS"  extra options for segway-plant only (e.g. --scenario, --plant-set)
#          --controller-args "ARGS"  extra options for the controller (id 1) only (e.g. --excite
#                           chirp --excite-amplitude 3, an identification run: docs/hardware.md)
#          --drive PROFILE  also start segway-drive --profile PROFILE ("t:v,..." [s:m/s]) once the
#                           loop runs: the controller drives at the commanded speed (it writes
#                           drive.{pid,log,jsonl,json}; on the controller's host with --hosts netns)
#          --hosts local|netns  local (default): every service on this host's loopback, as the
#                           profile says; netns: each service in its own network namespace
#                           (deploy/hosts.sh, brought up if needed; root), over UDP on the test
#                           subnet, its address and the peers given with --address/--peer
#                           (the QoS family must be UDP only: default udp)
#          --netns-prefix P --netns-subnet A.B.C   which namespaces (deploy/hosts.sh defaults)
#          --view [--view-port P] [--view-bind A]  also serve the loop live (segway-bridge:
#                           the live page and the Foxglove WebSocket protocol on
#                           http://127.0.0.1:8765/ by default; another bind address is an
#                           explicit choice)
#          --no-record      do not record RUN_DIR/run.mcap (by default segway-bridge records every
#                           topic into it, beside telemetry.csv: open it in Foxglove, Lichtblick,
#                           PlotJuggler; docs/observability.md). The bridge writes
#                           bridge.{pid,log,jsonl,json}
#          --discovery-server PORT  discovery through a Fast DDS discovery server instead of
#                           initial peers: starts fast-discovery-server (fastdds-tools) on PORT,
#                           on 127.0.0.1 (or in the supervisor's namespace with --hosts netns),
#                           and runs the services with --discovery-server ADDR:PORT; it writes
#                           discovery-server.{pid,log}
#
# Each service writes RUN_DIR/<name>.log, <name>.jsonl (events), <name>.json (summary) and
# RUN_DIR/<name>.exit (its exit code, with `run`); the plant also writes telemetry.csv.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cmd=${1:?usage: launch.sh run|start|stop RUN_DIR [options]}
run=${2:?run directory}
shift 2

stop_all() {
  for n in drive plant bridge controller controller-backup supervisor board-sim discovery-server; do
    [ -f "$run/$n.pid" ] || continue
    local pid
    pid=$(cat "$run/$n.pid")
    # Only signal the process we started: after a reboot or a crash the pid may be another's.
    case "$(readlink "/proc/$pid/exe" 2>/dev/null)" in
      */segway-"${n%-backup}" | */fast-discovery-server) ;;
      *) rm -f "$run/$n.pid"; continue ;;
    esac
    kill -INT "$pid" 2>/dev/null || true
    for _ in $(seq 200); do kill -0 "$pid" 2>/dev/null || break; sleep 0.05; done
    if kill -0 "$pid" 2>/dev/null; then
      echo "launch.sh: $n did not stop on SIGINT within 10 s; killing it" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
    local rc=0
    wait "$pid" 2>/dev/null || rc=$?
    # Exit codes are known only to the shell that started the process (`run`).
    [ "$cmd" = run ] && echo "$rc" >"$run/$n.exit"
    rm -f "$run/$n.pid"
  done
}

if [ "$cmd" = stop ]; then
  stop_all
  exit 0
fi
[ "$cmd" = run ] || [ "$cmd" = start ] || { echo "launch.sh: unknown command $cmd" >&2; exit 2; }

domain=0 config="$here/config/segway.yaml" duration=0 bin="$here/../build" profile="" rt=0 standby=0 plant=simulated
board_args="" plant_extra="" controller_extra="" drive_profile="" ds_port="" view=0 view_port=8765 view_bind=127.0.0.1 record=1 hosts=local netns_prefix=${SEGWAY_NETNS_PREFIX:-segway} netns_subnet=${SEGWAY_NETNS_SUBNET:-10.77.0}
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --domain) domain=$2; shift 2 ;;
    --config) config=$2; shift 2 ;;
    --duration) duration=$2; shift 2 ;;
    --bin) bin=$2; shift 2 ;;
    --qos-profile) profile=$2; shift 2 ;;
    --rt-priority) rt=$2; shift 2 ;;
    --standby) standby=1; shift ;;
    --plant) plant=$2; shift 2 ;;
    --board-args) board_args=$2; shift 2 ;;
    --plant-args) plant_extra=$2; shift 2 ;;
    --controller-args) controller_extra=$2; shift 2 ;;
    --drive) drive_profile=$2; shift 2 ;;
    --hosts) hosts=$2; shift 2 ;;
    --netns-prefix) netns_prefix=$2; shift 2 ;;
    --netns-subnet) netns_subnet=$2; shift 2 ;;
    --discovery-server) ds_port=$2; shift 2 ;;
    --view) view=1; shift ;;
    --view-port) view_port=$2; shift 2 ;;
    --view-bind) view_bind=$2; shift 2 ;;
    --no-record) record=0; shift ;;
    --) shift; extra=("$@"); break ;;
    *) echo "launch.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
case "$hosts" in
  local) ;;
  netns)
    # Shared memory crosses network namespaces (one /dev/shm): a family with SHM or
    # data-sharing would bypass the network being tested.
    [ -z "$profile" ] && profile=udp
    if [ "$profile" = default ]; then
      echo "launch.sh: --hosts netns needs a UDP-only QoS family (e.g. udp), not '$profile'" >&2
      exit 2
    fi
    "$here/hosts.sh" up --prefix "$netns_prefix" --subnet "$netns_subnet" >/dev/null || exit $?
    ;;
  *) echo "launch.sh: unknown --hosts '$hosts' (local, netns)" >&2; exit 2 ;;
esac
mkdir -p "$run"
common=(--config "$config" --domain "$domain")
[ -n "$profile" ] && common+=(--qos-profile "$profile")
[ "$standby" = 1 ] && common+=(--set "loop.controllers=[1, 2]")
common+=("${extra[@]}")

launcher=() sup_launcher=()
if [ "$rt" -gt 0 ]; then
  if chrt -f "$rt" true 2>/dev/null; then
    launcher=(chrt -f "$rt")
    # The supervisor watches the loop from outside the real-time class: reading a flood of
    # commands must not push the machine into RT throttling (docs/faults.md).
    sup_launcher=(nice -n -10)
  else
    echo "launch.sh: SCHED_FIFO $rt not permitted here; running at normal priority" >&2
  fi
fi
host_of() {  # service name -> its host in deploy/hosts.sh
  case "$1" in supervisor | bridge) echo sup ;; controller* | drive) echo ctl ;; *) echo plant ;; esac
}
start_one() {  # name executable args...
  local name=$1 exe=$2
  shift 2
  local l=("${launcher[@]}") net=() where=()
  [ "$name" = supervisor ] && l=("${sup_launcher[@]}")
  [ "$name" = drive ] && l=()
  # The bridge is off the real-time path, but above ordinary processes (a browser, clients):
  # a 5 kHz loop keeps it off the CPU often enough as it is (docs/observability.md).
  [ "$name" = bridge ] && l=(nice -n -5)
  if [ "$hosts" = netns ]; then
    local h
    h=$(host_of "$name")
    # ip netns exec and chrt both exec: the pid below is the service's own.
    where=(ip netns exec "$netns_prefix-$h")
    net=(--address "$netns_subnet.$(case $h in plant) echo 1 ;; ctl) echo 2 ;; sup) echo 3 ;; esac)")
    for p in 1 2 3; do net+=(--peer "$netns_subnet.$p"); done
  fi
  "${where[@]}" "${l[@]}" "$exe" "${common[@]}" "${net[@]}" --events "$run/$name.jsonl" --summary "$run/$name.json" "$@" \
    >"$run/$name.log" 2>&1 &
  echo $! >"$run/$name.pid"
}
plant_args=()
case "$plant" in
  simulated) ;;
  serial)
    # The board first: it creates the pty the bridge opens. Same config (model, initial
    # state, period). The emulator is the machine, whose physics and sensor frames are never
    # late on account of the host: it runs above every service's threads (the loop's are at
    # rt + 1). At the services' priority a controller starting up on the same core held its
    # frames off for 5 ms, which the bridge rightly calls a dead board (the serial soak).
    board_launcher=()
    [ ${#launcher[@]} -gt 0 ] && board_launcher=(chrt -f $((rt + 2)))
    rm -f "$run/board.tty"
    # shellcheck disable=SC2086  # board_args is a list of options
    "${board_launcher[@]}" "$bin/tools/segway_board_sim/segway-board-sim" --config "$config" "${extra[@]}" \
      --link "$run/board.tty" --events "$run/board-sim.jsonl" --summary "$run/board-sim.json" $board_args \
      >"$run/board-sim.log" 2>&1 &
    echo $! >"$run/board-sim.pid"
    for _ in $(seq 100); do [ -e "$run/board.tty" ] && break; sleep 0.05; done
    if [ ! -e "$run/board.tty" ]; then
      echo "launch.sh: the board emulator made no pty within 5 s:" >&2
      tail -5 "$run/board-sim.log" >&2
      stop_all
      exit 1
    fi
    plant_args=(--backend serial --device "$run/board.tty")
    ;;
  *) echo "launch.sh: unknown plant '$plant' (simulated, serial)" >&2; exit 2 ;;
esac
if [ -n "$ds_port" ]; then
  ds_addr=127.0.0.1 ds_where=()
  if [ "$hosts" = netns ]; then ds_addr="$netns_subnet.3" ds_where=(ip netns exec "$netns_prefix-sup"); fi
  "${ds_where[@]}" fast-discovery-server -i 0 -l "$ds_addr" -p "$ds_port" -x "$here/qos/discovery_server.xml" \
    >"$run/discovery-server.log" 2>&1 &
  echo $! >"$run/discovery-server.pid"
  common+=(--discovery-server "$ds_addr:$ds_port")
  sleep 0.3
fi
start_one supervisor "$bin/supervisor/segway-supervisor"
# The bridge (off the real-time path: normal scheduling) before the plant, so that the
# recording holds the run from its first state.
bridge_args=()
[ "$view" = 1 ] && bridge_args+=(--bind "$view_bind" --port "$view_port") || bridge_args+=(--no-live)
[ "$record" = 1 ] && bridge_args+=(--record "$run/run.mcap")
if [ "$view" = 1 ] || [ "$record" = 1 ]; then
  start_one bridge "$bin/bridge_service/segway-bridge" "${bridge_args[@]}"
  [ "$view" = 1 ] && echo "launch.sh: live view on http://$view_bind:$view_port/ (Foxglove / Lichtblick: ws://$view_bind:$view_port)"
fi
# The loop threads (the plant's; the controller's own thread, or the Fast DDS thread it adopts in
# listener mode) one above the processes' other threads: another Fast DDS thread of the same
# process never holds them off.
loop_rt=()
[ ${#launcher[@]} -gt 0 ] && loop_rt=(--rt-priority $((rt + 1)))
start_one controller "$bin/controller_service/segway-controller" --controller-id 1 "${loop_rt[@]}" $controller_extra
[ "$standby" = 1 ] && start_one controller-backup "$bin/controller_service/segway-controller" --controller-id 2 "${loop_rt[@]}"
# shellcheck disable=SC2086  # plant_extra is a list of options
start_one plant "$bin/plant_service/segway-plant" --duration "$duration" --telemetry "$run/telemetry.csv" \
  --wait-for-supervisor "${plant_args[@]}" "${loop_rt[@]}" $plant_extra
sleep 0.3
# The driver (a throttle, an operator) is not on the real-time path: normal scheduling.
[ -n "$drive_profile" ] && start_one drive "$bin/tools/segway_drive/segway-drive" --profile "$drive_profile"
for n in discovery-server board-sim supervisor bridge controller controller-backup plant drive; do
  [ -f "$run/$n.pid" ] || continue
  pid=$(cat "$run/$n.pid")
  if ! kill -0 "$pid" 2>/dev/null; then
    rc=0
    wait "$pid" 2>/dev/null || rc=$?
    echo "launch.sh: $n exited at once (code $rc):" >&2
    tail -5 "$run/$n.log" >&2
    rm -f "$run/$n.pid"
    stop_all
    exit "$rc"
  fi
done
[ "$cmd" = start ] && exit 0

trap 'stop_all; exit 130' INT TERM
plant_rc=0
wait "$(cat "$run/plant.pid")" || plant_rc=$?
echo "$plant_rc" >"$run/plant.exit"
rm -f "$run/plant.pid"
stop_all
exit "$plant_rc"
