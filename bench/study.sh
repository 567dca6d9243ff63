#!/usr/bin/env bash
# The study's record (issue 26): every table and chart that docs/results.md cites, made again
# from the campaign archives, and what of the study has run and what is left.
#
#   bench/study.sh report
#       imports every archive in docs/data/archives/ (and, with TRIAX_SERVER set, every campaign
#       of that daemon, exported read-only; for a campaign in both, the copy with more completed
#       jobs) into a scratch database, starts a scratch triaxd on it (no workers: nothing runs),
#       and writes
#         docs/data/record/s2_{compaction,csl,rattlers}.{txt,json}, docs/img/record/s2_*.png
#             S2 on today's defaults (figure 2's curves at 100 kPa are in s2_csl.png; Table 2 and
#             figure 5 in s2_compaction; figures 6; 7 and 8 in s2_rattlers)
#         docs/data/record/s1_rve.{txt,json}, docs/img/record/s1_rve.png          (S1: figures 3, 4)
#         docs/data/record/speed_accuracy.{txt,json}, docs/img/record/speed_accuracy.png
#         docs/data/record/costs.md   wall time and steps per P_c of every archived job, by default
#         docs/data/record/status.txt what `status` prints
#       An analysis with no job on today's defaults is skipped with a message (its old files are
#       removed, so no chart outlives its data). Stops the scratch daemon at the end.
#   bench/study.sh status
#       what of the study has run and what is left: the archives, and the daemon at
#       TRIAX_SERVER (default 127.0.0.1:50061) when it answers.
#
# Today's defaults: the compaction's steady-flow servo of 2026-12-20 (compaction.servo_memory
# 0.8, gain 1.0, cap 1 m/s, dead band on) and the dt factor 0.3; bench/study_catalog.py sorts
# jobs by it (a spec resolved before 2026-12-20 has no servo_memory). TRIAX, TRIAXD: the
# binaries (default ./build/...).
set -euo pipefail
cd "$(dirname "$0")/.."
TRIAX=${TRIAX:-./build/client/triax}
TRIAXD=${TRIAXD:-./build/server/triaxd}
PY=${PYTHON:-/usr/bin/python3}
ARCHIVES=docs/data/archives
DATA=docs/data/record
IMG=docs/img/record
cmd=${1:?usage: study.sh report | status}

WORK=$(mktemp -d /tmp/triax-record-XXXXXX)
DAEMON_PID=""
cleanup() {
  if [ -n "$DAEMON_PID" ]; then kill "$DAEMON_PID" 2>/dev/null || true; wait "$DAEMON_PID" 2>/dev/null || true; fi
  rm -rf "$WORK"
}
trap cleanup EXIT

