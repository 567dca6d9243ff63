#!/usr/bin/env bash
# The engine refactors' safety net: the study's protocol at N = 400 (P_c 100 kPa, the job
# defaults) run at 1 and 2 threads by each given binary, and every sample column that both
# binaries write, but the wall clock, compared between the first binary and each other one
# (columns by name: a newer build may write more).
# Prints one line per binary and thread count: "identical" or the first differing row.
# Usage: bench/bitcheck.sh REF_TRIAX NEW_TRIAX... (exit 1 if any differs)
#        BITCHECK_ARGS="--n 400 --stop-strain 0.3" to change the test.
set -euo pipefail
args=${BITCHECK_ARGS:-"--n 400 --stop-strain 0.3"}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
i=0
for b in "$@"; do
  for t in 1 2; do
    # shellcheck disable=SC2086
    "$b" run --local $args --threads "$t" --out "$tmp/$i-$t" >/dev/null 2>&1
  done
  i=$((i + 1))
done
/usr/bin/python3 - "$tmp" "$#" "$@" <<'PY'
import csv, sys
tmp, n, bins = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
def load(i, t):
    with open(f"{tmp}/{i}-{t}/samples.csv") as f:
        return list(csv.DictReader(f))
status = 0
for t in (1, 2):
    ref = load(0, t)
    for i in range(1, n):
        new = load(i, t)
        cols = [c for c in ref[0] if c in new[0] and c != "wall_time_s"]
        bad = next((k for k, (a, b) in enumerate(zip(ref, new))
                    if any(a[c] != b[c] for c in cols)), None)
        if len(ref) != len(new) or bad is not None:
            print(f"{bins[i]} threads {t}: DIFFERS from {bins[0]} (rows {len(ref)} / {len(new)}, first at {bad})")
            status = 1
        else:
            print(f"{bins[i]} threads {t}: identical ({len(ref)} rows, {len(cols)} columns)")
sys.exit(status)
PY
