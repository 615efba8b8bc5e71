#!/usr/bin/env bash
# Style and type checks: ruff (lint + format), clang-format, mypy (strict on the package).
# `bash scripts/lint.sh --fix` rewrites the files instead of checking them.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=.venv/bin
fix=0; [ "${1:-}" = "--fix" ] && fix=1
mapfile -t cxx < <(git ls-files -co --exclude-standard -- 'cpp/*.cpp' 'cpp/*.hpp' 'bindings/*.cpp' \
  'bindings/*.hpp' 'tests/cpp/*.cpp' 'tests/cpp/*.hpp' 'benchmarks/cpp/*.cpp' 'benchmarks/cpp/*.hpp' \
  'examples/*.cpp' 'examples/*.hpp' 'fuzz/*.cpp')
mapfile -t py < <(git ls-files -co --exclude-standard -- '*.py' '*.pyi')
if ((fix)); then
  "$PY/ruff" check --fix "${py[@]}"
  "$PY/ruff" format "${py[@]}"
  clang-format -i "${cxx[@]}"
else
  echo "== ruff ==";         "$PY/ruff" check "${py[@]}"
  echo "== ruff format ==";  "$PY/ruff" format --check "${py[@]}"
  echo "== clang-format =="; clang-format --dry-run -Werror "${cxx[@]}"
fi
echo "== mypy ==";           "$PY/mypy"
