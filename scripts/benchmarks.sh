#!/usr/bin/env bash
# Runs bench_reconstruction (medians of 5 repetitions; one core pinned, except the two-core
# stripes and the grabber) and writes docs/benchmarks.md from the results. Needs a Release build in build/
# (bash scripts/setup.sh) and python3. Usage: [CORE=N] bash scripts/benchmarks.sh [build-dir]
# The pinned core is the last one unless CORE says: on this VM core 0 takes the host's interrupts
# and ran everything ~1.5x slower in one idle session (stripes 3.38 ms against 2.23 ms on core 1,
# SGBM 50.1 against 34.4 ms).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
bin="$build/bin/bench_reconstruction"
[ -x "$bin" ] || { echo "benchmarks: $bin not found (build with Google Benchmark installed first)" >&2; exit 1; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
args=(--benchmark_repetitions=5 --benchmark_report_aggregates_only=true --benchmark_format=json)
core=${CORE:-$(( $(nproc) - 1 ))}
taskset -c "$core" "$bin" "${args[@]}" --benchmark_filter='-2Cores|BM_Grabber' >"$out/one.json"
"$bin" "${args[@]}" --benchmark_filter='2Cores|BM_Grabber' >"$out/two.json"
BENCH_CORE=$core python3 scripts/benchmarks_report.py "$out/one.json" "$out/two.json" "$build/CMakeCache.txt" >"$out/benchmarks.md"
mv "$out/benchmarks.md" docs/benchmarks.md
echo "benchmarks: wrote docs/benchmarks.md"
