# Shared by the end-to-end scripts (sourced): arguments MASKLE_BINARY PROJECT_ROOT, a temporary
# directory removed on exit, pass/fail counting, expect, the Khronos validator and the benchmark
# cases' folder.
bin=$1
root=$2
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0
pass() { echo "ok   $1"; }
fail() { echo "FAIL $1"; fails=$((fails + 1)); }
validate() { node "$here/validate.js" "$@"; }
# The benchmark cases (cases/<case>/face.glb, markers.json, gold.glb; not in this repository):
# MASKLE_BENCH_DIR (ctest sets it from the CMake cache variable of the same name), else
# ../shared/bench beside the checkout. Scripts skip what needs them, with a message, when absent.
bench=${MASKLE_BENCH_DIR:-$root/../shared/bench}

# expect CODE NAME PATTERN -- command...: the exit code is CODE and stderr contains PATTERN (when
# not empty). For CODE != 0 also: the error is one line (a usage error, NAME starting with "usage",
# may add help text) and no $tmp/x.glb was written (commands expected to fail write there).
# stdout is left in $tmp/out, stderr in $tmp/err.
expect() {
  local code=$1 name=$2 pattern=$3
  shift 4
  rm -f "$tmp/x.glb"
  "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$?
  if [ "$rc" != "$code" ]; then fail "$name: exit $rc, expected $code ($(head -c 300 "$tmp/err"))"; return; fi
  if [ -n "$pattern" ] && ! grep -q -- "$pattern" "$tmp/err"; then fail "$name: stderr lacks '$pattern': $(cat "$tmp/err")"; return; fi
  if [ "$code" != 0 ] && [ "${name#usage}" = "$name" ] && [ "$(grep -c . "$tmp/err")" != 1 ]; then fail "$name: error is not one line: $(cat "$tmp/err")"; return; fi
  if [ "$code" != 0 ] && [ -e "$tmp/x.glb" ]; then fail "$name: an output was written"; return; fi
  pass "$name"
}
