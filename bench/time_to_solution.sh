#!/usr/bin/env bash
# Time to solution (issue 11): the study's whole drained test at P_c = 100 kPa (phi_comp
# 0.01 deg, I_n 2e-4, shear to eps_ax = 0.8, every other field the job default) for each N
# and thread count; prints steps and wall time per phase and in total, as a markdown table.
# A benchmark, not a test: the N = 7,500 runs take minutes each. Run it on a quiet machine.
# Usage: [TTS_N="1000 7500"] [TTS_THREADS="1 2"] [TTS_SEED=1] [TTS_DT_FACTOR=F]
#        [TTS_KEEP=DIR] bench/time_to_solution.sh
#   TTS_DT_FACTOR: run at this time-step factor instead of the default (e.g. 0.05, the
#   reference of the speed-accuracy study) to compare on the same machine.
set -euo pipefail
cd "$(dirname "$0")/.."
TRIAX=${TRIAX:-./build/client/triax}
OUT=${TTS_KEEP:-$(mktemp -d)}
mkdir -p "$OUT"
SEED=${TTS_SEED:-1}
echo "| N | threads | dt factor | dt [s] | compaction steps | compaction wall [s] | shear steps | shear wall [s] | total steps | total wall [s] | e_0 | q_crit [kPa] | e_crit |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for N in ${TTS_N:-1000 7500}; do
  for T in ${TTS_THREADS:-1 2}; do
    spec="$OUT/spec-n$N-t$T.json"
    numerics="\"threads\": $T"
    [ -n "${TTS_DT_FACTOR:-}" ] && numerics="$numerics, \"time_step_factor\": $TTS_DT_FACTOR"
    cat > "$spec" <<JSON
{"num_clumps": $N, "confining_pressure_pa": 100000, "seed": $SEED,
 "compaction": {"friction_deg": 0.01}, "shear": {"inertial_number": 2e-4, "stop_strain": 0.8},
 "numerics": {$numerics}}
JSON
    "$TRIAX" run --local "$spec" --quiet --out "$OUT/n$N-t$T" > /dev/null
    python3 - "$OUT/n$N-t$T/result.json" "$N" "$T" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
r = d.get("result", d)
def g(m, *names, default=0):
    for n in names:
        if n in m:
            return m[n]
    return default
c, s = g(r, "compaction", default={}), g(r, "shear", default={})
dt, crit = float(g(r, "dt_s", "dtS")), float(g(r, "dt_crit_s", "dtCritS", default=1))
cs, ss = int(g(c, "steps")), int(g(s, "steps"))
cw, sw = float(g(c, "wall_time_s", "wallTimeS")), float(g(s, "wall_time_s", "wallTimeS"))
print(f"| {sys.argv[2]} | {sys.argv[3]} | {dt / crit:.2g} | {dt:.3g} | {cs:,} | {cw:.1f} | {ss:,} | "
      f"{sw:.1f} | {cs + ss:,} | {cw + sw:.1f} | {float(g(r, 'e0')):.4f} | "
      f"{float(g(r, 'q_crit_pa', 'qCritPa')) / 1e3:.1f} | {float(g(r, 'e_crit', 'eCrit')):.4f} |")
PY
  done
done
echo
echo "(outputs in $OUT; machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg))"
