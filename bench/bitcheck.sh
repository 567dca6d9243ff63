#!/usr/bin/env bash
# The engine refactors' safety net: the study's protocol at N = 400 (P_c 100 kPa, the job
# defaults) run to the end at 1 and 2 threads by each given binary, and every sample column
# but the wall clock compared between the first binary and each other one.
# Prints one line per binary and thread count: "identical" or the first differing row.
# Usage: bench/bitcheck.sh REF_TRIAX NEW_TRIAX... (exit 1 if any differs)
#        BITCHECK_ARGS="--n 400 --stop-strain 0.3" to change the test.
set -euo pipefail
args=${BITCHECK_ARGS:-"--n 400 --stop-strain 0.3"}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
status=0
i=0
for b in "$@"; do
  for t in 1 2; do
    # shellcheck disable=SC2086
    "$b" run --local $args --threads "$t" --out "$tmp/$i-$t" >/dev/null 2>&1
    # every column but the last (wall_time_s)
    sed 's/,[^,]*$//' "$tmp/$i-$t/samples.csv" >"$tmp/$i-$t.cmp"
  done
  i=$((i + 1))
done
i=0
for b in "$@"; do
  for t in 1 2; do
    if [ "$i" -gt 0 ]; then
      if cmp -s "$tmp/0-$t.cmp" "$tmp/$i-$t.cmp"; then
        echo "$b threads $t: identical ($(wc -l <"$tmp/$i-$t.cmp") rows)"
      else
        echo "$b threads $t: DIFFERS from $1"
        diff "$tmp/0-$t.cmp" "$tmp/$i-$t.cmp" | head -4
        status=1
      fi
    fi
  done
  i=$((i + 1))
done
exit $status
