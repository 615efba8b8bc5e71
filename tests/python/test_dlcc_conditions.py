"""The DLCC search under the conditions of issue 13: the payload unknown to the controller
(the paper's Fig. 12 question) and motors that saturate (Fig. 14).

- Payload unknown to a plain SDRE: the SDRE has no integral action, so the weight it does not
  know makes C sag in proportion to it, and the DLCC is set by the accuracy bound. The sag is
  predicted independently of the simulator from the linearised closed loop's DC gain: at a
  static pose the plant needs ``tau(X, m) ~ tau(X_d, 0) + J dX + m t1`` (J and t1 from the
  inverse dynamics by finite differences) and the SDRE applies ``tau(X_d, 0) - Kp dX`` (Kp the
  position block of ``K = R^-1 B^T P``, P from SciPy's CARE solver at ``x_d``), so
  ``dX = -(J + Kp)^-1 t1 m``. On the slow paper path the search must land on
  ``e_w / max_t |dp_C / dm|``.
- With the payload known the same search is set by the torque (much higher).
- Saturating motors (once the plant option exists): the capacity is set by accuracy or
  tension, never torque, and is at least the ideal-motor capacity.
"""

from __future__ import annotations

import cablerobot
import numpy as np
import pytest
from cablerobot.dlcc import DLCCSettings, RunOptions, find_dlcc

pytestmark = pytest.mark.slow

scipy_linalg = pytest.importorskip("scipy.linalg")

OPTIONS = RunOptions(output_dt=0.01)  # the whole 20 s path: the sag settles within seconds


@pytest.fixture(scope="module")
def robot():
    return cablerobot.load_robot("dual_stage")


@pytest.fixture(scope="module")
def path():
    return cablerobot.paper_path()


@pytest.fixture(scope="module")
def known(robot, path):
    """The SDRE's DLCC with the payload known and ideal motors (shared by the tests)."""
    return find_dlcc(robot, path, "sdre", DLCCSettings(tolerance=0.01, simulation=OPTIONS))


def sag_per_kg(robot, X):
    """||dp_C / dm|| [m/kg] of the SDRE (Q = 100 I, R = 0.1 I, model payload 0) holding X."""
    n, m = robot.num_coordinates, robot.num_cables
    zero = np.zeros(n)

    def tau(x, payload):
        return np.asarray(robot.inverse_dynamics(x, zero, zero, payload).torques)

    J = np.zeros((m, n))
    h = 1e-6
    for i in range(n):
        e = np.zeros(n)
        e[i] = h
        J[:, i] = (tau(X + e, 0.0) - tau(X - e, 0.0)) / (2 * h)
    t1 = tau(X, 1.0) - tau(X, 0.0)  # statics are affine in the payload
    A, B = cablerobot.sdre_matrices(robot, np.concatenate([X, zero]), 0.0)
    Q, R = 100.0 * np.eye(2 * n), 0.1 * np.eye(m)
    P = scipy_linalg.solve_continuous_are(A, B, Q, R)
    K = np.linalg.solve(R, B.T @ P)
    dX = -np.linalg.solve(J + K[:, :n], t1)
    off = 6 * robot.end_effector
    return float(np.linalg.norm(dX[off : off + 3]))


