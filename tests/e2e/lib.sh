# Shared by the end-to-end scripts (sourced): arguments MASKLE_BINARY PROJECT_ROOT, a temporary
# directory removed on exit, pass/fail counting and the Khronos validator.
bin=$1
root=$2
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0
pass() { echo "ok   $1"; }
fail() { echo "FAIL $1"; fails=$((fails + 1)); }
validate() { node "$here/validate.js" "$@"; }
