"""Compares two sample CSVs of cablerobot-run (e.g. native and arm64 under qemu).

    python scripts/compare_samples.py A.csv B.csv --scenario SCENARIO.toml [--factor 10]

Same header and sample times are required. Every state column (X[...], Xd[...]) must agree
to the scenario's integration tolerance: |a - b| <= factor * (rtol * max|a| + atol) per
column, with atol for coordinates and atol_velocity (default atol / 1 ms) for velocities;
the derived columns (torques, tensions, margins, distances, errors) are reported with their
largest relative difference. Prints one summary line per group; exit status 1 on a mismatch.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import tomllib

import numpy as np


def read(path: pathlib.Path) -> tuple[list[str], np.ndarray]:
    header = path.read_text().split("\n", 1)[0].split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("a", type=pathlib.Path)
    parser.add_argument("b", type=pathlib.Path)
    parser.add_argument("--scenario", type=pathlib.Path, required=True)
    parser.add_argument("--factor", type=float, default=10.0)
    args = parser.parse_args()
    timing = tomllib.loads(args.scenario.read_text()).get("timing", {})
    rtol = float(timing.get("rtol", 1e-8))
    atol = float(timing.get("atol", 1e-10))
    atol_velocity = float(timing.get("atol_velocity", atol / 1e-3))
    ha, a = read(args.a)
    hb, b = read(args.b)
    if ha != hb or a.shape != b.shape:
        print(f"compare: different layouts: {a.shape} vs {b.shape}")
        return 1
    if not np.array_equal(a[:, 0], b[:, 0]):
        print("compare: different sample times")
        return 1
    ok = True
    worst = 0.0
    for j, name in enumerate(ha):
        if name.startswith("X[") or name.startswith("Xd["):
            tol = rtol * np.abs(a[:, j]).max() + (atol if name.startswith("X[") else atol_velocity)
            ratio = np.abs(a[:, j] - b[:, j]).max() / tol
            worst = max(worst, ratio)
            if ratio > args.factor:
                ok = False
                print(f"compare: {name} differs by {ratio:.3g} x its tolerance")
    derived = [j for j, n in enumerate(ha) if not n.startswith(("t", "X[", "Xd[", "X_desired["))]
    scale = np.maximum(np.abs(a[:, derived]).max(axis=0), 1e-300)
    finite = np.isfinite(a[:, derived]) & np.isfinite(b[:, derived])
    diff = np.where(finite, np.abs(a[:, derived] - b[:, derived]), 0.0)
    print(
        f"compare: {a.shape[0]} samples, {len(ha)} columns; states within {worst:.3g} x "
        f"(rtol |x| + atol) (allowed {args.factor:g}); derived columns: largest relative "
        f"difference {(diff.max(axis=0) / scale).max():.3g}"
    )
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
