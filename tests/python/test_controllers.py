"""Controller descriptions and the SDRE's state-dependent matrices: defaults, weights in every
form, pickling, bad input; (A, B) against the model's forward dynamics; the gains the C++
loop applies against SciPy's CARE solution."""

from __future__ import annotations

import pickle

import cablerobot
import numpy as np
import pytest
import scipy.linalg
from cablerobot.controllers import as_controller


def test_defaults_and_names(dual):
    assert isinstance(as_controller("sdre"), cablerobot.SDRE)
    assert isinstance(as_controller("lqr"), cablerobot.LQR)
    assert isinstance(as_controller("open_loop"), cablerobot.OpenLoop)
    assert isinstance(as_controller("computed_torque"), cablerobot.ComputedTorque)
    settings = cablerobot.SDRE().core_settings(dual.core)
    np.testing.assert_array_equal(settings["Q"], 100.0 * np.eye(24))
    np.testing.assert_array_equal(settings["R"], 0.1 * np.eye(12))
    ct = cablerobot.ComputedTorque().core_settings(dual.core)
    np.testing.assert_array_equal(ct["kp"], np.full(12, 2500.0))
    np.testing.assert_array_equal(ct["kd"], np.full(12, 100.0))
    with pytest.raises(ValueError, match="controller must be one of"):
        as_controller("pid")
    with pytest.raises(ValueError, match="controller must be a name"):
        as_controller(3)


def test_weights_in_every_form(dual):
    diag = np.arange(1.0, 25.0)
    assert np.array_equal(cablerobot.SDRE(Q=2.0).state_weight(dual.core), 2.0 * np.eye(24))
    assert np.array_equal(cablerobot.SDRE(Q=diag).state_weight(dual.core), np.diag(diag))
    full = np.diag(diag)
    full[0, 1] = full[1, 0] = 0.5
    assert np.array_equal(cablerobot.LQR(Q=full).state_weight(dual.core), full)
    assert np.array_equal(cablerobot.LQR(R=[1.0] * 12).input_weight(dual.core), np.eye(12))
    with pytest.raises(
        ValueError,
        match=r"^SDRE fails: Q: expected a number, 24 numbers \(the diagonal\) or a 24 x 24 "
        r"matrix, got 5 numbers$",
    ):
        cablerobot.SDRE(Q=np.ones(5)).state_weight(dual.core)
    with pytest.raises(ValueError, match=r"^LQR fails: R: .* got a 3 x 3 matrix$"):
        cablerobot.LQR(R=np.eye(3)).input_weight(dual.core)
    with pytest.raises(
        ValueError, match=r"^ComputedTorque fails: kd: expected a number or 12 numbers, got 2 "
    ):
        cablerobot.simulate(dual, cablerobot.paper_path(), cablerobot.ComputedTorque(kd=[1, 2]))
    gains = cablerobot.ComputedTorque(kp=3.0).core_settings(dual.core)
    np.testing.assert_array_equal(gains["kp"], np.full(12, 3.0))
    np.testing.assert_array_equal(gains["kd"], np.full(12, 100.0))  # 2 w, w = 50 rad/s
    with pytest.raises(ValueError, match="finite"):
        cablerobot.SDRE(R=np.nan)
    with pytest.raises(ValueError, match="number or an array"):
        cablerobot.SDRE(Q="big")
    with pytest.raises(ValueError, match=">= 0"):
        cablerobot.ComputedTorque(kp=-1.0)
    with pytest.raises(ValueError, match="gravity_factor_min_height"):
        cablerobot.SDRE(gravity_factor_min_height=-0.1)
    # Properties the C++ side checks: symmetric, semi-definite Q, definite R.
    path = cablerobot.paper_path()
    for bad in (
        cablerobot.SDRE(Q=-np.eye(24)),
        cablerobot.SDRE(R=np.zeros((12, 12))),
        cablerobot.LQR(Q=np.triu(np.ones((24, 24)))),
    ):
        with pytest.raises(ValueError, match="SDRE fails"):
            cablerobot.simulate(dual, path, bad, duration=0.01)


