#!/usr/bin/env bash
# Sanitizer checks (issue 13); .ci/run runs `all`.
#   asan  AddressSanitizer + UndefinedBehaviorSanitizer: the library, the unit tests of the code
#         that reads files, renders, reconstructs and runs threads (tests/CMakeLists.txt,
#         MOIRE_ASAN_TESTS), and the apps the hostile-input battery runs; then those tests, two at a
#         time, and that battery.
#   tsan  ThreadSanitizer: the library and the grabber tests.
#   all   asan, then tsan.
#   extended  asan with the library-level binaries CI leaves out as well (test_family_quality,
#         test_reconstruction, ...; MOIRE_ASAN_EXTENDED_TESTS): by hand, about 15 min more here.
# Instrumented code is built with clang (it compiles these sources about twice as fast as GCC
# does with the same instrumentation: 19 s against 35 s of CPU for src/grabber/stereo_moire_grabber.cpp
# at -O1 with ASan+UBSan), at -O1 with line tables only (-g1), the renderer's two files at -O2
# with a higher inlining threshold (CMakeLists.txt says why), and only the targets the checks
# need, so that the whole CI stays within its time limit on two cores. Any report fails the run.
#   bash scripts/sanitize.sh [asan|tsan|all|extended]     (default: all)
#   JOBS=2 ASAN_DIR=build-asan TSAN_DIR=build-tsan  (the defaults)
set -euo pipefail
cd "$(dirname "$0")/.."
what=${1:-all}
JOBS=${JOBS:-$(nproc)}
ASAN_DIR=${ASAN_DIR:-build-asan}
TSAN_DIR=${TSAN_DIR:-build-tsan}
SAN_CXX=${SAN_CXX:-$(command -v clang++ || command -v g++)}

# Eigen's own aligned allocator in instrumented code would meet Debian PCL's plain free() (and
# the other way round): ASan reports a bad free that is not one. glibc's malloc is 16-byte
# aligned, which is all Eigen needs here.
COMMON_FLAGS="-O1 -g1 -DNDEBUG -fno-omit-frame-pointer -DEIGEN_MALLOC_ALREADY_ALIGNED=1"

# The ROS component is left out (MOIRE_PCL_WITH_ROS=OFF): where ROS is installed it would link
# into the instrumented moire_grab, with ROS's uninstrumented libraries loaded in every run of the
# battery, and cost build time the CI budget does not have; its own tests run in the Release build.
configure() {  # dir, sanitizer flags
  cmake -S . -B "$1" -DCMAKE_BUILD_TYPE=Sanitize -DCMAKE_CXX_COMPILER="$SAN_CXX" -DMOIRE_PCL_WITH_ROS=OFF \
    -DCMAKE_CXX_FLAGS_SANITIZE="$COMMON_FLAGS $2" \
    -DCMAKE_EXE_LINKER_FLAGS_SANITIZE="$2" -DCMAKE_SHARED_LINKER_FLAGS_SANITIZE="$2" \
    -DMOIRE_PCL_BUILD_BENCH=OFF -DMOIRE_PCL_BUILD_EXAMPLES=OFF >/dev/null
}

elapsed() { echo "[sanitize] $1: $(( $(date +%s) - $2 )) s"; }

# The unit tests (tests/CMakeLists.txt, MOIRE_ASAN_TESTS; target sanitize_asan_targets builds
# them and the apps the battery runs) run as whole binaries, one process each rendering its scenes
# once, not case by case through CTest.
ASAN_TARGET=sanitize_asan_targets
ASAN_LIST=asan_tests.txt
asan_tests() { cat "$ASAN_DIR/tests/$ASAN_LIST"; }

run_asan() {
  local t0=$(date +%s)
  # Set for the build too: it runs the test binaries to list their cases.
  # Leak checking is off: at exit it reports only OpenNI2's drivers (loaded with libpcl_io; their
  # libusb device lists, from a module already unloaded, so no suppression can name it).
  export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1:detect_stack_use_after_return=1
  export LSAN_OPTIONS=suppressions=$PWD/scripts/lsan.supp:print_suppressions=0
  export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
  configure "$ASAN_DIR" "-fsanitize=address,undefined -fno-sanitize-recover=undefined"
  cmake --build "$ASAN_DIR" -j"$JOBS" --target "$ASAN_TARGET"
  elapsed "ASan+UBSan build" "$t0"
  t0=$(date +%s)
  # JOBS binaries at a time, each into its own log, shown when it fails (a report aborts it).
  mkdir -p "$ASAN_DIR/logs"
  local failed=0
  asan_tests | xargs -P "$JOBS" -I{} bash -c '
    t0=$(date +%s)
    if (cd "$1/tests" && "../bin/$2" --gtest_brief=1) >"$1/logs/$2.log" 2>&1; then
      echo "[sanitize] asan $2: passed, $(( $(date +%s) - t0 )) s"
    else
      echo "[sanitize] asan $2: FAILED, the last lines of $1/logs/$2.log:" >&2
      tail -n 80 "$1/logs/$2.log" >&2
      exit 1
    fi' _ "$ASAN_DIR" {} || failed=1
  [ "$failed" = 0 ] || { echo "[sanitize] ASan+UBSan: a test failed" >&2; exit 1; }
  # The hostile-input battery through the apps (the two cases of apps not built here excluded).
  ctest --test-dir "$ASAN_DIR" -R '^cli\.' -E '^cli\.moire_(experiments|calibrate)\.' --output-on-failure -j"$JOBS"
  elapsed "ASan+UBSan tests" "$t0"
}

run_tsan() {
  local t0=$(date +%s)
  # OpenCV's worker threads (TBB) synchronise where TSan cannot see it: run OpenCV serially.
  export MOIRE_OPENCV_THREADS=1
  export TSAN_OPTIONS="suppressions=$PWD/scripts/tsan.supp halt_on_error=1 second_deadlock_stack=1"
  configure "$TSAN_DIR" "-fsanitize=thread"
  cmake --build "$TSAN_DIR" -j"$JOBS" --target test_grabber
  elapsed "TSan build" "$t0"
  t0=$(date +%s)
  "$TSAN_DIR/bin/test_grabber" --gtest_brief=1
  elapsed "TSan tests" "$t0"
}

case "$what" in
  asan) run_asan ;;
  tsan) run_tsan ;;
  all) run_asan; run_tsan ;;
  extended)
    ASAN_TARGET=sanitize_asan_extended_targets
    ASAN_LIST=asan_extended_tests.txt
    run_asan
    ;;
  *) echo "usage: $0 [asan|tsan|all|extended]" >&2; exit 2 ;;
esac
