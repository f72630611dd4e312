#!/usr/bin/env bash
# The formatting gate of `make test`: every C++ file of the checkout is as the committed .clang-format makes it.
# Usage: check_format.sh SOURCE_DIR CLANG_FORMAT. Exit 77 (skipped) when the source is not a git checkout.
set -euo pipefail
src=$1 clang_format=$2
cd "$src"
if ! git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  echo "check_format: $src is not a git checkout; skipped"
  exit 77
fi
mapfile -t files < <(git ls-files --cached --others --exclude-standard -- '*.cpp' '*.h' '*.hpp')
bad=()
for f in "${files[@]}"; do
  [ -f "$f" ] || continue
  if ! "$clang_format" --dry-run --Werror "$f" >/dev/null 2>&1; then bad+=("$f"); fi
done
if [ ${#bad[@]} -gt 0 ]; then
  echo "check_format: ${#bad[@]} of ${#files[@]} files differ from .clang-format:"
  printf '  %s\n' "${bad[@]}"
  echo "fix with: clang-format -i ${bad[*]}"
  exit 1
fi
echo "check_format: ${#files[@]} files formatted"
