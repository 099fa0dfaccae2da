#!/usr/bin/env bash
# Installs what maskle needs on Debian 12 (as root), only what is missing: the build tools and
# libraries from Debian's packages, and the test clients (Khronos glTF-Validator) from npm into
# tests/e2e/node_modules. Safe to run again.
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)

packages=(cmake g++ make pkg-config libtinygltf-dev libglm-dev libembree-dev libcgal-dev nlohmann-json3-dev
          libcli11-dev libeigen3-dev libtbb-dev libstb-dev libgtest-dev libbenchmark-dev python3-numpy
          libdraco-dev libmeshoptimizer-dev clang libclang-rt-14-dev time)
# The Python module (src/python, docs/python.md) and its tests.
packages+=(python3-dev pybind11-dev python3-pytest)
# Blender (Debian's 3.4) runs the glTF import check of the clients e2e (tests/e2e/blender_check.py).
packages+=(blender)
# A single-node Slurm and its authentication daemon run the farm e2e (tests/e2e/slurm_e2e.sh) from a
# temporary folder of its own; it uses neither their system services nor their files under /etc.
packages+=(slurm-wlm munge)
# assimp's glTF test models (/usr/share/assimp/models/glTF, glTF2): the inputs of tests/e2e/wild_e2e.sh.
packages+=(assimp-testmodels)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Node.js and npm may come from elsewhere than Debian (e.g. NodeSource's nodejs bundles npm):
# install Debian's only when the commands are missing.
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)
if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# Test clients from npm (Khronos glTF-Validator, three.js, gltf-transform for compressed inputs;
# versions pinned in tests/e2e/package.json).
if [ ! -d "$here/tests/e2e/node_modules/gltf-validator" ] || [ ! -d "$here/tests/e2e/node_modules/three" ] ||
   [ ! -d "$here/tests/e2e/node_modules/@gltf-transform/cli" ]; then
  echo "install-deps: npm install in tests/e2e"
  (cd "$here/tests/e2e" && npm install --no-audit --no-fund --loglevel=error >/dev/null)
fi