def test_unknown_payload_sdre_dlcc_is_set_by_the_static_sag(robot, path, known):
    tol = 0.01
    unknown = find_dlcc(
        robot,
        path,
        "sdre",
        DLCCSettings(tolerance=tol, model_payload=0.0, probe_payload=0.2, simulation=OPTIONS),
    )
    assert known.status == unknown.status == "converged"
    assert known.binding is not None and known.binding.constraint == "torque"
    assert unknown.binding is not None and unknown.binding.constraint == "accuracy"
    assert unknown.model_payload == 0.0
    assert unknown.payload_kg < 0.5 * known.payload_kg

    # the independent estimate: the worst static sag along the path
    X, _, _ = path.evaluate(np.linspace(0.0, 20.0, 21), robot)
    worst = max(sag_per_kg(robot, x) for x in X)
    e_w = robot.limits["max_tracking_error"]
    estimate = e_w / worst
    # the path is slow (the dynamic error without payload is ~1e-9 m), so the sag decides:
    # the estimate lies within the final bracket, give or take 2 %
    assert unknown.payload_kg - 0.02 * estimate <= estimate <= unknown.upper_kg + 0.02 * estimate
    # the run at the DLCC does sag by about its payload times the worst sag per kg
    err = float(np.max(unknown.feasible_run.position_error))
    assert err == pytest.approx(unknown.payload_kg * worst, rel=0.03)
    assert err <= e_w


def test_saturating_motors_dlcc_is_set_by_accuracy_or_tension(robot, path, known):
    tol = 0.01
    ideal = known
    sat = find_dlcc(robot, path, "sdre", DLCCSettings.saturating(tolerance=tol, simulation=OPTIONS))
    assert sat.status == "converged"
    assert sat.binding is not None and sat.binding.constraint in ("accuracy", "tension")
    assert "torque" not in sat.constraints
    # below the onset of clipping the saturating plant applies what the ideal one does, so
    # every payload the ideal motors carry, the saturating ones carry too
    assert sat.payload_kg >= ideal.payload_kg - tol
    # the feasible run at the DLCC clips (it lies above the ideal capacity) and never applies
    # more than the envelope
    run = sat.feasible_run
    assert np.all(np.asarray(run.torque_margin) >= -1e-9)
    if sat.payload_kg > ideal.upper_kg:
        assert float(np.max(np.abs(run.torque_clipping))) > 0.0


def test_load_factor_with_saturating_motors_is_the_commanded_one(robot, path, known):
    """C_a (Eq. 27) from the torques the controller asked for (issue 22): the applied ones are
    clipped at the envelope and cannot show a motor asked for more than it has. Reference: the
    same payload with ideal motors (nothing clipped: what the controller asks is applied)."""
    from cablerobot.dlcc import load_factor
    from cablerobot.simulation import sample_torque_limits

    payload = 1.15 * known.upper_kg  # beyond the ideal motors' capacity: the motors clip
    runs = {
        saturate: [
            cablerobot.simulate(
                robot, path, "sdre", payload=p, saturate_motors=saturate, **OPTIONS.kwargs()
            )
            for p in (0.0, payload)
        ]
        for saturate in (False, True)
    }
    (ideal0, ideal1), (sat0, sat1) = runs[False], runs[True]
    assert float(np.max(np.abs(sat1.torque_clipping))) > 0.0
    assert float(np.max(np.abs(sat0.torque_clipping))) == 0.0
    ca_ideal = load_factor(ideal0, ideal1)
    ca_sat = load_factor(sat0, sat1)
    # The same formula on the applied (clipped) torques, as before issue 22.
    tau_n = np.abs(np.asarray(sat0.torques)).max(axis=0)
    available = sample_torque_limits(sat0).min(axis=0) - tau_n
    growth = np.abs(np.asarray(sat1.torques)).max(axis=0) - tau_n
    ca_applied = float(np.min(available[growth > 0] / growth[growth > 0]))
    values = dict(ideal=ca_ideal, commanded=ca_sat, applied=ca_applied)
    print(f"C_a at {payload:.3f} kg: {values}")  # the numbers docs/dlcc.md quotes
    assert ca_ideal < 1.0, values  # the ideal motors' torque constraint breaks at this payload
    # The commanded torques show the motors asked for more than they have, at least as much
    # as the ideal motors' run (the loop asks for more to make up for what was clipped); the
    # applied ones cannot: their C_a stays above the ideal run's.
    assert ca_sat < 1.0, values
    assert ca_sat <= 1.02 * ca_ideal, values
    assert ca_applied > 1.05 * ca_ideal, values
