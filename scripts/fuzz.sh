#!/usr/bin/env bash
# libFuzzer runs (issue 13; fuzz/README.md): builds the three fuzz targets with clang under ASan +
# UBSan in build-fuzz/ (only they and the library sources they reach, not the whole library),
# then runs each for FUZZ_SECONDS over a scratch copy of its seed corpus in fuzz/corpus/ (what the
# run adds stays in build-fuzz/, never in the repository). Any crash, sanitizer report, leak,
# timeout or broken check fails the run; the input that did it is left in build-fuzz/artifacts/.
#   bash scripts/fuzz.sh [TARGET...]        (default: rig_file pcd reconstruction)
#   FUZZ_SECONDS=30 JOBS=2 FUZZ_DIR=build-fuzz  (the defaults)
set -euo pipefail
cd "$(dirname "$0")/.."
FUZZ_SECONDS=${FUZZ_SECONDS:-30}
JOBS=${JOBS:-2}
FUZZ_DIR=${FUZZ_DIR:-build-fuzz}
FUZZ_CXX=${FUZZ_CXX:-clang++}
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(rig_file pcd reconstruction)

elapsed() { echo "[fuzz] $1: $(( $(date +%s) - $2 )) s"; }

t0=$(date +%s)
# -O1 with line tables, as scripts/sanitize.sh; asserts stay on (no NDEBUG): a fuzzer should
# trip them. The sanitizer flags come from fuzz/CMakeLists.txt.
cmake -S . -B "$FUZZ_DIR" -DCMAKE_BUILD_TYPE=Fuzz -DCMAKE_CXX_COMPILER="$FUZZ_CXX" \
  -DCMAKE_CXX_FLAGS_FUZZ="-O1 -g1" -DMOIRE_PCL_BUILD_FUZZ=ON \
  -DMOIRE_PCL_BUILD_TESTS=OFF -DMOIRE_PCL_BUILD_APPS=OFF -DMOIRE_PCL_BUILD_BENCH=OFF \
  -DMOIRE_PCL_BUILD_EXAMPLES=OFF >/dev/null
cmake --build "$FUZZ_DIR" -j"$JOBS" --target fuzz_targets
elapsed "build" "$t0"

# Leaks are checked per input (libFuzzer -detect_leaks) but not at exit, where LSan reports only
# OpenNI2's drivers, loaded with libpcl_io (scripts/sanitize.sh).
export ASAN_OPTIONS=abort_on_error=1:detect_stack_use_after_return=1:leak_check_at_exit=0
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
status=0
for t in "${targets[@]}"; do
  t0=$(date +%s)
  [ -d "fuzz/corpus/$t" ] || { echo "[fuzz] no target '$t' (fuzz/corpus/$t)" >&2; exit 2; }
  corpus="$FUZZ_DIR/corpus/$t"
  artifacts="$FUZZ_DIR/artifacts/$t/"
  rm -rf "$corpus" "$artifacts"  # what is left there is this run's
  mkdir -p "$corpus" "$artifacts"
  cp fuzz/corpus/"$t"/* "$corpus"/
  # One process, bounded: -max_total_time for the run, -timeout for one input (a hang is a
  # finding), -rss_limit_mb for memory (runaway allocation is one too).
  if ! "$FUZZ_DIR/bin/fuzz_$t" -max_total_time="$FUZZ_SECONDS" -timeout=10 -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix="$artifacts" "$corpus" >"$FUZZ_DIR/fuzz_$t.log" 2>&1; then
    echo "[fuzz] $t: FAILED, the last lines of $FUZZ_DIR/fuzz_$t.log:" >&2
    tail -n 60 "$FUZZ_DIR/fuzz_$t.log" >&2
    status=1
  fi
  grep -E '^(stat::number_of_executed_units|stat::average_exec_per_sec|stat::new_units_added)' "$FUZZ_DIR/fuzz_$t.log" |
    sed "s/^/[fuzz] $t /" || true
  elapsed "$t" "$t0"
done
exit $status
