#!/usr/bin/env bash
# Compares the engine speed of several triax binaries on the bench's dense packing, robust to
# a noisy machine: rounds of short runs, each binary in turn, keeping each one's best figure
# (the run least disturbed by other load). Prints sphere-steps/s (best and median) per binary.
# Usage: bench/compare_engines.sh [-r ROUNDS] [-t THREADS] [-n CLUMPS] [-s STEPS] BIN...
set -euo pipefail
rounds=5 threads=1 clumps=7500 steps=300
while getopts "r:t:n:s:" o; do
  case $o in r) rounds=$OPTARG ;; t) threads=$OPTARG ;; n) clumps=$OPTARG ;; s) steps=$OPTARG ;;
  *) exit 2 ;; esac
done
shift $((OPTIND - 1))
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for ((r = 0; r < rounds; r++)); do
  i=0
  for b in "$@"; do
    "$b" lab bench --clumps "$clumps" --threads "$threads" --steps "$steps" --json 2>/dev/null |
      grep -o '"sphere_steps_per_s":[^,]*' | cut -d: -f2 >>"$tmp/$i"
    i=$((i + 1))
  done
done
i=0
for b in "$@"; do
  sort -g "$tmp/$i" | awk -v b="$b" -v t="$threads" '{v[NR]=$1} END {
    printf "%-40s threads %s  best %.4g  median %.4g sphere-steps/s (%d runs)\n", b, t, v[NR],
      v[int((NR+1)/2)], NR }'
  i=$((i + 1))
done
