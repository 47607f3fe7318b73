#!/usr/bin/env bash
# Checks that every C++ source and header under src/ and tests/ is formatted with the project's
# .clang-format (clang-format 14, Debian 12). Usage: scripts/check_format.sh [--fix]
# Exit 0 clean (or fixed), 1 with the files and lines that differ, 77 without clang-format (ctest
# reports that as skipped).
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v clang-format >/dev/null 2>&1; then
  echo "check_format: clang-format not installed (scripts/setup.sh installs it); skipped" >&2
  exit 77
fi
major=$(clang-format --version | sed -n 's/.*version \([0-9]*\).*/\1/p')
if [ "$major" != 14 ]; then
  echo "check_format: clang-format $major, but .clang-format is kept with version 14 (Debian 12); skipped" >&2
  exit 77
fi
mapfile -t files < <(find src tests -name '*.cpp' -o -name '*.h' | LC_ALL=C sort)
if [ "${1:-}" = "--fix" ]; then
  clang-format -i "${files[@]}"
  echo "check_format: formatted ${#files[@]} files" >&2
  exit 0
fi
log=$(mktemp)
trap 'rm -f "$log"' EXIT
if ! clang-format --dry-run -Werror "${files[@]}" 2>"$log"; then
  grep "error:" "$log" | cut -d: -f1,2 | sort -u >&2
  echo "check_format: the files above differ from .clang-format; run scripts/check_format.sh --fix" >&2
  exit 1
fi
echo "check_format: ${#files[@]} files clean" >&2
