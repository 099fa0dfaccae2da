#!/usr/bin/env bash
# Installs what is missing, builds maskle, rigs the bundled example face with the default Maskle.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release -DMASKLE_BUILD_TESTS=OFF -DMASKLE_BUILD_BENCH=OFF
cmake --build build -j"$(nproc)" --target maskle
mkdir -p out
build/maskle fit -i examples/mh_neutral/face.glb -m examples/mh_neutral/markers.json -o out/mh_neutral_rigged.glb -v --report out/mh_neutral_report.json
echo "wrote out/mh_neutral_rigged.glb and out/mh_neutral_report.json"
