#!/usr/bin/env bash
# triax against LIGGGHTS on the same packing, in one run (a benchmark, not a CI test).
#
#   bench/liggghts_compare.sh [-c CLUMPS] [-s STEPS] [-w WARMUP] [-r ROUNDS] [-t "1 2"] [TRIAX]
#
# 1. `triax lab bench --export-liggghts` writes the cached dense packing (CLUMPS tetrahedral
#    clumps at 100 kPa) as a LIGGGHTS data file plus its variables (time step, skin, walls,
#    contact law);
# 2. each round runs, per thread count T, `triax lab bench --threads T --steps STEPS --json`
#    and `mpirun -np T liggghts -in bench/liggghts_bench.in` (WARMUP steps, then STEPS timed:
#    LIGGGHTS' own "Loop time"), interleaved, so a slow spell of the machine hits both;
# 3. prints one line per run and, per engine and T, the best and the median sphere-steps/s
#    over the rounds, and triax / LIGGGHTS of the best figures.
# Needs Debian's `liggghts` (apt-get install --no-install-recommends liggghts) and mpirun.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
clumps=7500 steps=300 warmup=50 rounds=3 threads="1 2"
while getopts "c:s:w:r:t:" o; do
  case "$o" in
    c) clumps="$OPTARG" ;; s) steps="$OPTARG" ;; w) warmup="$OPTARG" ;;
    r) rounds="$OPTARG" ;; t) threads="$OPTARG" ;; *) exit 2 ;;
  esac
done
shift $((OPTIND - 1))
triax="${1:-$here/../build/client/triax}"
command -v liggghts >/dev/null || { echo "liggghts is not installed (apt-get install liggghts)" >&2; exit 2; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

"$triax" lab bench --clumps "$clumps" --threads 1 --steps 1 --export-liggghts "$work/pack" \
  --json > /dev/null
spheres=$(awk '/^variable spheres/ {print $4}' "$work/pack.vars")
echo "packing: $clumps clumps, $spheres spheres; $steps timed steps after $warmup (LIGGGHTS)"
echo "liggghts: $(liggghts -h 2>/dev/null | head -1)"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"

results="$work/results.txt"
for ((k = 1; k <= rounds; k++)); do
  for t in $threads; do
    j=$("$triax" lab bench --clumps "$clumps" --threads "$t" --steps "$steps" --json)
    sps=$(echo "$j" | sed -n 's/.*"sphere_steps_per_s": *\([0-9.eE+-]*\).*/\1/p')
    echo "triax $t $sps" >> "$results"
    printf 'round %d  triax     %d thread(s)  %.3e sphere-steps/s\n' "$k" "$t" "$sps"
    (cd "$work" && mpirun --allow-run-as-root --oversubscribe -np "$t" liggghts \
      -in "$here/liggghts_bench.in" -var prefix "$work/pack" -var steps "$steps" \
      -var warmup "$warmup" -log none > "$work/lig.out" 2>&1) || { tail -20 "$work/lig.out"; exit 1; }
    loop=$(awk '/^Loop time of/ {t = $4} END {print t}' "$work/lig.out")
    contacts=$(awk '/^ *[0-9]+ +[0-9]+ +[0-9.eE+-]+ +[0-9]+ *$/ {c = $4} END {print c}' "$work/lig.out")
    lsps=$(awk -v n="$spheres" -v s="$steps" -v t="$loop" 'BEGIN {printf "%.6e", n * s / t}')
    echo "liggghts $t $lsps" >> "$results"
    printf 'round %d  LIGGGHTS  %d proc(s)    %.3e sphere-steps/s  (%s s for %d steps; %s sphere-sphere contact ends)\n' \
      "$k" "$t" "$lsps" "$loop" "$steps" "$contacts"
  done
done

echo
echo "engine    threads  best         median       (over $rounds rounds)"
for t in $threads; do
  for e in triax liggghts; do
    awk -v e="$e" -v t="$t" '$1 == e && $2 == t {print $3}' "$results" | sort -g |
      awk -v e="$e" -v t="$t" '{v[NR] = $1} END {m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2;
        printf "%-9s %-8d %.3e    %.3e\n", e, t, v[NR], m}'
  done
  awk -v t="$t" '$2 == t {if ($3 > b[$1]) b[$1] = $3} END {printf "triax / LIGGGHTS at %d: %.2fx (best against best)\n", t, b["triax"] / b["liggghts"]}' "$results"
done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
