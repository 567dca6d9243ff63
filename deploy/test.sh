#!/usr/bin/env bash
# The test command: installs what is missing, builds, runs the whole GoogleTest suite under
# ctest (long physics validations carry the label `validation` and are excluded here; run
# them with `ctest --test-dir build -L validation`).
# Usage: deploy/test.sh            (Release)
#        TRIAX_SANITIZE=1 deploy/test.sh   (Debug + AddressSanitizer + UBSan, in build-asan/)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${TRIAX_SANITIZE:-0}" = "1" ]; then
  export TRIAX_BUILD_DIR=build-asan TRIAX_BUILD_TYPE=Debug
  bash deploy/build.sh -DTRIAX_SANITIZE=ON
else
  bash deploy/build.sh
fi
BUILD_DIR="${TRIAX_BUILD_DIR:-build}"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)" -LE validation
