#!/usr/bin/env bash
# Reproduces the paper's figures with segway-analysis: Fig. 2 (strip and basin), Fig. 3
# (limit angle against c0), Fig. 4 (transient), the nonlinear domain, the spring study and
# the basin through the board's sensors, into OUT (default docs/figures), and prints the key numbers.
#   tools/dev/figures.sh [OUT] [--quick]   (--quick: skip the spring study and run the sensor
#                                        sweep CI-sized into sensors_basin_quick.*, ~25 min on 2 cores)
set -euo pipefail
. "$(dirname "$0")/lib.sh"
out=docs/figures quick=0
for a in "$@"; do case "$a" in --quick) quick=1 ;; *) out=$a ;; esac; done
mkdir -p "$out"
tools/dev/build.sh >/dev/null
A=build/tools/segway_analysis/segway-analysis

echo "== linear analysis at the paper's values (c0 = 100, b0 = 5, c_v = 4, u0 = 24 V)"
$A linearize --json > "$out/linearize.json"
/usr/bin/python3 tools/dev/report.py linearize "$out/linearize.json"

echo "== Fig. 3: limit angle against c0 (100..500) for b0 = 5, 15, 25"
$A limit-angle --c0 100:500:10 --b0 5,15,25 --csv "$out/fig3_limit_angle.csv" --plot "$out/fig3_limit_angle.png"
grep -E '^(100|500|inf),' "$out/fig3_limit_angle.csv" | sed 's/^/  /'
echo "== the limit angle on each side of a steady motion against its speed"
$A limit-angle --speed 0:2.4:0.1 --csv "$out/limit_speed.csv" --plot "$out/limit_speed.png"

echo "== Fig. 4: transient from phi1 = 12.7, phi2 = -13.5 deg, omega0 = 6 1/s, lambda0 = 3, no voltage bound"
$A transient --lambda0 3 --phi1 12.7 --phi2 -13.5 --omega0 6 --duration 10 \
  --csv "$out/fig4_transient.csv" --plot "$out/fig4_transient.png"
echo "   the same with |u| <= u0 (lambda0 = 3, lambda0 = 2, maxdoa):"
$A transient --saturate --lambda0 3 --duration 10 --csv "$out/fig4_saturated_l3.csv" --plot "$out/fig4_saturated_l3.png"
$A transient --saturate --lambda0 2 --duration 10 --csv "$out/fig4_saturated_l2.csv" --plot "$out/fig4_saturated_l2.png"
$A transient --saturate --controller maxdoa --duration 10 --csv "$out/fig4_saturated_maxdoa.csv" \
  --plot "$out/fig4_saturated_maxdoa.png"

echo "== Fig. 2: controllability strip and basin of attraction (|u| <= u0), 101x101, 20 s horizon"
for l in 3 2; do
  $A doa --lambda0 $l --grid 101x101 --horizon 20 --csv "$out/fig2_doa_l$l.csv" --plot "$out/fig2_doa_l$l.png"
done
for c in maxdoa lqr; do
  $A doa --controller $c --grid 101x101 --horizon 20 --csv "$out/fig2_doa_$c.csv" --plot "$out/fig2_doa_$c.png"
done

echo "== the nonlinear controllability domain, 101x101"
$A domain --grid 101x101 --csv "$out/domain.csv" --plot "$out/domain.png"

if [ "$quick" = 0 ]; then
  echo "== the spring study: strip, nonlinear domain and every law's basin for c0 x b0 (101x101 each)"
  $A spring-study --grid 101x101 --csv "$out/spring_study.csv" --plot "$out/spring_study.png" | tee "$out/spring_study.txt"
fi

if [ "$quick" = 0 ]; then
  echo "== the rider study: m2 = 30..120 kg, one or two unstable modes, region, domain, every law (25x25, < 3 min on 2 cores)"
  $A rider-study --csv "$out/rider_study.csv" --plot "$out/rider_study.png" | grep -v '^[0-9]*,' | tee "$out/rider_study.txt"
fi

if [ "$quick" = 0 ]; then
  echo "== the basin through the board's sensors: wheel encoder x IMU noise, maxdoa, 7x7 grid (~1.5 min on 2 cores)"
  $A sensors --json "$out/sensors_basin.json" --csv "$out/sensors_basin.csv" --out "$out/sensors_basin.png" \
    | tee "$out/sensors_basin.txt"
else
  echo "== the basin through the board's sensors, CI-sized (--quick)"
  $A sensors --quick --csv "$out/sensors_basin_quick.csv" --out "$out/sensors_basin_quick.png"
fi
