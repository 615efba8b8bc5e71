#!/usr/bin/env bash
# Mutation check of the physics (docs/testing.md): every one-line mutant of scripts/mutants.txt
# is applied to a scratch copy of the tree (build/mutation/src, never to the sources here),
# built incrementally (ccache), tested (ctest, and pytest where the mutant lists it), reverted,
# and a table "mutant -> caught by" is printed. Exit status 1 if a mutant survives, 2 if a
# search string no longer matches the code.
#   bash scripts/mutation.sh            all mutants (minutes)
#   bash scripts/mutation.sh --quick    the subset marked '*' in scripts/mutants.txt
#   bash scripts/mutation.sh --only a,b --list --check --scratch DIR
set -euo pipefail
cd "$(dirname "$0")/.."
# From a fresh clone: the Python environment (cmake, ninja, pybind11, pytest) comes from setup.
if [ ! -x .venv/bin/python ] || ! .venv/bin/python -c "import pybind11, pytest" 2>/dev/null; then
  bash scripts/setup.sh
fi
[ -f /root/ccache.env ] && source /root/ccache.env
export PATH="$PWD/.venv/bin:$PATH"
set +e
.venv/bin/python scripts/mutation.py "$@"
status=$?
set -e
exit $status
