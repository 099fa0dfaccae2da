#!/usr/bin/env bash
# The Blender add-on end to end: rigs the bundled example with `maskle fit` and finds its markers
# with `maskle markers` (the references), then runs tests/e2e/blender_addon_check.py in Debian's
# Blender with the add-on's zip installed into an empty user scripts folder and the maskle module
# on PYTHONPATH. A missing Blender fails. Usage: blender_addon_e2e.sh MASKLE_BINARY PROJECT_ROOT
# PYTHON_MODULE_DIR ADDON_ZIP
set -uo pipefail
bin=$1
root=$2
module_dir=$3
zip=$4
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0
passes=0
pass() { echo "ok   $1"; passes=$((passes + 1)); }
fail() { echo "FAIL $1"; fails=$((fails + 1)); }

ex=$root/examples/mh_neutral
if ! command -v blender >/dev/null 2>&1; then
  fail "Blender add-on check: blender is not installed (run tools/install-deps.sh as root)"
elif [ ! -f "$zip" ]; then
  fail "Blender add-on check: no add-on zip at $zip (build the maskle_blender_zip target)"
elif ! "$bin" fit -i "$ex/face.glb" -m "$ex/markers.json" -o "$tmp/cli.glb" -q 2>"$tmp/err" ||
     ! "$bin" markers -i "$ex/face.glb" -o "$tmp/cli_markers.json" -q 2>>"$tmp/err"; then
  fail "mh_neutral: the CLI references: $(cat "$tmp/err")"
else
  mkdir "$tmp/scripts"
  if BLENDER_USER_SCRIPTS=$tmp/scripts PYTHONPATH=$module_dir \
     blender --background --factory-startup --python-exit-code 1 --python "$here/blender_addon_check.py" -- \
       "$zip" "$ex/face.glb" "$ex/markers.json" "$tmp/cli.glb" "$tmp/cli_markers.json" "$tmp" >"$tmp/blender.out" 2>&1 &&
     grep -q "blender_addon_check: ok" "$tmp/blender.out"; then
    grep '^blender_addon_check: ' "$tmp/blender.out" | grep -v ': ok$' | while read -r line; do echo "     ${line#blender_addon_check: }"; done
    pass "mh_neutral: the Blender add-on rigs the face as the CLI does"
  else
    fail "mh_neutral: Blender add-on: $(grep -E 'blender_addon_check|blender_check|Error|Traceback|line [0-9]' "$tmp/blender.out" | head -n 30)"
  fi
fi

echo "$passes passed, $fails failed, 0 skipped"
[ "$fails" = 0 ]
