#!/usr/bin/env bash
# Contributors: fails when a tracked .h/.cpp differs from what clang-format 14 (the .clang-format
# at the root) makes of it. Fix with: clang-format-14 -i $(git ls-files '*.h' '*.cpp')
set -euo pipefail
cd "$(dirname "$0")/.."
formatter=$(command -v clang-format-14 || command -v clang-format || true)
if [ -z "$formatter" ]; then
  echo "[format] clang-format not found: install Debian's clang-format-14" >&2
  exit 1
fi
mapfile -t files < <(git ls-files '*.h' '*.cpp')
bad=()
for f in "${files[@]}"; do
  if ! "$formatter" --dry-run -Werror "$f" >/dev/null 2>&1; then bad+=("$f"); fi
done
if [ ${#bad[@]} -ne 0 ]; then
  printf '[format] not formatted: %s\n' "${bad[@]}" >&2
  echo "[format] run: $formatter -i \$(git ls-files '*.h' '*.cpp')" >&2
  exit 1
fi
echo "[format] ${#files[@]} files formatted"
