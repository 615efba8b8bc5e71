"""Workspace maps from Python: a slice of CoGiRo against per-pose static distributions, the
built-in point-mass and planar robots, forward kinematics, and the CLI's outputs."""

from __future__ import annotations

import json

import cablerobot
import numpy as np
import pytest
from cablerobot import kinematics, tensions, workspace
from cablerobot.cli import main


def test_slice_agrees_with_pointwise_static_distributions():
    robot = cablerobot.load_robot("cogiro")
    wmap = workspace.slice_map(
        robot,
        {"z": 2.0},
        {"x": (-7.0, 7.0), "y": (-5.0, 5.0)},
        resolution=9,
        payload_range=(0.0, 100.0),
        capacity_max=2000.0,
    )
    feasible = wmap.grid("wrench_feasible")
    capacity = wmap.grid("capacity")
    assert 0 < feasible.sum() < feasible.size
    for j, y in enumerate(wmap.values[1]):
        for i, x in enumerate(wmap.values[0]):
            X = np.array(robot.home, dtype=float)
            X[0], X[1] = x, y
            both = all(
                tensions.static_distribution(robot, X, payload=p).feasible for p in (0.0, 100.0)
            )
            assert feasible[j, i] == both
            c = capacity[j, i]
            if 0 < c < 2000.0:
                assert tensions.static_distribution(robot, X, payload=c - 2e-3).feasible
                assert not tensions.static_distribution(robot, X, payload=c + 2e-3).feasible


def test_point_mass_and_planar_builtins():
    cam = cablerobot.load_robot("camera4")
    assert cablerobot._core.free_coordinates(cam.core) == [0, 1, 2]
    d = tensions.static_distribution(cam, cam.home)
    assert d.feasible
    L = np.asarray(cam.cable_jacobian(cam.home))
    np.testing.assert_allclose(L[:, 3:], 0.0, atol=1e-15)  # no moment from a point
    np.testing.assert_allclose(L[:, :3].T @ d.tensions, [0, 0, -12.0 * 9.81], atol=1e-9)  # = -D
    planar = cablerobot.load_robot("planar4")
    assert cablerobot._core.free_coordinates(planar.core) == [0, 1, 5]
    wmap = workspace.slice_map(
        planar, {"phi": 0.0}, {"x": (-1.0, 1.0), "y": (-0.9, 0.9)}, resolution=11
    )
    # horizontal robot: gravity held by the table, so wrench closure decides (inside the frame)
    assert wmap.grid("wrench_closure").sum() > 0
    np.testing.assert_array_equal(wmap.grid("wrench_feasible")[wmap.grid("wrench_closure") == 1], 1)


def test_forward_kinematics_from_python():
    robot = cablerobot.load_robot("cogiro")
    rng = np.random.default_rng(4)
    for _ in range(5):
        X = np.array(robot.home, dtype=float) + rng.uniform(-0.5, 0.5, 6) * [4, 3, 1, 0.2, 0.2, 0.2]
        fk = kinematics.forward_kinematics(
            robot, robot.cable_lengths(X), guess=robot.home, starts=5
        )
        assert fk.converged
        assert np.abs(fk.X[:3] - X[:3]).max() < 1e-10
        assert np.isfinite(fk.condition)
    with pytest.raises(ValueError, match="lengths"):
        kinematics.forward_kinematics(robot, np.ones(3))


def test_cli_workspace(tmp_path, capsys):
    out = tmp_path / "ws"
    code = main(
        [
            "workspace",
            "cogiro",
            "--slice",
            "z=2.0",
            "--resolution",
            "7",
            "--payload",
            "50",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["poses"] == 49 and 0 < summary["wrench_feasible"] < 49
    assert (out / "map.png").stat().st_size > 1000
    data = np.load(out / "map.npz")
    assert data["capacity"].shape == (7, 7)
    assert main(["workspace", "cogiro", "--slice", "w=2", "--out", str(out)]) == 2
    assert "unknown coordinate" in capsys.readouterr().err
