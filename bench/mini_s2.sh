#!/usr/bin/env bash
# A first, much reduced S2 on one machine, with `triax run --local` (the daemon's campaign
# objects are not built yet: issue 5). N clumps, I_n, 3 phi_comp values per P_c, shear to
# STOP with the critical window in its last quarter. Prints one CSV line per job:
# pc_pa,phi_comp_deg,e0,p_crit_pa,q_crit_pa,e_crit,e_wor_crit,z_crit,rattler_fraction_crit
# Usage: bench/mini_s2.sh [N] [I_n] [STOP]
set -euo pipefail
cd "$(dirname "$0")/.."
N="${1:-400}"; IN="${2:-2e-3}"; STOP="${3:-0.6}"
OUT=$(mktemp -d)
echo "pc_pa,phi_comp_deg,e0,p_crit_pa,q_crit_pa,e_crit,e_wor_crit,z_crit,rattler_fraction_crit"
for PC in 250 2000 10000 40000 100000 200000 400000; do
  for PHI in 0.01 13.5 27; do
    d="$OUT/$PC-$PHI"
    printf '{"num_clumps": %s, "confining_pressure_pa": "%sPa", "compaction": {"friction_deg": %s},
      "shear": {"inertial_number": %s, "stop_strain": %s, "critical_strain_min": %s}}' \
      "$N" "$PC" "$PHI" "$IN" "$STOP" "$(python3 -c "print(0.75*$STOP)")" > "$d.json"
    if ./build/client/triax run --local "$d.json" --quiet --out "$d" --json > "$d.out" 2>/dev/null; then
      python3 -c "
import json; r=json.load(open('$d.out'))
print('$PC,$PHI,%.5f,%.6g,%.6g,%.5f,%.5f,%.4f,%.4f'%(r['e0'],r['p_crit_pa'],r['q_crit_pa'],r['e_crit'],r['e_wor_crit'],r['z_crit'],r['rattler_fraction_crit']))"
    else
      echo "$PC,$PHI,failed,,,,,,"
    fi
  done
done
