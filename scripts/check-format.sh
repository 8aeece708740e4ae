#!/usr/bin/env bash
# Checks that every C++ file git tracks is formatted as .clang-format says (Google style, 100
# columns): lists the files that are not, with the first lines clang-format would change, and
# exits 1. `scripts/check-format.sh --fix` formats them in place instead.
# Needs clang-format (Debian's clang-format package; scripts/install-deps.sh installs it).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v clang-format > /dev/null || { echo "check-format.sh: clang-format is not installed"; exit 2; }
mapfile -t files < <(git ls-files '*.cpp' '*.cc' '*.h' '*.hpp')
if [ "${1:-}" = --fix ]; then
  clang-format -i "${files[@]}"
  echo "check-format.sh: formatted ${#files[@]} files"
  exit 0
fi
bad=()
for f in "${files[@]}"; do
  if ! clang-format --dry-run -Werror "$f" > /dev/null 2>&1; then bad+=("$f"); fi
done
if [ "${#bad[@]}" -gt 0 ]; then
  echo "check-format.sh: ${#bad[@]} of ${#files[@]} C++ files are not formatted ($(clang-format --version)):"
  for f in "${bad[@]}"; do
    echo "  $f"
    clang-format --dry-run "$f" 2>&1 | head -n 6 | sed 's/^/    /'
  done
  echo "check-format.sh: run scripts/check-format.sh --fix (clang-format -i on those files)"
  exit 1
fi
echo "check-format.sh: all ${#files[@]} C++ files are formatted ($(clang-format --version))"
