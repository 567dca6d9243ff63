#!/usr/bin/env bash
# The study carried across machines (issue 15): a campaign's finished jobs live in the
# repository as a campaign archive (docs/data/archives/NAME.json, `triax campaign export`),
# so a fresh machine takes up where the last one stopped.
#
#   bench/study_archive.sh resume [WORKERS]
#       imports every archive in docs/data/archives/ into a new database
#       $STUDY_DIR/study.db ($STUDY_DIR default /work/study), starts triaxd on it (nice 10,
#       WORKERS jobs of one thread, default 2): the jobs that were unfinished at export run
#       again from the start, highest priority first. Prints the daemon's address; the
#       daemon keeps running.
#   bench/study_archive.sh save NAME CAMPAIGN
#       exports CAMPAIGN from $TRIAX_SERVER (default 127.0.0.1:50061) to
#       docs/data/archives/NAME.json (commit it), and writes the campaign table beside it
#       (docs/data/NAME_campaign.txt).
#   bench/study_archive.sh analyze NAME CAMPAIGN...
#       `triax analyze compaction|csl|rattlers` of the campaigns together into
#       docs/data/NAME_KIND.{txt,json} and docs/img/NAME_KIND.png.
set -euo pipefail
cd "$(dirname "$0")/.."
TRIAX=${TRIAX:-./build/client/triax}
TRIAXD=${TRIAXD:-./build/server/triaxd}
STUDY_DIR=${STUDY_DIR:-/work/study}
SERVER=${TRIAX_SERVER:-127.0.0.1:50061}
ARCHIVES=docs/data/archives
cmd=${1:?usage: study_archive.sh resume [WORKERS] | save NAME CAMPAIGN | analyze NAME CAMPAIGN...}
case "$cmd" in
  resume)
    workers=${2:-2}
    mkdir -p "$STUDY_DIR/bin"
    # The daemon runs from copies: rebuilding the checkout does not touch it.
    cp "$TRIAXD" "$TRIAX" "$STUDY_DIR/bin/"
    db="$STUDY_DIR/study.db"
    if [ -e "$db" ]; then
      echo "study_archive.sh: $db exists; remove it or resume by hand" >&2
      exit 1
    fi
    "$STUDY_DIR/bin/triaxd" --db "$db" --import "$ARCHIVES"/*.json
    nohup nice -n 10 "$STUDY_DIR/bin/triaxd" --listen "$SERVER" --db "$db" \
      --workers "$workers" --threads-per-job 1 > "$STUDY_DIR/triaxd.log" 2>&1 &
    for _ in $(seq 100); do grep -q "listening on" "$STUDY_DIR/triaxd.log" 2>/dev/null && break; sleep 0.1; done
    echo "triaxd $! on $SERVER, database $db (log $STUDY_DIR/triaxd.log)"
    "$STUDY_DIR/bin/triax" --server "$SERVER" campaign list
    ;;
  save)
    name=${2:?NAME}
    campaign=${3:?CAMPAIGN}
    mkdir -p "$ARCHIVES"
    "$TRIAX" --server "$SERVER" campaign export "$campaign" -o "$ARCHIVES/$name.json"
    "$TRIAX" --server "$SERVER" campaign show "$campaign" > "docs/data/${name}_campaign.txt"
    ls -l "$ARCHIVES/$name.json"
    ;;
  analyze)
    name=${2:?NAME}
    shift 2
    args=()
    for c in "$@"; do args+=(--campaign "$c"); done
    for kind in compaction csl rattlers; do
      "$TRIAX" --server "$SERVER" analyze "$kind" "${args[@]}" \
        --plot "docs/img/${name}_${kind}.png" > "docs/data/${name}_${kind}.txt"
      "$TRIAX" --server "$SERVER" analyze "$kind" "${args[@]}" --json \
        > "docs/data/${name}_${kind}.json"
      echo "docs/data/${name}_${kind}.txt, docs/img/${name}_${kind}.png"
    done
    ;;
  *)
    echo "study_archive.sh: unknown command $cmd (resume, save, analyze)" >&2
    exit 2
    ;;
esac
