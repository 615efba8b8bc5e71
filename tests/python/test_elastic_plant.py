"""The elastic plant's closed loop from Python (cablerobot.elastic.simulate_elastic): it
converges to the rigid simulator's run as EA grows, encoder feedback with a rigid estimate
converges to state feedback, and at EA = 30 kN the rigid estimate leaves C off by the static
stretch (computed here from L^T diag(EA / l) L and the static tensions) while the
stretch-compensated estimate removes it (docs/elastic.md)."""

from __future__ import annotations

import cablerobot
import numpy as np
import pytest
from cablerobot import elastic

DURATION = 0.2


@pytest.fixture(scope="module")
def dual() -> cablerobot.Robot:
    return cablerobot.load_robot("dual_stage")


@pytest.fixture(scope="module")
def path(dual):
    return cablerobot.paper_path()


def _gap(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)))


# LQR and SDRE fed back from the bodies are unstable on the elastic plant for EA <= 1e5 N
# (docs/elastic.md, "Limits"): their rate is shown from 1e6 N.
@pytest.mark.parametrize(
    "controller, eas", [("computed_torque", (3e4, 1e5, 1e6, 1e7)), ("sdre", (1e6, 1e7))]
)
def test_converges_to_the_rigid_run_as_ea_grows(dual, path, controller, eas):
    tight = dict(duration=DURATION, output_dt=0.01, rtol=1e-11, atol=1e-13, atol_velocity=1e-10)
    rigid = cablerobot.simulate(dual, path, controller, gain_hold="zero_order", **tight)
    gaps = []
    for ea in eas:
        run = elastic.simulate_elastic(dual, path, controller, ea=ea, ca=1e-3 * ea, **tight)
        assert run.t.shape == rigid.t.shape
        assert _gap(run.t, rigid.t) < 1e-12
        assert _gap(run.X_desired, rigid.X_desired) < 1e-12
        gaps.append(_gap(run.X, rigid.X))
    # First order in 1 / EA: each decade of EA cuts the gap about tenfold.
    for big, small in zip(gaps[:-1], gaps[1:], strict=True):
        assert big / small > 5.0, gaps
    assert gaps[-1] < 1e-9, gaps


def _c_position(robot: cablerobot.Robot) -> slice:
    c = robot.body_names.index("C")
    return slice(6 * c, 6 * c + 3)


def _c_error(robot, run, since: float) -> float:
    """Largest distance of C from its desired position for t >= since [m]."""
    pos = _c_position(robot)
    rows = run.t >= since
    return float(np.max(np.linalg.norm(run.X[rows, pos] - run.X_desired[rows, pos], axis=1)))


def test_encoders_with_a_rigid_estimate_converge_to_state_feedback(dual, path):
    """Encoder feedback with the rigid estimate differs from state feedback by the stretch,
    which falls as 1 / EA: with rigid cables (EA -> inf) they are the same run."""
    gaps, estimate_errors = [], []
    for ea in (1e5, 1e6, 1e7):
        common = dict(ea=ea, ca=1e-3 * ea, duration=DURATION, output_dt=0.01)
        state = elastic.simulate_elastic(dual, path, "lqr", **common)
        enc = elastic.simulate_elastic(dual, path, "lqr", measurement="encoders", **common)
        gaps.append(_gap(state.X, enc.X))
        estimate_errors.append(_gap(enc.x_measured[:, : dual.num_coordinates], enc.X))
        # The state run's controller saw the state itself.
        assert _gap(state.x_measured, np.hstack([state.X, state.Xd])) == 0.0
    for values in (gaps, estimate_errors):
        for big, small in zip(values[:-1], values[1:], strict=True):
            assert big / small > 5.0, values
    assert gaps[-1] < 1e-5, gaps


def _static_sag_of_c(robot, X, payload: float, ea: float) -> float:
    """|sag of C| under the weight with K = L^T diag(EA / l) L and the static tensions."""
    L = robot.cable_jacobian(X)
    k = ea / robot.cable_lengths(X)
    K = L.T @ (k[:, None] * L)
    T = robot.static_tensions(X, payload)
    dX = np.linalg.solve(K, L.T @ T)
    return float(np.linalg.norm(dX[_c_position(robot)]))


def _c_estimate_error(robot, run, since: float) -> float:
    """Largest distance of C's estimated from its true position for t >= since [m]."""
    pos = _c_position(robot)
    rows = run.t >= since
    return float(np.max(np.linalg.norm(run.x_measured[rows, pos] - run.X[rows, pos], axis=1)))


