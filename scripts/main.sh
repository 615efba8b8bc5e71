#!/usr/bin/env bash
# The main job on the built-in default robot: set-up first (scripts/setup.sh), then the
# dynamic load-carrying capacity of `dual_stage` on the paper's path. Extra arguments go to
# `cablerobot dlcc` (e.g. --robot single_stage, --json).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MPLBACKEND=Agg
if .venv/bin/python -c "import cablerobot.cli" 2>/dev/null; then
  exec .venv/bin/cablerobot dlcc --robot dual_stage "$@"
fi
# Until the DLCC command exists: the static tensions of the default robot at home.
exec .venv/bin/python - <<'PY'
import cablerobot
robot = cablerobot.load_robot("dual_stage")
tensions = robot.static_tensions(robot.home)
for name, value in zip(robot.cable_names, tensions):
    print(f"{name:>4s}  {value:8.4f} N")
PY
