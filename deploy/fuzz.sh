#!/usr/bin/env bash
# Builds the spec/campaign fuzz target (tests/fuzz/spec_campaign_fuzz.cc) with clang's
# libFuzzer, ASan and UBSan in build-fuzz/, and runs it on the seed corpus
# (tests/fuzz/corpus, grown in build-fuzz/corpus). Bounded: TRIAX_FUZZ_SECONDS of fuzzing
# (default 60), or exactly TRIAX_FUZZ_RUNS executions when that is set. A broken contract or a
# sanitizer finding fails the script and leaves the input in build-fuzz/crash-*.
# Usage: deploy/fuzz.sh   |   TRIAX_FUZZ_RUNS=1000000 deploy/fuzz.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash deploy/install-deps.sh
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ \
  -DTRIAX_FUZZ=ON -DTRIAX_WERROR=OFF >/dev/null
cmake --build build-fuzz --target spec_campaign_fuzz -j"$(nproc)"
mkdir -p build-fuzz/corpus
if [ -n "${TRIAX_FUZZ_RUNS:-}" ]; then
  bound=(-runs="$TRIAX_FUZZ_RUNS")
else
  bound=(-max_total_time="${TRIAX_FUZZ_SECONDS:-60}")
fi
./build-fuzz/tests/spec_campaign_fuzz "${bound[@]}" -max_len=2048 -timeout=10 \
  -artifact_prefix=build-fuzz/ -print_final_stats=1 build-fuzz/corpus tests/fuzz/corpus
