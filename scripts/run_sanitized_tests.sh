#!/usr/bin/env bash
# The sanitizer variant of the test suite (docs/testing.md, "Sanitizer build"): configures
# build-asan with AddressSanitizer (and LeakSanitizer) plus UndefinedBehaviorSanitizer, builds it
# and runs the whole suite with ctest. Needs the packages of scripts/setup.sh (run that first, or
# scripts/run_tests.sh, as CI does).
# Usage: scripts/run_sanitized_tests.sh [BUILD_DIR]    (default: build-asan, relative to the
#        current directory; re-running only rebuilds what changed)
# Environment: IDISIM_SANITIZE (default address,undefined), JOBS (default: nproc).
set -euo pipefail
build=$(realpath -m "${1:-build-asan}")
cd "$(dirname "$0")/.."
jobs=${JOBS:-$(nproc)}
# A UB report with its call stack (it ends the process either way: -fno-sanitize-recover).
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1}
start=$(date +%s)
cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DIDISIM_SANITIZE="${IDISIM_SANITIZE:-address,undefined}" >/dev/null
cmake --build "$build" -j"$jobs"
built=$(date +%s)
status=0
ctest --test-dir "$build" --output-on-failure -j"$jobs" || status=$?
end=$(date +%s)
echo "run_sanitized_tests: build $((built - start)) s, tests $((end - built)) s ($build)" >&2
exit "$status"
