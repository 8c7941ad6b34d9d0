#!/usr/bin/env bash
# ---------------------------------------------------------------------------
# fuzz.sh: runs every libFuzzer target of tests/fuzz/ (one per loader) for a bounded time and prints
# one table: target, seconds, executions, exec/s, corpus size, findings. Exits non-zero on any
# finding (a crash, a sanitizer report, a hang, an out-of-memory), whose input is kept in
# build-fuzz/findings/<target>/; copy it into tests/fuzz/regressions/<target>/ with a name saying
# what it is once it is fixed (tests/fuzz/README.md).
#
#   scripts/fuzz.sh [SECONDS]        SECONDS per target (default 60)
#
# Environment (defaults in brackets):
#   FUZZ_TARGETS     the targets to run, e.g. "unit_card bed_file"   [every tests/fuzz/fuzz_*.cpp]
#   FUZZ_WORKERS     fuzzing processes per target, sharing its corpus (libFuzzer's -jobs=N
#                    -workers=N); the executions are summed over them; 1: one process   [nproc]
#   FUZZ_BUILD_JOBS  parallel compile jobs                          [nproc]
#   FUZZ_TIMEOUT     seconds one input may take before it is a hang [10]
#   FUZZ_RSS_MB      memory limit of a target, MB                   [2048]
#   FUZZ_ARGS        more libFuzzer options for every target        []
#
# Builds build-fuzz/ (clang 14, -DNTSU_FUZZ=ON: AddressSanitizer and UndefinedBehaviorSanitizer, every
# library with fuzzer coverage, and libstdc++'s assertions); installs clang-14, libfuzzer-14-dev,
# libomp-14-dev and the project's dependencies (scripts/install-deps.sh) with apt-get when they are
# missing (Debian 12, as root). The working corpus of a target is
# build-fuzz/corpus/<target>, seeded from tests/fuzz/corpus/<target>; the regressions are read too.
# ---------------------------------------------------------------------------
set -euo pipefail

