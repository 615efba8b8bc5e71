"""Integral action and payload estimation through the Python API (the physics is tested in
tests/cpp/control/test_integral_action.cpp; here: the bindings carry the options, the numbers
agree with independent constructions, bad input is a ValueError naming the field)."""

from __future__ import annotations

import cablerobot
import numpy as np
import pytest
from cablerobot import _core


def hold_home(robot: cablerobot.Robot, duration: float) -> cablerobot.SampledTrajectory:
    home = np.asarray(robot.home, dtype=float)
    return cablerobot.SampledTrajectory(
        np.array([0.0, duration]), np.vstack([home, home]), "clamped"
    )


def test_options_are_off_by_default_and_leave_the_settings_as_they_were() -> None:
    robot = cablerobot.load_robot("dual_stage")
    for cls in (cablerobot.SDRE, cablerobot.LQR):
        settings = cls().core_settings(robot)
        assert "integral" not in settings and "estimator" not in settings
    assert cablerobot.IntegralAction().coordinates == ()
    assert cablerobot.PayloadEstimator().forgetting_time == _core.DEFAULT_ESTIMATOR_FORGETTING_TIME


def test_augmented_pair_is_the_plain_pair_with_the_integrator() -> None:
    robot = cablerobot.load_robot("dual_stage")
    n = robot.num_coordinates
    x = np.concatenate([robot.home, np.zeros(n)])
    A, B = cablerobot.sdre_matrices(robot, x, 0.3)
    idx = _core.integral_coordinates(robot.core, [])
    assert idx == [6, 7, 8]  # C is the second of the two bodies (n = 12): its x, y, z
    Aa, Ba = _core.augmented_matrices(A, B, idx)
    # Independent construction with numpy: z' = S X.
    S = np.zeros((3, 2 * n))
    S[np.arange(3), idx] = 1.0
    expected_A = np.block([[A, np.zeros((2 * n, 3))], [S, np.zeros((3, 3))]])
    expected_B = np.vstack([B, np.zeros((3, B.shape[1]))])
    np.testing.assert_array_equal(Aa, expected_A)
    np.testing.assert_array_equal(Ba, expected_B)


