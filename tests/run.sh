#!/usr/bin/env bash
# Installs what is missing, builds maskle and its tests, runs them (unit + end-to-end), then the
# sanitizer build of the unit tests and the bounded fuzz run.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DMASKLE_BUILD_TESTS=ON -DMASKLE_BUILD_BENCH=ON
cmake --build build -j"$(nproc)"
ctest --test-dir build --output-on-failure --no-tests=error -j"$(nproc)"
# The ASan/UBSan build of the unit tests and a bounded libFuzzer run (docs/robustness.md).
# MASKLE_SANITIZE=0 skips it; FUZZ_SECONDS bounds each fuzz target (default here 30).
if [ "${MASKLE_SANITIZE:-1}" != 0 ]; then
  FUZZ_SECONDS=${FUZZ_SECONDS:-30} bash tests/sanitize.sh .
fi
