"""The bound value classes (bindings/value_class.hpp): attributes, keyword construction,
__repr__, ==, pickling, iteration and mapping access all follow one field list per type, and
the stubs in _core.pyi are the ones generated from those lists."""

from __future__ import annotations

import importlib.util
import pathlib
import pickle

import cablerobot
import numpy as np
import pytest
from cablerobot import _core

ROOT = pathlib.Path(__file__).resolve().parents[2]


def _generator():
    spec = importlib.util.spec_from_file_location(
        "value_stubs", ROOT / "scripts" / "value_stubs.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _lines(text):
    return [line for line in text.splitlines() if line.strip()]  # ruff format adds blank lines


def test_stub_file_holds_the_generated_block():
    generator = _generator()
    stubs = _lines((ROOT / "python" / "cablerobot" / "_core.pyi").read_text())
    block = _lines(generator.stubs())
    start = stubs.index(generator.BEGIN)
    assert stubs[start : start + len(block)] == block


@pytest.mark.parametrize("cls", _generator().value_classes(), ids=lambda c: c.__name__)
def test_every_field_round_trips(cls):
    value = cls()
    assert tuple(value.keys()) == cls._fields
    items = list(value)
    assert len(items) == len(cls._fields)
    for item, f in zip(items, cls._fields):
        assert repr(item) == repr(getattr(value, f)) == repr(value[f])
    text = repr(value)
    assert text.startswith(cls.__name__ + "(")
    for f in cls._fields:
        assert f + "=" in text
    copy = pickle.loads(pickle.dumps(value))
    assert copy == value and type(copy) is cls
    with pytest.raises(KeyError, match="no field"):
        value["nope"]
    with pytest.raises(ValueError, match="unknown field 'nope'"):
        cls(nope=1)


def test_constraints_keywords_pickling_and_validation():
    c = _core.Constraints(torque=False, min_tension=2.5)
    assert (c.torque, c.accuracy, c.min_tension, c.max_tracking_error) == (False, True, 2.5, None)
    assert pickle.loads(pickle.dumps(c)) == c
    assert c != _core.Constraints()
    robot = cablerobot.load_robot("dual_stage")
    assert c.resolve(robot.core) == {**dict(robot.limits), "min_tension": 2.5}
    with pytest.raises(ValueError, match="max_tracking_error must be finite and > 0"):
        _core.Constraints(max_tracking_error=-1.0).validate()


def test_model_values_are_named_and_read_like_the_former_dicts():
    robot = cablerobot.load_robot("dual_stage")
    assert robot.limits == {
        "min_tension": robot.limits.min_tension,
        "min_cable_distance": robot.limits.min_cable_distance,
        "max_tracking_error": robot.limits.max_tracking_error,
    }
    motor = robot.motors[0]
    assert motor["stall_torque"] == motor.stall_torque
    assert motor.torque_limit(0.5 * motor.free_speed) == pytest.approx(0.5 * motor.stall_torque)
    speeds = np.full(robot.num_cables, 0.25 * motor.free_speed)
    assert robot.torque_limits(speeds)[0] == pytest.approx(motor.torque_limit(speeds[0]))
    X, Xd = robot.home, np.zeros(robot.num_coordinates)
    Xdd = np.full(robot.num_coordinates, 0.1)
    result = robot.inverse_dynamics(X, Xd, Xdd, payload=0.5)
    torques, tensions, status = result  # the C++ order: torques, tensions, status
    assert result._fields == ("torques", "tensions", "status")
    assert status.feasible and status.cable == -1
    np.testing.assert_array_equal(torques, result.torques)
    np.testing.assert_array_equal(tensions, result.tensions)
    # tau = r T + j beta'' + c beta' with beta' = 0 here: the torques are not the tensions
    assert not np.allclose(torques, tensions)
    ev = robot.evaluate(X, Xd, payload=0.5)
    np.testing.assert_array_equal(ev["M"], ev.M)
    assert ev.M.shape == (robot.num_coordinates, robot.num_coordinates)


def test_inverse_dynamics_status_survives_pickling():
    # C pulled down at 15 m/s^2 with B held (tests/python/test_simulation.py): the cables would
    # have to push, so the status names a cable and its T_min; a copy keeps all of it.
    robot = cablerobot.load_robot("dual_stage")
    Xdd = np.zeros(robot.num_coordinates)
    Xdd[8] = -15.0
    result = robot.inverse_dynamics(robot.home, np.zeros(robot.num_coordinates), Xdd)
    status = result.status
    assert not status.feasible and not status.upper
    assert status.value == pytest.approx(result.tensions[status.cable]) and status.value < 0
    assert status.bound == pytest.approx(robot.limits.min_tension)
    assert status.method == _core.TensionMethod.__members__[_core.tension_method(robot.core)]
    assert robot.cable_names[status.cable] in status.describe(robot.cable_names)
    copy = pickle.loads(pickle.dumps(result))
    assert copy == result and copy.status == status and not copy.status.feasible
    assert copy.status != _core.TensionStatus()
    np.testing.assert_array_equal(copy.tensions, result.tensions)


def test_settings_take_enums_by_name_and_values_as_dicts():
    settings = _core.SimulationSettings(
        timing="sampled", constraints={"torque": False, "min_tension": 2.0}, payload=0.5
    )
    assert settings.timing == _core.TimingMode.sampled
    assert settings.constraints == _core.Constraints(torque=False, min_tension=2.0)
    assert pickle.loads(pickle.dumps(settings)) == settings
    with pytest.raises(ValueError, match=r"field 'timing' must be one of .*'continuous'.*'nope'"):
        _core.SimulationSettings(timing="nope")
    with pytest.raises(ValueError, match=r"SimulationSettings fails: field 'payload' has the wro"):
        _core.SimulationSettings(payload="heavy")
