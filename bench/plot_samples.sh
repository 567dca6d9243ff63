#!/usr/bin/env bash
# Plots q and eps_V against eps_ax from a samples.csv of `triax run --local` (shear phase).
# Usage: bench/plot_samples.sh DIR/samples.csv OUT.png [TITLE]
set -euo pipefail
CSV="$1"; OUT="$2"; TITLE="${3:-triaxial test}"
TMP=$(mktemp)
# samples.csv: seq,phase,step,time_s,eps_ax,q_pa,p_pa,eps_v,... (the CSV of `triax export`)
awk -F, '$2 == "PHASE_SHEAR"' "$CSV" | tr ',' ' ' > "$TMP"
gnuplot <<GP
set terminal pngcairo size 1100,450 font ",10" noenhanced
set output "$OUT"
set multiplot layout 1,2 title "$TITLE"
set xlabel "axial strain eps_ax (-)"
set ylabel "deviatoric stress q (kPa)"
set grid
plot "$TMP" using 5:(\$6/1000) with lines lw 2 title "q"
set ylabel "volumetric strain eps_V (-), contraction > 0"
plot "$TMP" using 5:8 with lines lw 2 lc rgb "#c0392b" title "eps_V"
unset multiplot
GP
rm -f "$TMP"
echo "wrote $OUT"
