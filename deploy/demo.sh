#!/usr/bin/env bash
# The main job: installs what is missing, builds, and runs the demo test (deploy/demo.json,
# about a minute on 2 cores) with live progress; prints the summary and writes
# out/demo/samples.csv and out/demo/result.json.
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/build.sh
./build/client/triax run --local deploy/demo.json --out out/demo
