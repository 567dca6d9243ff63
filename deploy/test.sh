#!/usr/bin/env bash
# The test command: installs what is missing, builds, runs the whole GoogleTest suite under
# ctest (`-LE validation` excludes nothing today: no test carries that label; it stays for
# any long physics validation labelled so later).
# The Slurm tests (label `slurm`) need the one-node test cluster: it is started here
# (deploy/slurm/test-cluster.sh) and stopped on exit, even on failure. If it cannot start,
# this script says so and fails; the Slurm tests are never skipped.
# Then the fuzz target of the spec and campaign parsers runs for TRIAX_FUZZ_SECONDS (60).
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
export TRIAX_SLURM_DIR=/tmp/triax-slurm  # where tests/CMakeLists.txt expects the cluster
trap 'bash deploy/slurm/test-cluster.sh stop || true' EXIT
if ! bash deploy/slurm/test-cluster.sh start; then
  echo "test.sh: FAILED: the Slurm test cluster did not start (see above); the Slurm tests cannot run" >&2
  exit 1
fi
if [ "${TRIAX_SANITIZE:-0}" = "1" ]; then
  # Debug + ASan runs the engine ~20x slower: the Slurm e2e tests' 90 s job deadlines and the
  # longer physics tests do not fit; the service, store and analysis tests are the point here.
  ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)" -LE "validation|slurm"
else
  ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)" -LE validation
  # The spec/campaign parsers' fuzz target (clang + libFuzzer, build-fuzz/), time-bounded.
  TRIAX_FUZZ_SECONDS="${TRIAX_FUZZ_SECONDS:-60}" bash deploy/fuzz.sh
fi
