#!/usr/bin/env bash
# The whole project and test suite under AddressSanitizer (with LeakSanitizer) and
# UndefinedBehaviorSanitizer (issue 15), in its own build folder:
#
#   scripts/sanitize.sh                 # configure + build build-sanitize/, run the suite there
#   scripts/sanitize.sh -R cli.dem      # extra arguments go to ctest (choose tests)
#   BUILD=dir SANITIZE=address,undefined scripts/sanitize.sh
#
# Every report fails: UBSan does not recover (-fno-sanitize-recover=all), and each sanitizer's
# reports go to files under BUILD/sanitizer-reports/ (log_path), because most command-line tests
# keep ntsu's stderr in their own logs. The run fails when a test fails or any report file exists;
# the reports are printed.
#
# Left out of this run, and why:
#   - the Python module (an ASan-built extension cannot load into Debian's uninstrumented python3
#     without preloading libasan): NTSU_BUILD_PYTHON=OFF, so python.pytest does not exist here;
#   - nothing else: every other test of the ordinary suite runs, with its timeout scaled by
#     NTSU_TEST_TIMEOUT_SCALE (sanitized code runs 2-3x slower).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD:-build-sanitize}
SANITIZE=${SANITIZE:-address,undefined}

cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DNTSU_SANITIZE="$SANITIZE" \
  -DNTSU_BUILD_PYTHON=OFF -DNTSU_TEST_TIMEOUT_SCALE=4
cmake --build "$BUILD" -j"$(nproc)"

reports=$(cd "$BUILD" && pwd)/sanitizer-reports
rm -rf "$reports"
mkdir -p "$reports"
# detect_leaks: LeakSanitizer at exit; abort_on_error=0 keeps the exit code (1) that tests see
export ASAN_OPTIONS="log_path=$reports/asan:detect_leaks=1:halt_on_error=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="log_path=$reports/ubsan:print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
status=0
ctest --test-dir "$BUILD" --output-on-failure -j"$(nproc)" "$@" || status=$?

found=$(find "$reports" -type f | sort)
if [ -n "$found" ]; then
  echo "sanitize.sh: $(echo "$found" | wc -l) sanitizer report(s):" >&2
  for f in $found; do
    echo "==== $f" >&2
    head -n 60 "$f" >&2
  done
  exit 1
fi
if [ "$status" -ne 0 ]; then
  echo "sanitize.sh: tests failed under $SANITIZE (no sanitizer report)" >&2
  exit "$status"
fi
echo "sanitize.sh: the suite passed under $SANITIZE with 0 sanitizer reports."