@pytest.mark.parametrize("controller", ["sdre", "lqr"])
def test_stretch_compensation_at_30_kN(dual, path, controller):
    """With EA = 30 kN and the payload known, the rigid estimate of C is off by the static
    stretch and the tracking error is of its size (the controller drives the estimate, not C);
    with the compensated estimate both are below 10 % of it. Without cable damping (CA = 0):
    encoder feedback is collocated, the loop stays stable."""
    ea, payload = 30e3, 1.0
    run_args = dict(ea=ea, payload=payload, measurement="encoders", duration=0.5, output_dt=0.005)
    rigid = elastic.simulate_elastic(dual, path, controller, **run_args)
    comp = elastic.simulate_elastic(dual, path, controller, stretch_compensation=True, **run_args)
    sag = _static_sag_of_c(dual, rigid.X_desired[0], payload, ea)
    uncompensated, compensated = _c_error(dual, rigid, 0.1), _c_error(dual, comp, 0.1)
    print(
        f"{controller}: static sag of C {sag:.3e} m; rigid estimate: estimate error "
        f"{_c_estimate_error(dual, rigid, 0.1):.3e} m, tracking error {uncompensated:.3e} m; "
        f"compensated: estimate error {_c_estimate_error(dual, comp, 0.1):.3e} m, "
        f"tracking error {compensated:.3e} m"
    )
    assert abs(_c_estimate_error(dual, rigid, 0.1) - sag) < 0.1 * sag
    assert 0.2 * sag < uncompensated < 1.2 * sag
    assert _c_estimate_error(dual, comp, 0.1) < 0.1 * sag
    assert compensated < 0.1 * sag
    assert not rigid.events and not comp.events  # the cables stayed taut


def test_state_feedback_diverges_where_encoder_feedback_holds(dual, path):
    """EA = 30 kN, no cable damping: the LQR fed back from the bodies (non-collocated)
    excites the cable-motor modes until a drum winds its cable in (SimulationError); fed back
    from the encoders (collocated) it tracks C to about the static stretch."""
    ea = 30e3
    args = dict(ea=ea, duration=0.3, output_dt=0.01)
    with pytest.raises(cablerobot.SimulationError, match="simulate_elastic fails"):
        elastic.simulate_elastic(dual, path, "lqr", **args)
    held = elastic.simulate_elastic(dual, path, "lqr", measurement="encoders", **args)
    sag = _static_sag_of_c(dual, held.X_desired[0], 0.0, ea)
    assert held.t[-1] == pytest.approx(0.3)
    assert _c_error(dual, held, 0.0) < 1.2 * sag
    assert not held.events


_LONG_RUN = """
import cablerobot, sys
from cablerobot import elastic
d = cablerobot.load_robot("dual_stage")
print("start", flush=True)
try:
    elastic.simulate_elastic(d, cablerobot.paper_path(), "sdre", ea=3e4, measurement="encoders")
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(3)
"""


def test_ctrl_c_stops_a_run():
    """SIGINT during the C++ run (GIL released) raises KeyboardInterrupt within a second
    (liveness bound 5 s; the 20 s path without cable damping takes about 15 s of CPU)."""
    import os
    import signal
    import subprocess
    import sys
    import time

    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.Popen(
        [sys.executable, "-c", _LONG_RUN], stdout=subprocess.PIPE, text=True, env=env
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "start"
        time.sleep(1.5)  # inside the run
        assert proc.poll() is None
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=5)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 3 and "interrupted" in out, (proc.returncode, out)


def test_encoder_noise_is_what_the_estimate_reads(dual, path):
    """The noise the controller read, recovered from its estimate (the rigid estimate's lengths
    are l0ref - r (beta + noise), its rates L X' = -r (beta' + noise')): zero mean, the
    standard deviations asked for; equal seeds give equal runs."""
    sigma_angle, sigma_rate = 2e-4, 5e-3
    args = dict(
        ea=1e5,
        ca=100.0,
        measurement="encoders",
        measurement_noise_angle=sigma_angle,
        measurement_noise_rate=sigma_rate,
        duration=0.2,
        output_dt=1e-3,
        gain_rate=1000.0,
    )
    run = elastic.simulate_elastic(dual, path, "computed_torque", noise_seed=7, **args)
    again = elastic.simulate_elastic(dual, path, "computed_torque", noise_seed=7, **args)
    other = elastic.simulate_elastic(dual, path, "computed_torque", noise_seed=8, **args)
    assert _gap(run.X, again.X) == 0.0
    assert _gap(run.X, other.X) > 0.0
    n, r = dual.num_coordinates, np.array([motor.drum_radius for motor in dual.motors])
    angle, rate = [], []
    for i in range(run.t.size):
        X_hat, Xd_hat = run.x_measured[i, :n], run.x_measured[i, n:]
        angle.append((run.unstretched_reference - dual.cable_lengths(X_hat)) / r - run.beta[i])
        rate.append(-(dual.cable_jacobian(X_hat) @ Xd_hat) / r - run.beta_dot[i])
    for values, sigma in ((np.array(angle), sigma_angle), (np.array(rate), sigma_rate)):
        count = values.size
        assert abs(values.mean()) < 4 * sigma / np.sqrt(count), values.mean()
        assert values.std() == pytest.approx(sigma, rel=0.1)
