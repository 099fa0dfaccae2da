#!/usr/bin/env bash
# The sanitizer and fuzzing run of CI (docs/robustness.md). Usage: tests/sanitize.sh PROJECT_ROOT
#  1. build-asan: the unit tests built with -fsanitize=address,undefined (clang, else gcc) and run
#     (the gtest suite; the end-to-end CLI tests are not part of it);
#  2. build-fuzz: the libFuzzer targets of tests/fuzz (clang), each run for FUZZ_SECONDS
#     (default 60) from the seed corpus in tests/fuzz/corpus, both at once.
# Exits non-zero when a test fails, a sanitizer reports, or a fuzzer finds a crash (the input is
# saved as build-fuzz/artifacts/<target>-crash-*). Installs clang and libclang-rt-14-dev with
# apt-get when missing (as root). Environment: FUZZ_SECONDS, JOBS (default: nproc),
# SKIP_ASAN=1 or SKIP_FUZZ=1 to run one half.
set -euo pipefail
root=$(cd "${1:?usage: sanitize.sh PROJECT_ROOT}" && pwd)
fuzz_seconds=${FUZZ_SECONDS:-60}
jobs=${JOBS:-$(nproc)}
start=$(date +%s)
step() { echo "== sanitize: $* ($(($(date +%s) - start)) s)"; }

have_libfuzzer() {
  command -v clang++ >/dev/null && echo 'extern "C" int LLVMFuzzerTestOneInput(const char*, unsigned long) { return 0; }' |
    clang++ -x c++ -fsanitize=fuzzer,address,undefined -o /dev/null - 2>/dev/null
}
if ! have_libfuzzer; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    step "installing clang libclang-rt-14-dev"
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends clang libclang-rt-14-dev >/dev/null
  fi
  have_libfuzzer || { echo "sanitize: clang with libFuzzer is needed (apt-get install clang libclang-rt-14-dev)" >&2; exit 1; }
fi

san="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

if [ "${SKIP_ASAN:-0}" != 1 ]; then
  step "build-asan: configure and build the unit tests"
  cmake -S "$root" -B "$root/build-asan" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g1 -DNDEBUG" -DCMAKE_CXX_FLAGS="$san" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" -DMASKLE_BUILD_BENCH=OFF -DMASKLE_BUILD_FUZZ=OFF >/dev/null
  cmake --build "$root/build-asan" -j"$jobs" --target maskle_tests
  step "build-asan: running the unit tests"
  (cd "$root/build-asan/tests" && ./maskle_tests --gtest_brief=1)
fi

if [ "${SKIP_FUZZ:-0}" != 1 ]; then
  step "build-fuzz: configure and build the fuzz targets"
  cmake -S "$root" -B "$root/build-fuzz" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g1 -DNDEBUG" -DMASKLE_BUILD_FUZZ=ON -DMASKLE_BUILD_TESTS=OFF \
    -DMASKLE_BUILD_BENCH=OFF >/dev/null
  cmake --build "$root/build-fuzz" -j"$jobs" --target fuzz_gltf fuzz_markers
  step "fuzzing each target for ${fuzz_seconds} s"
  mkdir -p "$root/build-fuzz/artifacts"
  pids=()
  for t in gltf markers; do
    work="$root/build-fuzz/corpus-$t"  # grows over runs; the seeds in the tree are never touched
    mkdir -p "$work"
    "$root/build-fuzz/tests/fuzz/fuzz_$t" "$work" "$root/tests/fuzz/corpus/$t" -max_total_time="$fuzz_seconds" \
      -timeout=10 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
      -artifact_prefix="$root/build-fuzz/artifacts/$t-" >"$root/build-fuzz/fuzz_$t.log" 2>&1 &
    pids+=($!)
  done
  status=0
  for i in 0 1; do
    t=$([ $i = 0 ] && echo gltf || echo markers)
    if wait "${pids[$i]}"; then
      echo "fuzz_$t: $(grep -E '^stat::number_of_executed_units' "$root/build-fuzz/fuzz_$t.log" | awk '{print $2}') runs, no crash"
    else
      status=1
      echo "fuzz_$t: FAILED, see build-fuzz/fuzz_$t.log:"
      grep -E 'ERROR|SUMMARY|Test unit written' "$root/build-fuzz/fuzz_$t.log" | head -5
    fi
  done
  [ "$status" = 0 ] || exit 1
fi
step "done"
