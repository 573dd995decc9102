#!/usr/bin/env bash
# README command 1: installs what is missing, builds Release into build/, and runs the main
# job: the plant, the controller and the supervisor as three processes over Fast DDS on a
# private domain, from the paper's Fig. 4 state with the voltage bound |u| <= u0 in force.
#
#   deploy/demo.sh [--duration S] [--out DIR] [--domain N] [--controller maxdoa|lqr|pole] [--lambda0 L]
#                  [--qos-profile NAME] [--rt-priority P (default 20; 0: normal scheduling)] [--figures]
#                  [--plant simulated|serial] [--board-args "ARGS"] [--hosts local|netns]
#                  [--security [--pki DIR]] [--drive "t:v,t:v,..."] [--view [--view-port P]] [--no-record]
#                  [--identify [--truth "key=value,..."]]
#
# The controller is the config's (maxdoa, docs/controllers.md) unless --controller says otherwise;
# --controller pole --lambda0 3 runs the paper's design (which lets this state fall under 24 V).
# --plant serial runs the plant as the serial bridge to the board emulator segway-board-sim on a
# pty (docs/hardware.md); --board-args passes it imperfections, e.g. "--corrupt-rate 0.01".
# --hosts netns runs each service in its own network namespace over UDP (deploy/hosts.sh, root;
# the namespaces are brought up if needed and left up: deploy/hosts.sh down removes them).
# --security runs the loop with DDS Security (udp family): first the same run over plain UDP,
# then secured, and prints both round trips; it makes a PKI for the domain in OUT/pki
# (deploy/security/make-pki.sh) unless --pki DIR gives one.
# --drive "0:0,2:1.0,8:1.0,10:0" drives instead of catching Fig. 4: from upright at rest,
# segway-drive writes that speed profile (t [s]: v [m/s], linear in between) and the controller
# tracks it within its speed envelope; the run lasts the profile and 4 s more unless --duration
# says otherwise. The summary adds the distance, the speed error in steady cruise, the peak
# voltage and the least margin, and OUT/drive.png.
# --view serves the loop live while it runs: open http://127.0.0.1:8765/ in a browser (the
# segway drawn to scale, rolling plots, the supervisor's mode), or ws://127.0.0.1:8765 in
# Foxglove or Lichtblick. Every run records OUT/run.mcap (all topics; --no-record skips it).
# --identify runs the bring-up of docs/hardware.md on a machine that is not its config: the
# simulated plant (or, with --plant serial, the board emulator, with IMU noise) has its own
# parameters (--truth, default m2 55 kg, c0 110, b0 3.5, c_u 2.4, c_v 3: 10-30 % off), the
# controller excites it for 20 s (--excite chirp, 3 V) from phi1 = 3 deg, then segway-analysis
# identify fits the run and writes OUT/identified.yaml; the true and identified values side by side.
# --figures also regenerates the paper's figures into docs/figures (tools/dev/figures.sh).
set -euo pipefail
. "$(dirname "$0")/../tools/dev/lib.sh"
duration=10 out="runs/$(date +%Y%m%d-%H%M%S)" domain=$((100 + RANDOM % 100)) lambda0='' controller='' profile=default figures=0 rt=20
plant=simulated board_args="" hosts=local profile_given=0 security=0 pki="" drive="" duration_given=0 identify=0
truth="plant.link2.mass=55,plant.spring.stiffness=110,plant.spring.damping=3.5,plant.motor.c_u=2.4,plant.motor.c_v=3"
observe=()
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration=$2; duration_given=1; shift 2 ;;
    --drive) drive=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --domain) domain=$2; shift 2 ;;
    --lambda0) lambda0=$2; shift 2 ;;
    --controller) controller=$2; shift 2 ;;
    --qos-profile) profile=$2; profile_given=1; shift 2 ;;
    --hosts) hosts=$2; shift 2 ;;
    --security) security=1; shift ;;
    --pki) pki=$2; shift 2 ;;
    --figures) figures=1; shift ;;
    --identify) identify=1; shift ;;
    --truth) truth=$2; shift 2 ;;
    --plant) plant=$2; shift 2 ;;
    --board-args) board_args=$2; shift 2 ;;
    --rt-priority) rt=$2; shift 2 ;;
    --view) observe+=(--view); shift ;;
    --view-port) observe+=(--view-port "$2"); shift 2 ;;
    --no-record) observe+=(--no-record); shift ;;
    -h|--help) awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; exit 0 ;;
    *) echo "demo.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
case "$hosts" in
  local) ;;
  netns)
    [ "$profile_given" = 1 ] || profile=udp
    segway_need_netns demo.sh
    ;;
  *) echo "demo.sh: unknown --hosts '$hosts' (local, netns)" >&2; exit 2 ;;
esac
if [ "$security" = 1 ]; then
  [ "$profile_given" = 1 ] || profile=udp
  [ "$profile" = default ] && { echo "demo.sh: --security needs a UDP-only family (udp): shared memory is not protected" >&2; exit 2; }
fi
segway_prepare
A=build/tools/segway_analysis/segway-analysis