# Every archive, plus the live daemon's campaigns when TRIAX_SERVER answers (read only:
# `campaign list` and `campaign export`). Prints the files, one per line.
gather() {
  local live=${1:-}
  ls "$ARCHIVES"/*.json 2>/dev/null || true
  if [ -n "$live" ] && "$TRIAX" --server "$live" campaign list --json > "$WORK/live.json" 2>/dev/null; then
    mkdir -p "$WORK/live"
    for id in $("$PY" -c 'import json,sys; [print(c["id"]) for c in json.load(open(sys.argv[1]))]' "$WORK/live.json"); do
      "$TRIAX" --server "$live" campaign export "$id" -o "$WORK/live/$id.json" >> "$WORK/export.log" 2>&1 && echo "$WORK/live/$id.json"
    done
  elif [ -n "$live" ]; then
    echo "study.sh: no daemon answers at $live; the archives alone" >&2
  fi
}

case "$cmd" in
  status)
    mapfile -t files < <(gather "${TRIAX_SERVER:-127.0.0.1:50061}")
    mapfile -t files < <("$PY" bench/study_catalog.py imports "${files[@]}")
    "$PY" bench/study_catalog.py status "${files[@]}"
    if [ -s "$WORK/live.json" ]; then
      echo
      echo "the daemon at ${TRIAX_SERVER:-127.0.0.1:50061} (its own counts and ETA):"
      "$TRIAX" --server "${TRIAX_SERVER:-127.0.0.1:50061}" campaign list
    fi
    ;;
  report)
    mapfile -t files < <(gather "${TRIAX_SERVER:-}")
    mapfile -t files < <("$PY" bench/study_catalog.py imports "${files[@]}")
    [ ${#files[@]} -gt 0 ] || { echo "study.sh: no archives in $ARCHIVES" >&2; exit 1; }
    mkdir -p "$DATA" "$IMG"
    "$TRIAXD" --db "$WORK/study.db" --import "${files[@]}" > "$WORK/import.log" 2>&1 \
      || { cat "$WORK/import.log" >&2; exit 1; }
    # --workers 0: the imported unfinished jobs stay queued; this daemon only answers queries.
    "$TRIAXD" --listen 127.0.0.1:0 --db "$WORK/study.db" --workers 0 --port-file "$WORK/port" \
      > "$WORK/stdout" 2> "$WORK/triaxd.log" &
    DAEMON_PID=$!
    for _ in $(seq 100); do [ -s "$WORK/port" ] && break; sleep 0.1; done
    [ -s "$WORK/port" ] || { cat "$WORK/triaxd.log" >&2; exit 1; }
    SERVER=127.0.0.1:$(cat "$WORK/port")
    echo "scratch triaxd $DAEMON_PID on $SERVER, ${#files[@]} campaigns imported"
    "$PY" bench/study_catalog.py groups "${files[@]}" > "$WORK/groups"

    # analysis GROUP KIND NAME: `triax analyze KIND` of the group's jobs into $DATA/NAME.{txt,json}
    # and $IMG/NAME.png; skipped (old outputs removed) when the group has no job.
    analysis() {
      local group=$1 kind=$2 name=$3 args=()
      for j in $(awk -v g="$group" '$1 == g {print $2}' "$WORK/groups"); do args+=(--job "$j"); done
      if [ ${#args[@]} -eq 0 ]; then
        echo "skip $kind ($group): no completed job on today's defaults"
        rm -f "$DATA/$name.txt" "$DATA/$name.json" "$IMG/$name.png"
        return 0
      fi
      "$TRIAX" --server "$SERVER" analyze "$kind" "${args[@]}" --plot "$IMG/$name.png" > "$DATA/$name.txt"
      # keys sorted: the same jobs give the same file (protobuf's printer does not fix the order)
      "$TRIAX" --server "$SERVER" analyze "$kind" "${args[@]}" --json \
        | "$PY" -c 'import json, sys; json.dump(json.load(sys.stdin), sys.stdout, sort_keys=True)' > "$DATA/$name.json"
      echo "$kind ($group, $(( ${#args[@]} / 2 )) jobs): $DATA/$name.txt, $IMG/$name.png"
    }
    analysis s2 compaction s2_compaction
    analysis s2 csl s2_csl
    analysis s2 rattlers s2_rattlers
    analysis s1 rve s1_rve
    analysis speed-accuracy speed-accuracy speed_accuracy

    {
      echo "# The study's cost: every completed job of the archives read by \`bench/study.sh report\`"
      echo "# ($(date -u +%F)). Wall time is the job's own (one engine thread, two jobs at once on the"
      echo "# 2-core study daemon at nice 10, beside other work: upper bounds); steps are exact."
      echo "# compaction: 'today' = the steady-flow servo of 2026-12-20 (servo_memory 0.8, gain 1.0,"
      echo "# cap 1 m/s, cloud DefaultCloudFraction(N)); 'before 2026-12-20' = the damped servo (gain"
      echo "# 0.5, cap 0.5 m/s, cloud 0.2)."
      echo
      "$PY" bench/study_catalog.py costs "${files[@]}"
    } > "$DATA/costs.md"
    echo "costs: $DATA/costs.md"
    "$PY" bench/study_catalog.py status "${files[@]}" | sed "s|$WORK/live/|live daemon: |" > "$DATA/status.txt"
    echo "status: $DATA/status.txt"
    ;;
  *)
    echo "study.sh: unknown command $cmd (report, status)" >&2
    exit 2
    ;;
esac
