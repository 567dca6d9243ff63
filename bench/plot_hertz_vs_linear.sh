#!/usr/bin/env bash
# The study's test at N = 1,000 under the linear law and under Hertz-Mindlin (E 1e8 Pa,
# nu 0.25, the job defaults), seed 1, 1 thread: q, eps_V, e and rattlers against eps_ax,
# side by side (issue 25). Reruns the two tests unless DIR already holds them.
# Usage: bench/plot_hertz_vs_linear.sh [DIR] [OUT.png]
set -euo pipefail
cd "$(dirname "$0")/.."
DIR=${1:-docs/data/hertz_vs_linear_n1000}
OUT=${2:-docs/img/hertz_vs_linear_n1000.png}
TRIAX=${TRIAX:-./build/client/triax}
mkdir -p "$DIR"
for law in linear hertz; do
  if [ ! -s "$DIR/${law}_samples.csv" ]; then
    extra=""
    [ "$law" = hertz ] && extra="--material-contact-model hertz-mindlin"
    # shellcheck disable=SC2086
    "$TRIAX" run --local --n 1000 --threads 1 $extra --out "$DIR/$law" >/dev/null
    mv "$DIR/$law/samples.csv" "$DIR/${law}_samples.csv"
    mv "$DIR/$law/result.json" "$DIR/${law}_result.json"
    rmdir "$DIR/$law"
  fi
  awk -F, '$2 == "PHASE_SHEAR"' "$DIR/${law}_samples.csv" | tr ',' ' ' >"$DIR/.${law}.dat"
done
gnuplot <<GP
set terminal pngcairo size 1200,800 font ",10" noenhanced
set output "$OUT"
set multiplot layout 2,2 title "N = 1,000, P_c 100 kPa, phi_comp 0.01 deg, seed 1: linear law (SPEC 2) and Hertz-Mindlin (E 1e8 Pa, nu 0.25)"
set xlabel "axial strain eps_ax (-)"
set xrange [0:0.8]
set grid
set key bottom right
set ylabel "deviatoric stress q (kPa)"
set yrange [0:*]
plot "$DIR/.linear.dat" using 5:(\$6/1000) with lines lw 2 lc rgb "#1f77b4" title "linear", \
     "$DIR/.hertz.dat" using 5:(\$6/1000) with lines lw 2 lc rgb "#d62728" title "Hertz-Mindlin"
set ylabel "volumetric strain eps_V (-), contraction > 0"
set yrange [*:*]
set key top right
plot "$DIR/.linear.dat" using 5:8 with lines lw 2 lc rgb "#1f77b4" title "linear", \
     "$DIR/.hertz.dat" using 5:8 with lines lw 2 lc rgb "#d62728" title "Hertz-Mindlin"
set ylabel "void ratio e (-)"
set yrange [*:*]
set key bottom right
plot "$DIR/.linear.dat" using 5:9 with lines lw 2 lc rgb "#1f77b4" title "linear", \
     "$DIR/.hertz.dat" using 5:9 with lines lw 2 lc rgb "#d62728" title "Hertz-Mindlin"
set ylabel "rattlers (% of particles)"
set yrange [0:3]
set key top left
plot "$DIR/.linear.dat" using 5:(\$11/10) with lines lw 2 lc rgb "#1f77b4" title "linear", \
     "$DIR/.hertz.dat" using 5:(\$11/10) with lines lw 2 lc rgb "#d62728" title "Hertz-Mindlin"
unset multiplot
GP
rm -f "$DIR"/.linear.dat "$DIR"/.hertz.dat
echo "wrote $OUT"
