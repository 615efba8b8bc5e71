"""The controller tuner (issue 28, docs/tuning.md): on a case small enough to scan (two weights
of the single stage's LQR, sampled at 1 kHz with one sample of computation delay, the first
0.2 s of the paper's path, the payload unknown) the tuner beats or matches the best point of a
grid this test rates itself with find_dlcc; every candidate it reports admissible is stable
sampled, by a spectral radius this test computes independently (SciPy's CARE for the gain,
scipy.linalg.expm for the zero-order hold, the one-step map of the samples); a candidate that
is unstable sampled is never admissible."""

from __future__ import annotations

import itertools
import math
from typing import Any, Dict, List, Tuple

import cablerobot
import numpy as np
import pytest
from cablerobot.dlcc import DLCCSettings, RunOptions, find_dlcc
from cablerobot.tune import (
    TuningParameter,
    TuningProblem,
    evaluate_candidate,
    tune_controller,
)

RATE = 1000.0
DURATION = 0.2
TOL = 0.01
R_WEIGHT = 10.0
# log10 bounds of the two weights: C's position (6) and velocity (6) coordinates.
BOUNDS = ((1.0, 6.0), (-1.0, 3.0))


def _problem(robot: cablerobot.Robot) -> TuningProblem:
    return TuningProblem.from_robot(
        robot,
        cablerobot.paper_path(),
        controller=cablerobot.LQR(R=R_WEIGHT),
        parameters=(
            TuningParameter("Q.position", 10.0 ** BOUNDS[0][0], 10.0 ** BOUNDS[0][1]),
            TuningParameter("Q.velocity", 10.0 ** BOUNDS[1][0], 10.0 ** BOUNDS[1][1]),
        ),
        control_rate=RATE,
        computation_delay=True,
        duration=DURATION,
        tolerance=TOL,
    )


def _own_controller(robot: cablerobot.Robot, log_q: Tuple[float, float]) -> cablerobot.LQR:
    n = robot.num_coordinates
    q = np.concatenate([np.full(n, 10.0 ** log_q[0]), np.full(n, 10.0 ** log_q[1])])
    return cablerobot.LQR(Q=q, R=R_WEIGHT)


def _own_dlcc(robot: cablerobot.Robot, log_q: Tuple[float, float]) -> float:
    """The test's own rating: find_dlcc in sampled timing, payload unknown; NaN if a run
    stops unstable."""
    settings = DLCCSettings(
        model_payload=0.0,
        tolerance=TOL,
        max_payload=20.0,
        simulation=RunOptions(
            timing="sampled", control_rate=RATE, computation_delay=True, duration=DURATION
        ),
    )
    try:
        return find_dlcc(
            robot, cablerobot.paper_path(), _own_controller(robot, log_q), settings
        ).payload_kg
    except cablerobot.SimulationError:
        return math.nan


