#!/usr/bin/env bash
# The inertial number at low pressure (issue 11): up to which I_n does the critical state at
# 0.25-10 kPa stay within the seed scatter of the study's I_n = 2e-4? One campaign per P_c
# (the speed-accuracy analysis compares every setting with one reference: the campaign's
# first job, I_n 2e-4 seed 1), each crossing I_n with the seeds, every other field the job
# default (phi_comp 10 deg, shear to eps_ax 0.8, the study's material).
#
# Usage: bench/in_low_pressure.sh submit [N] [SEEDS] [PRIORITY]   (defaults 500, "1,2,3", 5)
#        bench/in_low_pressure.sh analyze NAME CAMPAIGN            (docs/data, docs/img)
# Against $TRIAX_SERVER (default 127.0.0.1:50061). Cost at N = 500: ~50 min of two cores
# for the 27 jobs (the 0.25 kPa ones dominate: the strain rate is I_n sqrt(P_c / rho) / R).
set -euo pipefail
cd "$(dirname "$0")/.."
TRIAX=${TRIAX:-./build/client/triax}
SERVER=${TRIAX_SERVER:-127.0.0.1:50061}
case "${1:-}" in
  submit)
    n=${2:-500}
    seeds=${3:-1,2,3}
    priority=${4:-5}
    dir=$(mktemp -d)
    for pc in 250 2000 10000; do
      cat > "$dir/in_$pc.json" <<JSON
{"name": "I_n at $pc Pa, N = $n",
 "base": {"num_clumps": $n, "confining_pressure_pa": "${pc}Pa", "priority": $priority,
          "compaction": {"friction_deg": 10}, "shear": {"stop_strain": 0.8}},
 "axes": [{"field": "shear.inertial_number", "values": [2e-4, 1e-3, 2e-3]},
          {"field": "seed", "values": [${seeds}]}]}
JSON
      "$TRIAX" --server "$SERVER" campaign submit "$dir/in_$pc.json" -q
    done
    ;;
  analyze)
    name=${2:?NAME}
    campaign=${3:?CAMPAIGN}
    "$TRIAX" --server "$SERVER" analyze speed-accuracy --campaign "$campaign" \
      --plot "docs/img/$name.png" > "docs/data/$name.txt"
    "$TRIAX" --server "$SERVER" analyze speed-accuracy --campaign "$campaign" --json \
      > "docs/data/$name.json"
    echo "docs/data/$name.txt, docs/img/$name.png"
    ;;
  *)
    echo "usage: bench/in_low_pressure.sh submit [N] [SEEDS] [PRIORITY] | analyze NAME CAMPAIGN" >&2
    exit 2
    ;;
esac