def test_hold_pose_with_an_unknown_payload_integral_and_estimate() -> None:
    robot = cablerobot.load_robot("dual_stage")
    hold = hold_home(robot, 1.5)
    plain = cablerobot.simulate(robot, hold, "sdre", payload=1.0, model_payload=0.0)
    both = cablerobot.simulate(
        robot,
        hold,
        cablerobot.SDRE(
            integral=cablerobot.IntegralAction(weights=2e4),
            estimator=cablerobot.PayloadEstimator(),
        ),
        payload=1.0,
        model_payload=0.0,
    )
    assert plain.position_error[-1] > 1e-3  # the static sag of 1 kg
    assert both.position_error[-1] < 1e-5
    diagnostics = both.controller_diagnostics
    assert diagnostics.model_payload == pytest.approx(1.0, rel=0.01)
    assert diagnostics.state_advances >= 1500
    assert plain.controller_diagnostics.state_advances == 0


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: cablerobot.IntegralAction(coordinates="C.x"), "coordinates"),
        (lambda: cablerobot.IntegralAction(weights=-1.0), "weights"),
        (lambda: cablerobot.IntegralAction(weights=0.0), "weights must be finite numbers > 0"),
        (lambda: cablerobot.IntegralAction(weights=[1.0, 0.0, 1.0]), "a zero weight"),
        (lambda: cablerobot.IntegralAction(weights=[]), "weights must be finite numbers > 0"),
        (lambda: cablerobot.IntegralAction(weights=[1.0, np.nan]), "weights"),
        (lambda: cablerobot.IntegralAction(anti_windup="clamp"), "anti_windup"),
        (lambda: cablerobot.PayloadEstimator(forgetting_time=0.0), "forgetting_time"),
        (lambda: cablerobot.PayloadEstimator(prior_weight=-1.0), "prior_weight"),
        (lambda: cablerobot.SDRE(integral="yes"), "integral"),  # type: ignore[arg-type]
        (lambda: cablerobot.LQR(estimator=3), "estimator"),  # type: ignore[arg-type]
    ],
)
def test_bad_options_name_the_field(make: object, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        make()  # type: ignore[operator]


def test_unknown_coordinate_or_wrong_weight_count_is_refused_at_simulate() -> None:
    robot = cablerobot.load_robot("dual_stage")
    hold = hold_home(robot, 0.01)
    with pytest.raises(ValueError, match="integral.coordinates"):
        cablerobot.simulate(
            robot, hold, cablerobot.SDRE(integral=cablerobot.IntegralAction(coordinates=("Z.x",)))
        )
    with pytest.raises(ValueError, match="weights"):
        cablerobot.simulate(
            robot, hold, cablerobot.SDRE(integral=cablerobot.IntegralAction(weights=(1.0, 2.0)))
        )


def test_descriptions_pickle_and_compare() -> None:
    import pickle

    sdre = cablerobot.SDRE(
        integral=cablerobot.IntegralAction(coordinates=["C.x", "C.z"], weights=[1.0, 2.0]),
        estimator=cablerobot.PayloadEstimator(forgetting_time=0.5),
    )
    assert pickle.loads(pickle.dumps(sdre)) == sdre
    assert sdre != cablerobot.SDRE()
    assert sdre.integral is not None and sdre.integral.coordinates == ("C.x", "C.z")


# ---- the sampled loop's stability check with the integral state (issue 22, item 3) -----------
def _plant_jacobians(
    robot: cablerobot.Robot, x: np.ndarray, tau: np.ndarray, payload: float
) -> tuple[np.ndarray, np.ndarray]:
    """(A_p, B_p) of x' = [X'; X''(x, tau)] by central differences of the model's forward
    dynamics (steps of their own, not the simulator's)."""
    n, m = robot.num_coordinates, robot.num_cables
    s = 2 * n

    def f(state: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.concatenate([state[n:], robot.forward_dynamics(state[:n], state[n:], u, payload)])

    Ap = np.zeros((s, s))
    for i in range(s):
        h = 3e-7 * max(1.0, abs(x[i]))
        e = np.zeros(s)
        e[i] = h
        Ap[:, i] = (f(x + e, tau) - f(x - e, tau)) / (2 * h)
    Bp = np.zeros((s, m))
    for j in range(m):
        h = 3e-6 * max(1.0, abs(tau[j]))
        e = np.zeros(m)
        e[j] = h
        Bp[:, j] = (f(x, tau + e) - f(x, tau - e)) / (2 * h)
    return Ap, Bp


def _sampled_loop_radius(
    Phi: np.ndarray,
    Gamma: np.ndarray,
    Kx: np.ndarray,
    Kz: np.ndarray,
    S: np.ndarray,
    h: float,
    delay: int,
    computation: bool,
    integral: bool = True,
) -> float:
    """Spectral radius of the sampled loop built as the simulator runs it, one control sample
    after the other: the controller sees the measurement of `delay` samples before, first
    integrates it (z += h S x_seen, unless `integral` is False: z held), then computes
    u = Kx x_seen + Kz z; with the computation delay the plant receives the previous sample's
    u. The one-step map on [x; z; the last `delay` measurements; the pending torque] is linear:
    its matrix, column by column from the unit vectors. Without `integral`: the loop without
    the integral states (z left out, as the check was before issue 22)."""
    if not integral:
        S, Kz = S[:0], Kz[:, :0]
    s, m, k = Phi.shape[0], Gamma.shape[1], S.shape[0]
    c = 1 if computation else 0
    size = s + k + s * delay + m * c

    def step(w: np.ndarray) -> np.ndarray:
        x, z = w[:s], w[s : s + k]
        ring = [w[s + k + s * i : s + k + s * (i + 1)] for i in range(delay)]  # x_{k-1}, ...
        pending = w[s + k + s * delay :]
        seen = ring[-1] if delay else x
        z_new = z + h * S @ seen
        u = Kx @ seen + Kz @ z_new
        applied = pending if computation else u
        x_new = Phi @ x + Gamma @ applied
        ring_new = [x] + ring[:-1] if delay else []
        return np.concatenate([x_new, z_new, *ring_new, u if computation else np.zeros(0)])

    F = np.column_stack([step(e) for e in np.eye(size)])
    return float(np.max(np.abs(np.linalg.eigvals(F))))


# A small integral weight makes the integral the loop's slowest mode (about -0.08 rad/s against
# the plain loop's -0.85 rad/s): the largest radius is then the integral's. At 1 kHz a delay
# already destabilises the LQR, hence 10 kHz with the delays.
@pytest.mark.parametrize(
    ("rate", "delay", "computation"), [(1000.0, 0, False), (1e4, 0, True), (1e4, 2, True)]
)
def test_sampled_stability_check_includes_the_integral_state(
    rate: float, delay: int, computation: bool
) -> None:
    sla = pytest.importorskip("scipy.linalg")
    robot = cablerobot.load_robot("dual_stage")
    n, m = robot.num_coordinates, robot.num_cables
    payload, weight, r = 0.5, 1.0, 10.0
    h = 1.0 / rate
    x0 = np.concatenate([robot.home, np.zeros(n)])
    tau0 = robot.inverse_dynamics(robot.home, np.zeros(n), np.zeros(n), payload).torques
    # The LQR's gain, independently: SciPy's CARE on the augmented pair at home.
    A, B = cablerobot.sdre_matrices(robot, x0, payload)
    idx = _core.integral_coordinates(robot.core, [])
    k = len(idx)
    S = np.zeros((k, 2 * n))
    S[np.arange(k), idx] = 1.0
    Aa = np.block([[A, np.zeros((2 * n, k))], [S, np.zeros((k, k))]])
    Ba = np.vstack([B, np.zeros((k, m))])
    Qa = np.diag(np.concatenate([np.full(2 * n, 100.0), np.full(k, weight)]))
    R = r * np.eye(m)
    K = np.linalg.solve(R, Ba.T @ sla.solve_continuous_are(Aa, Ba, Qa, R))
    Kx, Kz = -K[:, : 2 * n], -K[:, 2 * n :]  # tau = tau_ff - K [x - x_d; z]
    # The zero-order hold: [Phi, Gamma] from scipy's expm of the block matrix.
    Ap, Bp = _plant_jacobians(robot, x0, tau0, payload)
    M = np.zeros((2 * n + m, 2 * n + m))
    M[: 2 * n, : 2 * n], M[: 2 * n, 2 * n :] = Ap * h, Bp * h
    E = sla.expm(M)
    Phi, Gamma = E[: 2 * n, : 2 * n], E[: 2 * n, 2 * n :]
    expected = _sampled_loop_radius(Phi, Gamma, Kx, Kz, S, h, delay, computation)
    without = _sampled_loop_radius(Phi, Gamma, Kx, Kz, S, h, delay, computation, integral=False)
    # The integral moves the radius far beyond the tolerance below (the check can tell): at
    # 1 kHz 0.99992 with it, 0.99915 without (the check before issue 22).
    assert abs(expected - without) > 50e-6, (expected, without)

    controller = cablerobot.LQR(R=r, integral=cablerobot.IntegralAction(weights=weight))
    kwargs = dict(
        payload=payload,
        model_payload=payload,
        timing="sampled",
        control_rate=rate,
        gain_rate=1.0,  # one check, at t = 0
        duration=0.002,
        measurement_delay=delay / rate,
        computation_delay=computation,
    )
    if expected < 1.0:
        run = cablerobot.simulate(robot, hold_home(robot, 1.0), controller, **kwargs)
        assert run.max_spectral_radius == pytest.approx(expected, abs=1e-6)
    else:
        with pytest.raises(cablerobot.SimulationError, match="spectral radius") as error:
            cablerobot.simulate(robot, hold_home(robot, 1.0), controller, **kwargs)
        radius = float(str(error.value).split("spectral radius ")[1].split()[0])
        assert radius == pytest.approx(expected, rel=1e-4)
