#!/usr/bin/env bash
# Validation against Table 2 of the study: e_0 after isotropic compaction with phi_comp =
# 0.01 deg and 27 deg at each of the seven confining pressures. Compaction only (the shear
# stops at eps_ax = 0.002). Prints a markdown table beside the study's range.
# Usage: [PCS="100000 400000"] bench/table2.sh N [THREADS]     (the study: N = 7500)
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:-1000}"
T="${2:-1}"
TRIAX=./build/client/triax
declare -A LO=([250]=0.473 [2000]=0.473 [10000]=0.466 [40000]=0.451 [100000]=0.426 [200000]=0.392 [400000]=0.339)
declare -A HI=([250]=0.722 [2000]=0.730 [10000]=0.718 [40000]=0.703 [100000]=0.665 [200000]=0.615 [400000]=0.529)
OUT=$(mktemp -d)
echo "| P_c (kPa) | e_0 at phi_comp 0.01 deg | e_0 at 27 deg | study (Table 2) | wall time (s) |"
echo "|---|---|---|---|---|"
for PC in ${PCS:-250 2000 10000 40000 100000 200000 400000}; do
  row=()
  t0=$(date +%s)
  for PHI in 0.01 27; do
    "$TRIAX" run --local --quiet --n "$N" --pc "${PC}Pa" --phi-comp "$PHI" --stop-strain 0.002 \
      --threads "$T" --out "$OUT/$PC-$PHI" --json > "$OUT/$PC-$PHI.json"
    row+=("$(python3 -c "import json;print('%.3f'%json.load(open('$OUT/$PC-$PHI.json'))['e0'])")")
  done
  t1=$(date +%s)
  echo "| $(python3 -c "print($PC/1000)") | ${row[0]} | ${row[1]} | ${LO[$PC]}–${HI[$PC]} | $((t1 - t0)) |"
done