# ---- the sampled loop, independently --------------------------------------------------
def _plant_jacobians(
    robot: cablerobot.Robot, x: np.ndarray, tau: np.ndarray, payload: float
) -> Tuple[np.ndarray, np.ndarray]:
    n, m = robot.num_coordinates, robot.num_cables
    s = 2 * n

    def f(state: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.concatenate([state[n:], robot.forward_dynamics(state[:n], state[n:], u, payload)])

    Ap, Bp = np.zeros((s, s)), np.zeros((s, m))
    for i in range(s):
        e = np.zeros(s)
        e[i] = 3e-7 * max(1.0, abs(x[i]))
        Ap[:, i] = (f(x + e, tau) - f(x - e, tau)) / (2 * e[i])
    for j in range(m):
        e = np.zeros(m)
        e[j] = 3e-6 * max(1.0, abs(tau[j]))
        Bp[:, j] = (f(x, tau + e) - f(x, tau - e)) / (2 * e[j])
    return Ap, Bp


def _independent_radius(
    robot: cablerobot.Robot, log_q: Tuple[float, float], payload: float
) -> float:
    """Spectral radius of the LQR loop sampled at RATE with one sample of computation delay,
    linearised at the path's start carrying `payload` unknown to the controller (its model and
    its gain at 0 kg): K from SciPy's CARE at home, [Phi, Gamma] from expm of the block matrix,
    the one-step map on [x; the torque in flight] built column by column."""
    sla = pytest.importorskip("scipy.linalg")
    n, m = robot.num_coordinates, robot.num_cables
    home = np.concatenate([robot.home, np.zeros(n)])
    A, B = cablerobot.sdre_matrices(robot, home, 0.0)
    Q = np.diag(np.concatenate([np.full(n, 10.0 ** log_q[0]), np.full(n, 10.0 ** log_q[1])]))
    R = R_WEIGHT * np.eye(m)
    K = np.linalg.solve(R, B.T @ sla.solve_continuous_are(A, B, Q, R))
    X0, V0, A0 = cablerobot.paper_path().evaluate(0.0, robot)
    x0 = np.concatenate([X0, V0])
    tau0 = robot.inverse_dynamics(X0, V0, A0, 0.0).torques
    Ap, Bp = _plant_jacobians(robot, x0, tau0, payload)
    h = 1.0 / RATE
    M = np.zeros((2 * n + m, 2 * n + m))
    M[: 2 * n, : 2 * n], M[: 2 * n, 2 * n :] = Ap * h, Bp * h
    E = sla.expm(M)
    Phi, Gamma = E[: 2 * n, : 2 * n], E[: 2 * n, 2 * n :]

    def step(w: np.ndarray) -> np.ndarray:  # u_k = -K x_k is applied over sample k + 1
        x, pending = w[: 2 * n], w[2 * n :]
        return np.concatenate([Phi @ x + Gamma @ pending, -K @ x])

    F = np.column_stack([step(e) for e in np.eye(2 * n + m)])
    return float(np.max(np.abs(np.linalg.eigvals(F))))


@pytest.fixture(scope="module")
def robot() -> cablerobot.Robot:
    return cablerobot.load_robot("single_stage")


@pytest.fixture(scope="module")
def own_grid(robot: cablerobot.Robot) -> Dict[Tuple[float, float], float]:
    axes = [np.linspace(lo, hi, 3) for lo, hi in BOUNDS]
    return {(float(a), float(b)): _own_dlcc(robot, (a, b)) for a, b in itertools.product(*axes)}


@pytest.fixture(scope="module")
def tuned(robot: cablerobot.Robot) -> Any:
    return tune_controller(
        _problem(robot), method="cma", seed=1, max_evaluations=32, popsize=8, workers=2
    )


def test_the_tuner_finds_the_best_point_of_a_grid_the_test_rates_itself(
    robot: cablerobot.Robot, own_grid: Dict[Tuple[float, float], float], tuned: Any
) -> None:
    stable = {k: v for k, v in own_grid.items() if math.isfinite(v)}
    assert len(stable) < len(own_grid), "the grid must hold unstable points (the test can fail)"
    best_point = max(stable, key=lambda k: stable[k])
    best = stable[best_point]
    # The grid's values differ by far more than the tolerance: finding its best is a test.
    assert best - min(stable.values()) > 10 * TOL
    assert tuned.best_evaluation.admissible
    assert tuned.best_evaluation.capacity_kg >= best - TOL, (tuned.best, best_point, best)
    # The tuner's rating of its best is what find_dlcc gives the same weights here.
    own = _own_dlcc(robot, (float(tuned.best[0]), float(tuned.best[1])))
    assert own == pytest.approx(tuned.best_evaluation.capacity_kg, abs=1e-12)
    # The start (the controller's own weights) is rated first and is not better.
    assert tuned.candidates[0][1] == tuned.start_evaluation
    assert tuned.best_evaluation.capacity_kg >= tuned.start_evaluation.capacity_kg


def test_grid_method_rates_every_point_as_the_test_does(
    robot: cablerobot.Robot, own_grid: Dict[Tuple[float, float], float]
) -> None:
    res = tune_controller(_problem(robot), method="grid", grid=3, workers=2)
    rated = {(round(float(p[0]), 9), round(float(p[1]), 9)): e for p, e in res.candidates[1:]}
    assert len(rated) == len(own_grid)
    for (a, b), value in own_grid.items():
        e = rated[(round(a, 9), round(b, 9))]
        if math.isnan(value):
            assert not e.admissible and e.spectral_radius > 1.0
        else:
            assert e.admissible and e.capacity_kg == pytest.approx(value, abs=1e-12)
    best = max((v for v in own_grid.values() if math.isfinite(v)))
    assert res.best_evaluation.capacity_kg == pytest.approx(best, abs=1e-12)


def test_every_admissible_candidate_is_stable_sampled_and_no_unstable_one_is(
    robot: cablerobot.Robot, tuned: Any
) -> None:
    problem = _problem(robot)
    checked: List[Tuple[bool, float]] = []
    # The tuner's candidates and two points the test knows to lie on either side.
    points = [(p, e) for p, e in tuned.candidates]
    for extra in ((2.0, 3.0), (2.0, 1.0)):
        points.append((np.array(extra), evaluate_candidate(problem, extra)))
    seen = set()
    for p, e in points:
        key = (round(float(p[0]), 6), round(float(p[1]), 6))
        if key in seen:
            continue
        seen.add(key)
        radius = _independent_radius(robot, key, 0.0)
        if e.admissible:
            # Stable without payload and carrying its DLCC (the runs' extremes).
            assert radius < 1.0, (key, radius)
            assert _independent_radius(robot, key, e.capacity_kg) < 1.0
            assert e.spectral_radius < 1.0
        if radius > 1.0:
            assert not e.admissible, (key, radius, e)
            # The simulator's check at t = 0 is the same loop: its radius agrees.
            assert e.spectral_radius == pytest.approx(radius, rel=1e-3)
        checked.append((e.admissible, radius))
    assert any(a for a, _ in checked) and any(r > 1.0 for _, r in checked)


def test_bad_parameters_are_one_clear_error(robot: cablerobot.Robot) -> None:
    path = cablerobot.paper_path()
    with pytest.raises(ValueError, match="unknown parameter 'Q.speed'"):
        TuningProblem.from_robot(robot, path, parameters=(TuningParameter("Q.speed", 1, 2),))
    with pytest.raises(ValueError, match="no body 'B'"):
        TuningProblem.from_robot(robot, path, parameters=(TuningParameter("Q.B.position", 1, 2),))
    with pytest.raises(ValueError, match="log scale"):
        TuningParameter("R", 0.0, 1.0)
    with pytest.raises(ValueError, match="needs a controller with integral action"):
        TuningProblem.from_robot(robot, path, parameters=(TuningParameter("integral", 1, 2),))


# ---- the dual stage: the command's tuned weights (docs/tuning.md) ---------------------------
# What `cablerobot optimize controller --robot dual_stage --law integral --seed 1` found (its
# tuning.json): the input of this test, which checks their properties, not numbers of a run.
TUNED = {
    "Q.B.position": 903.3216025736859,
    "Q.B.velocity": 0.015669594298385034,
    "Q.C.position": 9803.128196739357,
    "Q.C.velocity": 0.01,
    "R": 0.1,
    "integral": 10955.095496530705,
}
DUAL_RATE, DUAL_GAIN_RATE, DUAL_DURATION = 1000.0, 100.0, 1.0
NOISE = {"measurement_noise_position": 1e-6, "measurement_noise_velocity": 1e-5}


def _dual_problem(robot: cablerobot.Robot, weights: Dict[str, float]) -> TuningProblem:
    return TuningProblem.from_robot(
        robot,
        cablerobot.paper_path(),
        controller=cablerobot.SDRE(integral=cablerobot.IntegralAction()),
        parameters=tuple(TuningParameter(n, v, v) for n, v in weights.items()),
        control_rate=DUAL_RATE,
        computation_delay=True,
        gain_rate=DUAL_GAIN_RATE,
        duration=DUAL_DURATION,
        design=({**NOISE, "noise_seed": 1},),
    )


def _dual_radius(robot: cablerobot.Robot, controller: Any, payload: float) -> float:
    """The SDRE + integral loop at the path's start, sampled at DUAL_RATE with one sample of
    computation delay, built independently: SciPy's CARE on the augmented pair at x(0) (model
    payload 0), expm for the hold, the one-step map on [x; z; the torque in flight]; at each
    sample the controller integrates what it sees (z += h S x), then u = -Kx x - Kz z."""
    sla = pytest.importorskip("scipy.linalg")
    from cablerobot import _core

    n, m = robot.num_coordinates, robot.num_cables
    X0, V0, A0 = cablerobot.paper_path().evaluate(0.0, robot)
    x0 = np.concatenate([X0, V0])
    A, B = cablerobot.sdre_matrices(robot, x0, 0.0)
    idx = _core.integral_coordinates(robot.core, [])
    k = len(idx)
    S = np.zeros((k, 2 * n))
    S[np.arange(k), idx] = 1.0
    Aa = np.block([[A, np.zeros((2 * n, k))], [S, np.zeros((k, k))]])
    Ba = np.vstack([B, np.zeros((k, m))])
    q = np.diag(controller.state_weight(robot))
    weights = controller.integral.weights
    wz = np.full(k, float(np.mean(weights)) if weights is not None else 2e4)
    R = controller.input_weight(robot)
    Qa = np.diag(np.concatenate([q, wz]))
    K = np.linalg.solve(R, Ba.T @ sla.solve_continuous_are(Aa, Ba, Qa, R))
    Kx, Kz = K[:, : 2 * n], K[:, 2 * n :]
    tau0 = robot.inverse_dynamics(X0, V0, A0, 0.0).torques
    Ap, Bp = _plant_jacobians(robot, x0, tau0, payload)
    h = 1.0 / DUAL_RATE
    M = np.zeros((2 * n + m, 2 * n + m))
    M[: 2 * n, : 2 * n], M[: 2 * n, 2 * n :] = Ap * h, Bp * h
    E = sla.expm(M)
    Phi, Gamma = E[: 2 * n, : 2 * n], E[: 2 * n, 2 * n :]

    def step(w: np.ndarray) -> np.ndarray:
        x, z, pending = w[: 2 * n], w[2 * n : 2 * n + k], w[2 * n + k :]
        z_new = z + h * S @ x
        u = -Kx @ x - Kz @ z_new
        return np.concatenate([Phi @ x + Gamma @ pending, z_new, u])

    F = np.column_stack([step(e) for e in np.eye(2 * n + k + m)])
    return float(np.max(np.abs(np.linalg.eigvals(F))))


def test_dual_stage_tuned_weights_are_stable_sampled_and_carry_more_unknown_than_hand_picked() -> (
    None
):
    from cablerobot.tune import build_controller, check_controller

    robot = cablerobot.load_robot("dual_stage")
    problem = _dual_problem(robot, TUNED)
    tuned = build_controller(problem, [math.log10(v) for v in TUNED.values()])
    paper = cablerobot.SDRE(integral=cablerobot.IntegralAction())  # Q = 100 I, R = 0.1 I
    soft = cablerobot.SDRE(R=100.0, integral=cablerobot.IntegralAction())
    # Stability at the start, independently, and the simulator's check there agrees.
    radius = _dual_radius(robot, tuned, 0.0)
    assert radius < 1.0
    probe = cablerobot.simulate(
        robot,
        cablerobot.paper_path(),
        tuned,
        payload=0.0,
        model_payload=0.0,
        timing="sampled",
        control_rate=DUAL_RATE,
        computation_delay=True,
        gain_rate=1.0,  # one check, at t = 0
        duration=0.002,
    )
    assert probe.max_spectral_radius == pytest.approx(radius, rel=1e-4)
    assert _dual_radius(robot, paper, 0.0) > 1.0  # the hand-picked weights: unstable sampled
    # Closed loop on a held-out noise seed (not the tuning design's), payload unknown.
    held_out = [{**NOISE, "noise_seed": 1001}]
    checks = {
        label: check_controller(problem, c, label, held_out, full_path=False)
        for label, c in (("tuned", tuned), ("paper", paper), ("soft", soft))
    }
    assert checks["tuned"].stable and checks["tuned"].spectral_radius < 1.0
    assert not checks["paper"].stable and checks["paper"].spectral_radius > 1.0
    assert checks["soft"].stable
    tuned_kg = checks["tuned"].kg("held_out")
    assert tuned_kg > checks["soft"].kg("held_out") + 10 * TOL
    # Carrying it unknown, the tuned run stays within e_w everywhere (the DLCC's feasible run).
    unknown = checks["tuned"].unknown
    assert unknown is not None and unknown.feasible_run is not None
    assert float(np.max(unknown.feasible_run.position_error)) <= 1e-3


def test_bad_run_options_fail_when_the_problem_is_made(robot: cablerobot.Robot) -> None:
    path = cablerobot.paper_path()
    params = (TuningParameter("R", 1, 2),)
    with pytest.raises(ValueError, match="duration must be a finite number > 0"):
        TuningProblem.from_robot(robot, path, parameters=params, duration=-1.0)
    with pytest.raises(ValueError, match="design scenario"):
        TuningProblem.from_robot(robot, path, parameters=params, design=({"noise": 1},))


def test_the_command_writes_the_report_of_admissible_candidates_only(tmp_path: Any) -> None:
    """`cablerobot optimize controller --quick` on the single stage's LQR (two weights): the
    table, figure and JSON are written, the best is admissible and stable, the tuned row is
    verified stable and every verified controller has its row in the table."""
    import json

    from cablerobot.cli import main

    out = tmp_path / "tuning"
    args = [
        "optimize",
        "controller",
        "--robot",
        "single_stage",
        "--controller",
        "lqr",
        "--law",
        "plain",
        "--param",
        "Q.position=10:1e6",
        "--param",
        "Q.velocity=0.1:1e3",
        "--quick",
        "--held-out",
        "1",
        "--quiet",
        "--out",
        str(out),
    ]
    assert main(args) == 0
    summary = json.loads((out / "tuning.json").read_text())
    assert summary["best"]["admissible"] and summary["best"]["spectral_radius"] < 1.0
    rows = summary["verification"]
    assert rows[0]["controller"] == "tuned" and rows[0]["stable"]
    assert rows[0]["dlcc_unknown_kg"] > 0.0
    table = (out / "tuning.md").read_text()
    for row in rows:
        assert f"| {row['controller']} |" in table
    assert (out / "tuning.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("method", ["cma", "grid"])
def test_ctrl_c_keeps_every_rated_candidate_and_the_best(
    tmp_path: Any, monkeypatch: pytest.MonkeyPatch, method: str
) -> None:
    """Ctrl-C during `cablerobot optimize controller` (here a KeyboardInterrupt raised by the
    rating of the 12th candidate, one worker): exit 130, and ``interrupted.json`` holds the
    candidates rated before it (the start first) with their ratings, and the best admissible
    one among them, as the test ranks them itself."""
    import json

    import cablerobot.cli._main as cli_main
    import cablerobot.tune as tune
    from cablerobot.cli import main

    rated: List[Tuple[np.ndarray, float]] = []

    def fake(problem: Any, log_values: Any) -> tune.CandidateEvaluation:
        if len(rated) == 11:
            raise KeyboardInterrupt
        x = np.asarray(log_values, dtype=float)
        kg = float(3.0 - np.sum((x - 2.0) ** 2))  # admissible where positive
        rated.append((x, kg))
        return tune.CandidateEvaluation(
            capacity_kg=max(kg, 0.0),
            admissible=kg > 0.0,
            objective=-kg,
            spectral_radius=0.5,
            gain_update_us=1.0,
            binding="torque" if kg > 0.0 else "",
            per_scenario_kg=(max(kg, 0.0),),
            runs=1,
            wall_time=0.0,
            error="" if kg > 0.0 else "unstable",
        )

    monkeypatch.setattr(tune, "evaluate_candidate", fake)
    # The command line leaves at once (os._exit) on Ctrl-C when other threads run (paper's
    # workers); threads earlier tests left (tqdm's monitor) must not end pytest here.
    monkeypatch.setattr(cli_main.threading, "active_count", lambda: 1)
    out = tmp_path / "tuning"
    args = ["optimize", "controller", "--robot", "single_stage", "--controller", "lqr"]
    args += ["--law", "plain", "--param", "Q.position=10:1e6", "--param", "Q.velocity=0.1:1e3"]
    args += ["--method", method, "--workers", "1", "--quiet", "--no-verify", "--out", str(out)]
    assert main(args) == 130
    record = json.loads((out / "interrupted.json").read_text())
    kept = record["candidates"]
    assert record["interrupted"] and record["names"] == ["Q.position", "Q.velocity"]
    # CMA-ES rates a generation together: the one in progress is lost, never half kept.
    assert 1 <= len(kept) <= len(rated)
    for row, (x, kg) in zip(kept, rated, strict=False):
        assert row["parameters"]["Q.position"] == pytest.approx(10.0 ** x[0], rel=1e-12)
        assert row["parameters"]["Q.velocity"] == pytest.approx(10.0 ** x[1], rel=1e-12)
        assert row["dlcc_tuning_kg"] == pytest.approx(max(kg, 0.0), abs=1e-12)
    best_kg = max(kg for _, kg in rated[: len(kept)])
    if best_kg > 0.0:
        assert record["best_admissible"]["dlcc_tuning_kg"] == pytest.approx(best_kg, abs=1e-12)
    else:
        assert record["best_admissible"] is None