SECONDS_PER_TARGET=${1:-60}
if ! [[ $SECONDS_PER_TARGET =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: $0 [SECONDS]   (a whole number of seconds per target, default 60)" >&2
  exit 2
fi
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$ROOT"
BUILD=build-fuzz
JOBS=${FUZZ_BUILD_JOBS:-$(nproc)}
WORKERS=${FUZZ_WORKERS:-$(nproc)}
if ! [[ $WORKERS =~ ^[1-9][0-9]*$ ]]; then
  echo "fuzz.sh: FUZZ_WORKERS must be a whole number >= 1 (got '$WORKERS')" >&2
  exit 2
fi
TIMEOUT=${FUZZ_TIMEOUT:-10}
RSS_MB=${FUZZ_RSS_MB:-2048}

# ---- the compiler, libFuzzer and the project's dependencies (Debian 12 packages) ------------
missing=()
for p in clang-14 libfuzzer-14-dev libomp-14-dev; do  # libomp: clang's OpenMP (the DEM engine)
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
SUDO=
[ "$(id -u)" -eq 0 ] || SUDO=sudo
if [ ${#missing[@]} -gt 0 ]; then
  echo "fuzz.sh: installing ${missing[*]}" >&2
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi
# the project's own (as root; it installs only what is missing)
[ "$(id -u)" -ne 0 ] || bash scripts/install-deps.sh >/dev/null

# ---- the targets ---------------------------------------------------------------------------
if [ -n "${FUZZ_TARGETS:-}" ]; then
  read -r -a targets <<<"$FUZZ_TARGETS"
else
  targets=()
  for f in tests/fuzz/fuzz_*.cpp; do
    t=$(basename "$f" .cpp)
    targets+=("${t#fuzz_}")
  done
fi
for t in "${targets[@]}"; do
  [ -f "tests/fuzz/fuzz_$t.cpp" ] || { echo "fuzz.sh: no target '$t' (tests/fuzz/fuzz_$t.cpp)" >&2; exit 2; }
done

# ---- build ---------------------------------------------------------------------------------
# _GLIBCXX_ASSERTIONS: libstdc++ checks what the sanitizers do not see (an empty optional
# dereferenced, an index past a vector's size inside its capacity)
CC=clang-14 CXX=clang++-14 cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DNTSU_FUZZ=ON \
  -DNTSU_BUILD_PYTHON=OFF -DCMAKE_CXX_FLAGS=-D_GLIBCXX_ASSERTIONS >"$BUILD.configure.log" 2>&1 ||
  { cat "$BUILD.configure.log" >&2; echo "fuzz.sh: configuring $BUILD failed" >&2; exit 1; }
build_targets=()
for t in "${targets[@]}"; do build_targets+=("fuzz_$t"); done
cmake --build "$BUILD" -j "$JOBS" --target "${build_targets[@]}"

# ---- fuzz ----------------------------------------------------------------------------------
export OMP_WAIT_POLICY=PASSIVE
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
# While fuzzing, AddressSanitizer records no stack for each allocation (malloc_context_size=0) and
# does not fill new blocks with a pattern (max_malloc_fill_size=0): what it detects is the same, a
# report names the access's stack but not where the block was allocated or freed, and the
# fuzzers run about 10 % faster (the loaders allocate a string or a vector for every cell and
# every message). Replay a finding as below for a report with every stack.
export ASAN_OPTIONS=${ASAN_OPTIONS:-malloc_context_size=0:max_malloc_fill_size=0}
rows=()
total_findings=0
for t in "${targets[@]}"; do
  corpus=$BUILD/corpus/$t
  findings=$BUILD/findings/$t
  log=$BUILD/fuzz-$t.log
  mkdir -p "$corpus"
  rm -rf "$findings"
  mkdir -p "$findings"
  cp -n tests/fuzz/corpus/"$t"/* "$corpus"/ 2>/dev/null || true
  opts=()
  [ -f "tests/fuzz/$t.dict" ] && opts+=("-dict=$ROOT/tests/fuzz/$t.dict")
  more=()  # corpus directories after the first are read, never written
  [ -d "tests/fuzz/regressions/$t" ] && more+=("$ROOT/tests/fuzz/regressions/$t")
  # With several workers, WORKERS independent libFuzzer processes on the one corpus directory
  # (-jobs=N -workers=N): each adds what it finds there and rereads the others' finds; each writes
  # fuzz-<job>.log into its own log directory, and the executions are the sum over the logs. A
  # crash, timeout or out-of-memory in any of them keeps its input under -artifact_prefix and fails
  # the run, as a single process does.
  logs=$ROOT/$BUILD/fuzz-logs/$t
  rm -rf "$logs"
  mkdir -p "$logs"
  [ "$WORKERS" -gt 1 ] && opts+=("-jobs=$WORKERS" "-workers=$WORKERS")
  echo "fuzz.sh: fuzz_$t for $SECONDS_PER_TARGET s on $WORKERS worker(s) (log $log)" >&2
  rc=0
  # shellcheck disable=SC2086  # FUZZ_ARGS is a list of options
  (cd "$logs" && "$ROOT/$BUILD/tests/fuzz/fuzz_$t" -max_total_time="$SECONDS_PER_TARGET" -print_final_stats=1 \
    -timeout="$TIMEOUT" -rss_limit_mb="$RSS_MB" -artifact_prefix="$ROOT/$findings/" ${FUZZ_ARGS:-} \
    "${opts[@]}" "$ROOT/$corpus" "${more[@]}") >"$log" 2>&1 || rc=$?
  # One process writes its statistics to its output (the log). Several write theirs to their
  # fuzz-<job>.log, which the controlling process also copies into its output as each job ends: the
  # executions are summed over the job logs alone, each counted once.
  stats=("$log")
  if [ "$WORKERS" -gt 1 ]; then
    stats=("$logs"/fuzz-*.log)
    [ -e "${stats[0]}" ] || stats=(/dev/null)
  fi
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "${stats[@]}" | awk '{ n += $1 } END { print n + 0 }')
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "${stats[@]}" | awk '{ n += $1 } END { print n + 0 }')
  size=$(find "$corpus" -type f | wc -l)
  found=$(find "$findings" -type f | wc -l)
  if [ "$rc" -ne 0 ] && [ "$found" -eq 0 ]; then found=1; fi  # e.g. a crash in start-up
  total_findings=$((total_findings + found))
  rows+=("$(printf '%-18s %8s %12s %9s %8s %9s' "$t" "$SECONDS_PER_TARGET" "${execs:-?}" "${rate:-?}" "$size" "$found")")
  if [ "$found" -gt 0 ]; then
    echo "fuzz.sh: fuzz_$t: $found finding(s) in $findings/ (rc $rc); the report:" >&2
    grep -m 1 -A 12 -E '^==[0-9]+==ERROR|runtime error|ntsu fuzz finding|^ALARM|out-of-memory' "$log" >&2 || tail -n 20 "$log" >&2
  fi
done

printf '\n%-18s %8s %12s %9s %8s %9s   (%s worker(s) each)\n' target seconds executions exec/s corpus findings "$WORKERS"
printf '%s\n' "${rows[@]}"
if [ "$total_findings" -gt 0 ]; then
  echo "fuzz.sh: $total_findings finding(s); inputs in $BUILD/findings/<target>/" >&2
  exit 1
fi
echo "fuzz.sh: no findings"
