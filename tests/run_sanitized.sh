#!/usr/bin/env bash
# The CTest test "sanitizers-asan-ubsan-full-suite": runs the AddressSanitizer +
# UndefinedBehaviorSanitizer (+ LeakSanitizer) build of the whole doctest suite (build-asan/,
# built by scripts/setup.sh). Its CLI runs use the sanitized CLI of the same build, so an error
# there shows as a failed exit code too. About 7 minutes on the 2-core CI machine.
set -uo pipefail
bin="$1"
if [ ! -x "$bin" ]; then
  echo "sanitizers: $bin is not built (scripts/setup.sh builds it); skipped"
  exit 77
fi
export ASAN_OPTIONS="detect_leaks=1:halt_on_error=1:abort_on_error=1:strict_string_checks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
start=$(date +%s)
"$bin" --no-intro
rc=$?
echo "sanitizers: exit $rc after $(( $(date +%s) - start )) s"
exit $rc
