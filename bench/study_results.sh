#!/usr/bin/env bash
# The study's results through the daemon (docs/analyses.md): submits the scaled presets,
# waits for their jobs, then runs every `triax analyze ... --plot` into docs/img/ and keeps
# the tables in docs/data/. Against $TRIAX_SERVER when set, else a triaxd of its own on a
# fresh database (stopped at the end).
#
# Usage: bench/study_results.sh [SCALE] [PRESETS] [WORKERS]
#   SCALE    (0, 1] for s1, s2 and speed-accuracy (stability is fixed: N = 200, 50 jobs);
#            0.02 by default (see src/triaxial/campaign.h for what a scale does)
#   PRESETS  space-separated subset of "s1 s2 speed-accuracy stability"; all by default
#   WORKERS  jobs at once for the self-started daemon; 2
# Timing per preset is printed (wall seconds from submission to the last job's end).
set -euo pipefail
cd "$(dirname "$0")/.."
SCALE="${1:-0.02}"
PRESETS="${2:-s1 s2 speed-accuracy stability}"
WORKERS="${3:-2}"
CLI=./build/client/triax
IMG=docs/img
DATA=docs/data
mkdir -p "$IMG" "$DATA"

DAEMON_PID=""
cleanup() { if [ -n "$DAEMON_PID" ]; then kill "$DAEMON_PID" 2>/dev/null || true; wait "$DAEMON_PID" 2>/dev/null || true; fi; }
trap cleanup EXIT
if [ -z "${TRIAX_SERVER:-}" ]; then
  WORK=$(mktemp -d /tmp/triax-study-XXXXXX)
  ./build/server/triaxd --listen 127.0.0.1:0 --db "$WORK/triax.db" --workers "$WORKERS" \
    > "$WORK/stdout" 2> "$WORK/triaxd.log" &
  DAEMON_PID=$!
  for _ in $(seq 100); do grep -q "listening on" "$WORK/stdout" 2>/dev/null && break; sleep 0.1; done
  export TRIAX_SERVER=$(sed -n 's/^listening on //p' "$WORK/stdout")
  echo "triaxd $DAEMON_PID on $TRIAX_SERVER, database $WORK/triax.db, $WORKERS workers"
fi

# Waits until every job of campaign $1 has ended (`campaign watch` returns then); prints the
# campaign's counts line.
wait_campaign() {
  $CLI campaign watch "$1" > /dev/null || true
  $CLI campaign show "$1" | sed -n '4p'
}

# Submits preset $1 (scaled by $2), waits, and prints "PRESET ID SECONDS".
run_preset() {
  local t0 id
  t0=$(date +%s)
  id=$($CLI campaign submit "$1" --scale "$2" --name "study $1" -q | sed -n 's/^campaign \(c-[^ ]*\) .*/\1/p')
  echo "submitted $1 at scale $2: campaign $id" >&2
  wait_campaign "$id" >&2
  echo "$1 $id $(( $(date +%s) - t0 ))"
}

# Runs analysis $2 of campaign $1 into docs/img/$3.png and docs/data/$3.txt (+ .json).
analyze() {
  $CLI analyze "$2" --campaign "$1" --plot "$IMG/$3.png" "${@:4}" | tee "$DATA/$3.txt"
  $CLI analyze "$2" --campaign "$1" --json "${@:4}" > "$DATA/$3.json"
}

for p in $PRESETS; do
  case "$p" in
    s1)
      read -r _ id secs < <(run_preset s1 "$SCALE")
      echo "s1 at scale $SCALE: $secs s"
      analyze "$id" rve "s1_rve"
      ;;
    s2)
      read -r _ id secs < <(run_preset s2 "$SCALE")
      echo "s2 at scale $SCALE: $secs s"
      analyze "$id" compaction "s2_compaction"
      analyze "$id" csl "s2_csl"
      analyze "$id" rattlers "s2_rattlers"
      ;;
    speed-accuracy)
      read -r _ id secs < <(run_preset speed-accuracy "$SCALE")
      echo "speed-accuracy at scale $SCALE: $secs s"
      analyze "$id" speed-accuracy "speed_accuracy"
      ;;
    stability)
      read -r _ id secs < <(run_preset stability 1)
      echo "stability: $secs s"
      analyze "$id" stability "stability"
      ;;
    *) echo "unknown preset $p" >&2; exit 2 ;;
  esac
done
