#!/usr/bin/env bash
# Builds the documentation site into build/docs (open build/docs/index.html): the Markdown
# pages of docs/ (MyST), the API reference from the docstrings (autosummary) and the gallery of
# examples/gallery (sphinx-gallery: every script runs, its figures are shown). Warnings are
# errors (-W) and every cross-reference must resolve (-n). Needs the full set-up
# (scripts/setup.sh). Extra arguments go to sphinx-build (e.g. -E: rebuild everything).
set -euo pipefail
cd "$(dirname "$0")/.."
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg
# generated sources (autosummary pages, the gallery's pages) are rebuilt from scratch
rm -rf docs/api docs/gallery
exec .venv/bin/python -m sphinx -b html -W -n --keep-going -q -d build/docs-doctrees "$@" docs build/docs