echo "== the linear analysis at the paper's values"
sets=()
case "$controller" in
  '') [ -z "$lambda0" ] || sets+=(--set controller.law=pole_placement) ;;
  maxdoa|lqr) sets+=(--set "controller.law=$controller") ;;
  pole|pole_placement) sets+=(--set controller.law=pole_placement) ;;
  *) echo "demo.sh: unknown controller '$controller' (known: maxdoa, lqr, pole)" >&2; exit 2 ;;
esac
[ -z "$lambda0" ] || sets+=(--set "controller.pole_placement.lambda0=$lambda0")
launch_drive=()
if [ -n "$drive" ]; then
  # From upright at rest; the run lasts the profile and 4 s to settle.
  sets+=(--set simulation.initial_state.phi1_deg=0 --set simulation.initial_state.phi2_deg=0
         --set simulation.initial_state.omega0=0)
  last=${drive##*,}
  [ "$duration_given" = 1 ] || duration=$(awk -v t="${last%%:*}" 'BEGIN { print t + 4 }')
  launch_drive=(--drive "$drive")
fi
launch_identify=()
if [ "$identify" = 1 ]; then
  [ -z "$drive" ] || { echo "demo.sh: --identify runs at rest: not with --drive" >&2; exit 2; }
  sets+=(--set simulation.initial_state.phi1_deg=3 --set simulation.initial_state.phi2_deg=0
         --set simulation.initial_state.omega0=0)
  [ "$duration_given" = 1 ] || duration=24
  plant_sets=""
  IFS=, read -ra kvs <<<"$truth"
  for kv in "${kvs[@]}"; do plant_sets+=" --plant-set $kv"; done
  if [ "$plant" = serial ]; then
    board_args+=" --imu-noise 0.002 --imu-rate-noise 0.01$plant_sets"
    # The emulator on this shared VM skips a few ms of frames now and then (docs/faults.md);
    # an identification run rides through them, as the serial tests do.
    sets+=(--set plant.serial.frame_timeout_periods=50)
  else
    launch_identify+=(--plant-args "$plant_sets")
  fi
  launch_identify+=(--controller-args "--excite chirp --excite-amplitude 3 --excite-duration 20")
fi
lin=$(mktemp)
$A linearize --json "${sets[@]}" >"$lin"
note=$(/usr/bin/python3 tools/dev/report.py demo-note "$lin")
rm -f "$lin"
case "$plant" in
  simulated)
    if [ "$hosts" = netns ]; then
      echo "== three processes in three network namespaces over UDP (domain $domain, profile $profile), $duration s at 1 kHz"
      deploy/hosts.sh up | sed 's/^/   /'
    else
      echo "== three processes over Fast DDS (domain $domain, profile $profile), $duration s at 1 kHz"
    fi ;;
  serial) echo "== board emulator on a pty + serial bridge, controller and supervisor over Fast DDS (domain $domain), $duration s at 1 kHz" ;;
  *) echo "demo.sh: unknown plant '$plant' (simulated, serial)" >&2; exit 2 ;;
esac
if [ -n "$drive" ]; then
  echo "   from upright at rest, driving the speed profile $drive [s:m/s]"
elif [ "$identify" = 1 ]; then
  echo "   identification: the plant is not its config ($truth); from phi1 = 3 deg, a 3 V chirp for 20 s"
else
  echo "   initial state: phi1 = 12.7 deg, phi2 = -13.5 deg, omega0 = 6 1/s (Fig. 4)"
fi
segway_shm_clean
rc=0
if [ "$security" = 1 ]; then
  mkdir -p "$out"
  if [ -z "$pki" ]; then
    pki="$out/pki"
    deploy/security/make-pki.sh "$pki" --domain "$domain" | sed 's/^/   /'
  fi
  echo "== first over plain UDP ($out/plain), then with DDS Security ($out), the same $duration s"
  deploy/launch.sh run "$out/plain" --domain "$domain" --duration "$duration" --qos-profile "$profile" --rt-priority "$rt" \
    --plant "$plant" --board-args "$board_args" --hosts "$hosts" -- "${sets[@]}" || rc=$?
  sets+=(--security-pki "$(cd "$pki" && pwd)")
fi
deploy/launch.sh run "$out" --domain "$domain" --duration "$duration" --qos-profile "$profile" --rt-priority "$rt" \
  --plant "$plant" --board-args "$board_args" --hosts "$hosts" "${launch_drive[@]}" "${launch_identify[@]}" \
  "${observe[@]}" -- "${sets[@]}" || rc=$?
/usr/bin/python3 tools/dev/summarize.py "$out" --note "$note" || { [ "$rc" -ne 0 ] || rc=1; }
if [ "$identify" = 1 ]; then
  echo "== segway-analysis identify --run $out (stage 1 linear, stage 2 output error with Ceres)"
  $A identify --run "$out" --json "$out/identify.json" --write-config "$out/identified.yaml" "${sets[@]}" \
    >"$out/identify.txt" || rc=$?
  [ -f "$out/identify.json" ] && /usr/bin/python3 tools/dev/report.py identify "$out/identify.json" "$truth"
  echo "   the whole fit: $out/identify.txt; the config with the identified plant: $out/identified.yaml"
fi
if [ "$security" = 1 ]; then
  /usr/bin/python3 tools/dev/report.py security-rtt "$out/plain/plant.json" "$out/plant.json"
fi
if [ "$figures" = 1 ]; then tools/dev/figures.sh docs/figures; fi
exit "$rc"
