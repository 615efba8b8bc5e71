"""Elastic cables from Python: the stiffness and modes bound from C++ (cablerobot.elastic)
against closed forms computed here, the robot file's ``ea``/``ca`` and ``cablerobot modes``."""

from __future__ import annotations

import json
import math
import pickle

import cablerobot
import numpy as np
import pytest
from cablerobot import elastic
from cablerobot.cli import main


def _opposed(mass: float, half: float, ea: float) -> cablerobot.Robot:
    text = f"""
name = "opposed"
gravity = [0.0, 0.0, 0.0]
[[bodies]]
name = "P"
mass = {mass}
inertia = [0.001, 0.001, 0.001]
dofs = ["x", "y", "z"]
[[points]]
name = "p"
body = "P"
position = [0.0, 0.0, 0.0]
[[points]]
name = "A1"
body = "ground"
position = [{-half}, 0.0, 0.0]
[[points]]
name = "A2"
body = "ground"
position = [{half}, 0.0, 0.0]
[motor]
drum_radius = 0.02
rotor_inertia = 0.001
damping = 0.0
stall_torque = 10.0
free_speed = 100.0
[[cables]]
name = "left"
route = ["A1", "p"]
ea = {ea}
ca = 2.0
[[cables]]
name = "right"
route = ["A2", "p"]
ea = {ea}
"""
    return cablerobot.Robot.from_toml(text, "opposed")


def test_opposed_cables_closed_form():
    m, half, ea, t = 2.0, 0.7, 12000.0, 80.0
    robot = _opposed(m, half, ea)
    assert list(elastic.axial_stiffness(robot)) == [ea, ea]
    assert list(elastic.axial_damping(robot)) == [2.0, 0.0]
    X = np.zeros(6)
    s = elastic.stiffness(robot, X, [t, t])
    assert s.total[0, 0] == pytest.approx(2 * (ea + t) / half, rel=1e-12)
    assert s.total[1, 1] == pytest.approx(2 * t / half, rel=1e-12)
    modes = elastic.modes(robot, X, [t, t])
    expected = sorted([math.sqrt(2 * t / (half * m))] * 2 + [math.sqrt(2 * (ea + t) / (half * m))])
    assert np.allclose(np.asarray(modes.frequencies) * 2 * math.pi, expected, rtol=1e-10)
    assert pickle.loads(pickle.dumps(modes)) == modes


def test_rigid_cables_need_an_ea(dual):
    with pytest.raises(ValueError, match="cable"):
        elastic.modes(dual, dual.home)
    modes = elastic.modes(dual, dual.home, ea=30e3)
    free = elastic.modes(dual, dual.home, ea=30e3, motors="free")
    assert np.asarray(modes.frequencies).size == dual.num_coordinates
    assert np.asarray(free.frequencies).size == dual.num_coordinates + dual.num_cables
    # Stiffer cables: higher frequencies (the elastic term grows, the others do not change).
    stiffer = elastic.modes(dual, dual.home, ea=300e3)
    assert np.asarray(stiffer.frequencies)[-1] > np.asarray(modes.frequencies)[-1]
    with pytest.raises(ValueError, match="motors"):
        elastic.modes(dual, dual.home, ea=30e3, motors="loose")
    with pytest.raises(ValueError, match="ea"):
        elastic.modes(dual, dual.home, ea=-1.0)


def test_robot_file_rejects_a_bad_ea():
    text = _opposed(2.0, 0.7, 1000.0).toml.replace("ea = 1000.0", "ea = -3.0", 1)
    with pytest.raises(ValueError, match="cables 'left'.ea"):
        cablerobot.Robot.from_toml(text, "bad")


def test_modes_command(capsys, tmp_path):
    assert main(["modes", "dual_stage", "--ea", "30000"]) == 0
    text = capsys.readouterr().out
    assert "f [Hz]" in text and "dominant" in text
    assert (
        main(["modes", "dual_stage", "--ea", "30000", "--json", "--out", str(tmp_path / "m.png")])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    robot = cablerobot.load_robot("dual_stage")
    expected = elastic.modes(robot, robot.home, ea=30e3)
    assert [r["frequency_hz"] for r in out["modes"]] == pytest.approx(list(expected.frequencies))
    assert (tmp_path / "m.png").stat().st_size > 1000
    assert main(["modes", "dual_stage"]) == 2  # rigid cables, no --ea
    assert "cable" in capsys.readouterr().err
