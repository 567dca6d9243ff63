#!/usr/bin/env bash
# The main job: installs what is missing, builds, starts triaxd on its embedded default
# (SQLite under ~/.local/share/triax, loopback), submits the demo test (deploy/demo.json:
# 1,000 clumps at 100 kPa, about a minute on 2 cores), watches it live, prints the summary,
# writes its chart to out/demo.png and its samples to out/demo.csv, and stops the daemon.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
mkdir -p out
PORT_FILE=$(mktemp)
./build/server/triaxd --listen 127.0.0.1:0 --port-file "$PORT_FILE" --workers 1 \
  --threads-per-job 2 --log-level warn &
DAEMON=$!
trap 'kill -TERM $DAEMON 2>/dev/null || true; wait $DAEMON 2>/dev/null || true; rm -f "$PORT_FILE"' EXIT
for _ in $(seq 100); do [ -s "$PORT_FILE" ] && break; sleep 0.1; done
SERVER="127.0.0.1:$(cat "$PORT_FILE")"
TRIAX="./build/client/triax --server $SERVER"
echo "triaxd listening on $SERVER"
ID=$($TRIAX submit deploy/demo.json)
echo "submitted job $ID"
$TRIAX watch "$ID"
$TRIAX show "$ID"
$TRIAX export "$ID" --format csv -o out/demo.csv
$TRIAX plot "$ID" -o out/demo.png
echo "wrote out/demo.csv and out/demo.png"