def test_controllers_pickle_and_compare():
    items = [
        cablerobot.SDRE(),
        cablerobot.SDRE(Q=np.arange(24.0), R=0.2),
        cablerobot.LQR(Q=3.0),
        cablerobot.OpenLoop(),
        cablerobot.ComputedTorque(kp=np.arange(12.0), kd=20.0),
    ]
    for item in items:
        assert pickle.loads(pickle.dumps(item)) == item
    assert cablerobot.SDRE(Q=1.0) != cablerobot.LQR(Q=1.0)
    assert cablerobot.SDRE(Q=np.arange(24.0)) != cablerobot.SDRE(Q=np.arange(24.0) + 1)


def test_state_dependent_factorisation_reproduces_the_dynamics(dual):
    rng = np.random.default_rng(5)
    for _ in range(5):
        X = dual.home + rng.uniform(-0.02, 0.02, 12)
        Xd = rng.uniform(-0.1, 0.1, 12)
        tau = rng.uniform(-0.2, 0.2, 12)
        x = np.concatenate([X, Xd])
        A, B = cablerobot.sdre_matrices(dual, x, payload=0.5)
        assert A.shape == (24, 24) and B.shape == (24, 12)
        f = np.concatenate([Xd, dual.forward_dynamics(X, Xd, tau, payload=0.5)])
        np.testing.assert_allclose(A @ x + B @ tau, f, rtol=0, atol=1e-10 * (1 + np.linalg.norm(f)))
    with pytest.raises(ValueError, match="shape"):
        cablerobot.sdre_matrices(dual, np.zeros(12))


def _torque_at_start(robot, controller, x0, payload):
    result = cablerobot.simulate(
        robot,
        cablerobot.paper_path(),
        controller,
        payload=payload,
        duration=0.001,
        initial_state=x0,
    )
    return result.torques[0]


def test_applied_gains_are_scipys_care_solutions(dual):
    """The torque at t = 0 from a state off the path is tau_ff - K (x0 - x_d(0)); K from
    SciPy's CARE at the home pose (LQR) and at x0 (SDRE)."""
    Q, R = 100.0 * np.eye(24), 0.1 * np.eye(12)
    X_d, Xd_d, _ = cablerobot.paper_path().evaluate(0.0, dual)
    x_d = np.concatenate([X_d, Xd_d])
    offset = np.zeros(24)
    offset[[0, 6, 8, 9, 18]] = [1e-3, -2e-3, 1.5e-3, 0.01, 0.02]
    x0 = x_d + offset
    tau_ff = _torque_at_start(dual, "open_loop", x0, 0.5)

    home = np.concatenate([dual.home, np.zeros(12)])
    for controller, x_gain in ((cablerobot.LQR(), home), (cablerobot.SDRE(), x0)):
        A, B = cablerobot.sdre_matrices(dual, x_gain, payload=0.5)
        P = scipy.linalg.solve_continuous_are(A, B, Q, R)
        K = np.linalg.solve(R, B.T @ P)
        expected = tau_ff - K @ offset
        got = _torque_at_start(dual, controller, x0, 0.5)
        np.testing.assert_allclose(got, expected, rtol=1e-7, atol=1e-9 * np.abs(expected).max())


def test_python_and_scenario_files_expand_weights_with_the_same_rule(dual):
    # The scenario file's [controller] Q/R/kp go through the C++ expand_weight/expand_gains
    # that the Python controllers call (tests/cpp/control/test_weights.cpp checks the rule and
    # tests/cpp/simulation/test_scenario.cpp the file's messages).
    from cablerobot import _core

    diag = np.arange(1.0, 25.0)
    np.testing.assert_array_equal(
        _core.expand_weight(diag, 24, "Q"), cablerobot.SDRE(Q=diag).state_weight(dual.core)
    )
    with pytest.raises(ValueError, match=r"^x: .* got an array of 3 dimensions$"):
        _core.expand_weight(np.ones((2, 2, 2)), 2, "x")
    assert _core.DEFAULT_STATE_WEIGHT == cablerobot.controllers.DEFAULT_STATE_WEIGHT == 100.0
    assert _core.DEFAULT_INPUT_WEIGHT == 0.1
