"""The DLCC search logic (bracketing, bisection, binding constraint, settings) against a
small deterministic stand-in for simulate().

The stand-in is used ONLY to test the search's logic: each constraint quantity is an
explicit function of the payload, so the exact capacity is known in closed form. The tests
of the DLCC against the real simulator are in test_dlcc_physics.py.
"""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass

import numpy as np
import pytest
from cablerobot.dlcc import (
    ConstraintSet,
    DLCCSettings,
    RunOptions,
    accuracy_factor,
    check_constraints,
    find_dlcc,
    load_factor,
)


class FakeRobot:
    """What find_dlcc needs of a robot: limits and cable names."""

    def __init__(self, limits=None):
        self.limits = {"min_tension": 0.0, "min_cable_distance": 0.002, "max_tracking_error": 0.001}
        if limits:
            self.limits.update(limits)
        self.cable_names = ["c0", "c1", "c2", "c3"]
        self.name = "fake"


@dataclass
class FakeResult:
    t: np.ndarray
    torques: np.ndarray
    torque_margin: np.ndarray
    tensions: np.ndarray
    min_tension: np.ndarray
    position_error: np.ndarray
    min_cable_distance: np.ndarray
    cable_pair: np.ndarray
    stopped_early: bool


@dataclass(frozen=True)
class FakeSimulator:
    """Constraint quantities affine in the payload m (and in the model error m - m_hat).

    torque of motor i: tau_i(t) = a_i(t) + m b_i(t), envelope tau_s (1 - |w_i(t)| / w0)
    position error:   e(t) = e0 (1 + sin^2) + k_known m + k_unknown |m - m_hat|
    tension of cable i: T_i(t) = T0_i(t) - m s_i(t)   (one cable slackens with load)
    cable distance:   d(t) = d0 - m q (1 + 0.5 sin t)
    """

    tau_scale: float = 1.0  # multiplies b_i: larger = torque binds earlier
    e0: float = 2e-4
    k_known: float = 1e-5  # m/kg
    k_unknown: float = 2e-4  # m/kg of model error
    tension_slope: float = 0.05  # N/kg, cable 2 only
    d0: float = 0.02
    dist_slope: float = 1e-4  # m/kg
    n: int = 401
    calls: tuple = ()

    def grids(self):
        t = np.linspace(0.0, 4.0, self.n)
        i = np.arange(4)
        a = 0.05 + 0.01 * i[None, :] * (1 + np.sin(t[:, None] + i[None, :]))
        b = (
            self.tau_scale
            * 0.01
            * (1.0 + 0.5 * np.sin(1.3 * t[:, None] + 0.7 * i[None, :]))
            * (1 + 0.2 * i[None, :])
        )
        w = 2.0 * np.abs(np.sin(0.5 * t[:, None] + i[None, :]))
        env = 0.3 * (1 - w / 30.0)
        return t, a, b, env

    def __call__(
        self,
        robot,
        trajectory,
        controller="sdre",
        payload=0.0,
        model_payload=None,
        stop_on_violation=False,
        constraints=None,
        **kwargs,
    ):
        m = float(payload)
        m_hat = m if model_payload is None else float(model_payload)
        t, a, b, env = self.grids()
        tau = a + m * b
        margin = env - np.abs(tau)
        err = self.e0 * (1 + np.sin(t) ** 2) + self.k_known * m + self.k_unknown * abs(m - m_hat)
        T = 3.0 + np.cos(t[:, None] + np.arange(4)[None, :]) * 0.5 + 0 * m
        T[:, 2] -= m * self.tension_slope * (1 + 0.5 * np.sin(0.9 * t))
        d = self.d0 - m * self.dist_slope * (1 + 0.5 * np.sin(t))
        pairs = np.tile(np.array([1, 3]), (len(t), 1))
        stopped = False
        if stop_on_violation:
            # like simulate(): stops on exactly the active constraints, at their limits
            c = constraints or ConstraintSet()
            lim = c.resolved_limits(robot)
            bad = (
                (c.torque & (margin < 0).any(axis=1))
                | (c.accuracy & (err > lim["max_tracking_error"]))
                | (c.tension & (T < lim["min_tension"]).any(axis=1))
                | (c.interference & (d < lim["min_cable_distance"]))
            )
            idx = np.flatnonzero(bad)
            if idx.size:
                k = idx[0] + 1
                t, tau, margin, T, err, d, pairs = (
                    x[:k] for x in (t, tau, margin, T, err, d, pairs)
                )
                stopped = True
        return FakeResult(t, tau, margin, T, T.min(axis=1), err, d, pairs, stopped)

    # ---- the exact capacities, in closed form on the sample grid --------------------
    def torque_capacity(self):
        t, a, b, env = self.grids()
        return float(np.min((env - a) / b))

    def accuracy_capacity(self, e_w, model_payload=None):
        t = np.linspace(0.0, 4.0, self.n)
        e_base = float(np.max(self.e0 * (1 + np.sin(t) ** 2)))
        if model_payload is None:
            return (e_w - e_base) / self.k_known
        # k_known m + k_unknown (m - m_hat) = e_w - e_base for m > m_hat
        return (e_w - e_base + self.k_unknown * model_payload) / (self.k_known + self.k_unknown)

    def tension_capacity(self, t_min=0.0):
        t = np.linspace(0.0, 4.0, self.n)
        T0 = 3.0 + 0.5 * np.cos(t + 2)
        return float(np.min((T0 - t_min) / (self.tension_slope * (1 + 0.5 * np.sin(0.9 * t)))))

    def distance_capacity(self, d_min=0.002):
        t = np.linspace(0.0, 4.0, self.n)
        return float(np.min((self.d0 - d_min) / (self.dist_slope * (1 + 0.5 * np.sin(t)))))


class CountingSimulator:
    """Wraps a FakeSimulator and records the calls (not a dataclass: mutable on purpose)."""

    def __init__(self, fake):
        self.fake = fake
        self.calls = []

    def __call__(self, robot, trajectory, **kw):
        self.calls.append(kw)
        return self.fake(robot, trajectory, **kw)


def _search(fake, robot=None, **settings):
    robot = robot or FakeRobot()
    return find_dlcc(robot, "a path", "sdre", DLCCSettings(**settings), simulator=fake)


def test_torque_bound_capacity_within_tolerance():
    fake = FakeSimulator()
    exact = fake.torque_capacity()
    assert exact < min(
        fake.accuracy_capacity(1e-3), fake.tension_capacity(), fake.distance_capacity()
    )
    res = _search(fake)
    assert res.status == "converged"
    assert res.payload_kg <= exact < res.upper_kg
    assert res.upper_kg - res.payload_kg <= 0.01
    assert res.binding.constraint == "torque"
    # the binding motor and time are the ones with the smallest capacity on the grid
    t, a, b, env = fake.grids()
    k, i = np.unravel_index(np.argmin((env - a) / b), a.shape)
    assert res.binding.index == (i,)
    assert res.binding.names == (f"c{i}",)
    assert res.binding.first_violation_time == pytest.approx(t[k])
    assert res.binding.excess > 0
    # slack at the DLCC is small but non-negative, C_a of the final run close to 1
    assert -0.01 < res.margins["torque"].excess <= 0
    assert 0.9 < res.load_factor <= 1.1
    # the final feasible run is complete, the infeasible one stopped at its violation
    assert res.feasible_run.t[-1] == pytest.approx(4.0)
    assert not res.feasible_run.stopped_early
    assert res.infeasible_run.stopped_early


@pytest.mark.parametrize("tolerance", [0.2, 0.01, 1e-3])
def test_stops_within_tolerance_and_not_much_later(tolerance):
    fake = FakeSimulator()
    exact = fake.torque_capacity()
    res = _search(fake, tolerance=tolerance)
    assert res.payload_kg <= exact < res.upper_kg
    assert 0 < res.upper_kg - res.payload_kg <= tolerance
    # bisection halves the bracket: the number of runs grows like log2(1/tolerance)
    assert res.num_runs <= 8 + math.log2(max(exact, 1.0) / tolerance)
    phases = [s.phase for s in res.history]
    assert phases[:2] == ["no-load", "probe"]


@pytest.mark.parametrize("probe", [0.05, 1.0, 4.0, 30.0])
def test_bracket_from_any_probe(probe):
    fake = FakeSimulator()
    exact = fake.torque_capacity()
    res = _search(fake, probe_payload=probe, max_payload=60.0)
    assert res.payload_kg <= exact < res.upper_kg <= res.payload_kg + 0.01


def test_each_constraint_made_tightest_is_binding():
    robot = FakeRobot()
    cases = {
        "torque": FakeSimulator(tau_scale=3.0),
        "accuracy": FakeSimulator(k_known=2e-4),
        "tension": FakeSimulator(tension_slope=2.0),
        "interference": FakeSimulator(dist_slope=5e-3),
    }
    for name, fake in cases.items():
        caps = {
            "torque": fake.torque_capacity(),
            "accuracy": fake.accuracy_capacity(1e-3),
            "tension": fake.tension_capacity(),
            "interference": fake.distance_capacity(),
        }
        assert min(caps, key=caps.get) == name, caps
        res = _search(fake, robot)
        assert res.binding.constraint == name
        assert res.payload_kg <= caps[name] < res.upper_kg <= res.payload_kg + 0.01
        assert res.violations and res.violations[0].constraint == name
    res = _search(cases["tension"], robot)
    assert res.binding.index == (2,) and res.binding.names == ("c2",)
    res = _search(cases["interference"], robot)
    assert res.binding.index == (1, 3)
    assert "cables 1 (c1) and 3 (c3)" in res.binding.describe()


def test_tightening_accuracy_never_raises_capacity():
    fake = FakeSimulator(k_known=1e-4)
    caps = []
    for e_w in [5e-3, 2e-3, 1e-3, 6e-4, 4e-4]:
        res = _search(fake, constraints=ConstraintSet(max_tracking_error=e_w))
        caps.append(res.payload_kg)
    assert all(b <= a for a, b in zip(caps, caps[1:], strict=False)), caps
    assert caps[-1] < caps[0]


def test_unknown_payload_uses_model_payload():
    fake = CountingSimulator(FakeSimulator())
    res = find_dlcc(FakeRobot(), "p", "sdre", DLCCSettings(model_payload=0.0), simulator=fake)
    assert all(c["model_payload"] == 0.0 for c in fake.calls)
    exact = fake.fake.accuracy_capacity(1e-3, model_payload=0.0)
    assert res.binding.constraint == "accuracy"
    assert res.payload_kg <= exact < res.upper_kg
    assert res.model_payload == 0.0


def test_disabled_constraint_is_ignored_and_no_run_is_repeated():
    # accuracy binds first, but only torque applies: the simulator is given the search's
    # constraints and stops on torque only, so every run is one call and early stops stay on.
    fake = CountingSimulator(FakeSimulator(k_known=2e-4))
    res = find_dlcc(
        FakeRobot(),
        "p",
        "sdre",
        DLCCSettings(constraints=ConstraintSet.only("torque")),
        simulator=fake,
    )
    assert res.binding.constraint == "torque"
    assert res.constraints == ("torque",)
    assert res.payload_kg <= fake.fake.torque_capacity() < res.upper_kg
    assert len(fake.calls) == res.num_runs
    assert all(c["constraints"] == ConstraintSet.only("torque") for c in fake.calls)
    assert all(c["stop_on_violation"] for c in fake.calls[1:])
    assert res.feasible_run.t[-1] == pytest.approx(4.0)
    assert all(s.feasible != s.stopped_early for s in res.history[1:])


def test_accuracy_only_search_runs_each_payload_once():
    # the paper's whole-DLCC-unknown search (accuracy only, model payload 0): torque breaks
    # first in the runs (tau_scale), which must neither stop a run nor make it run again.
    fake = CountingSimulator(FakeSimulator(tau_scale=20.0))
    res = find_dlcc(
        FakeRobot(),
        "p",
        "sdre",
        DLCCSettings(constraints=ConstraintSet.only("accuracy"), model_payload=0.0),
        simulator=fake,
    )
    assert res.status == "converged"
    assert res.binding.constraint == "accuracy"
    assert len(fake.calls) == res.num_runs
    stopped = [s for s in res.history if s.stopped_early]
    assert stopped and all(not s.feasible for s in stopped)
    assert all(s.first_violation in (None, "accuracy") for s in res.history)
    exact = fake.fake.accuracy_capacity(1e-3, model_payload=0.0)
    assert res.payload_kg <= exact < res.upper_kg


def test_a_simulator_that_stops_on_other_constraints_is_an_error():
    def stubborn(robot, trajectory, constraints=None, **kw):
        return FakeSimulator(k_known=2e-4)(robot, trajectory, **kw)  # all four, robot's limits

    with pytest.raises(RuntimeError, match="stopped early .* without breaking an active"):
        find_dlcc(
            FakeRobot(),
            "p",
            "sdre",
            DLCCSettings(constraints=ConstraintSet.only("torque")),
            simulator=stubborn,
        )


def test_limits_overrides_and_robot_limits():
    fake = FakeSimulator(tension_slope=2.0)
    res = _search(fake, constraints=ConstraintSet(min_tension=0.5))
    assert res.limits["min_tension"] == 0.5
    assert res.payload_kg <= fake.tension_capacity(0.5) < res.upper_kg
    robot = FakeRobot({"min_tension": 0.5})
    res2 = _search(fake, robot)
    assert res2.payload_kg <= fake.tension_capacity(0.5) < res2.upper_kg


def test_feasible_at_max_and_infeasible_at_zero():
    fake = FakeSimulator(tau_scale=1e-3, k_known=0.0, tension_slope=0.0, dist_slope=0.0)
    res = _search(fake, max_payload=5.0)
    assert res.status == "feasible_at_max"
    assert res.payload_kg == 5.0 and res.upper_kg is None and res.binding is None
    fake = FakeSimulator(e0=2e-3)
    res = _search(fake)
    assert res.status == "infeasible_at_zero"
    assert res.payload_kg == 0.0
    assert res.binding.constraint == "accuracy"
    assert res.num_runs == 1


def test_progress_history_and_json_round_trip():
    import json

    seen = []
    res = find_dlcc(
        FakeRobot(), "p", "sdre", DLCCSettings(), simulator=FakeSimulator(), progress=seen.append
    )
    assert [s.run for s in seen] == list(range(1, res.num_runs + 1))
    assert seen == list(res.history)
    d = json.loads(json.dumps(res.to_dict(), allow_nan=False))
    assert d["payload_kg"] == res.payload_kg
    assert d["binding"]["constraint"] == "torque"
    assert len(d["history"]) == res.num_runs
    text = res.describe()
    assert "DLCC =" in text and "binding: torque" in text


def test_search_is_deterministic_and_settings_picklable():
    settings = DLCCSettings(
        constraints=ConstraintSet(max_tracking_error=2e-3),
        simulation=RunOptions(output_dt=1e-2, timing="continuous"),
    )
    assert pickle.loads(pickle.dumps(settings)) == settings
    assert settings.simulation.kwargs() == {"output_dt": 1e-2, "timing": "continuous"}
    a = find_dlcc(FakeRobot(), "p", "sdre", settings, simulator=FakeSimulator())
    b = find_dlcc(FakeRobot(), "p", "sdre", settings, simulator=FakeSimulator())
    assert [s.payload for s in a.history] == [s.payload for s in b.history]
    assert a.payload_kg == b.payload_kg


def test_simulation_options_are_passed_on():
    fake = CountingSimulator(FakeSimulator())
    find_dlcc(
        FakeRobot(),
        "p",
        "lqr",
        DLCCSettings(simulation=RunOptions(duration=2.0, rtol=1e-6)),
        simulator=fake,
    )
    assert all(
        c["duration"] == 2.0 and c["rtol"] == 1e-6 and c["controller"] == "lqr" for c in fake.calls
    )
    assert fake.calls[0]["stop_on_violation"] is False  # the no-load run is complete
    assert fake.calls[1]["stop_on_violation"] is True


def test_max_runs_guard():
    with pytest.raises(RuntimeError, match="max_runs"):
        _search(FakeSimulator(), tolerance=1e-6, max_runs=10, max_predictions=0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"tolerance": 0.0}, "tolerance"),
        ({"tolerance": -1}, "tolerance"),
        ({"max_payload": float("inf")}, "max_payload"),
        ({"probe_payload": 200.0}, "probe_payload"),
        ({"model_payload": -1.0}, "model_payload"),
        ({"max_runs": 2}, "max_runs"),
        ({"constraints": "torque"}, "constraints"),
    ],
)
def test_bad_settings(kwargs, match):
    with pytest.raises(ValueError, match=match):
        DLCCSettings(**kwargs)


def test_bad_constraint_sets():
    with pytest.raises(ValueError, match="at least one"):
        ConstraintSet(torque=False, accuracy=False, tension=False, interference=False)
    with pytest.raises(ValueError, match="unknown constraint 'speed'"):
        ConstraintSet.only("speed")
    with pytest.raises(ValueError, match="max_tracking_error"):
        ConstraintSet(max_tracking_error=0.0)
    assert ConstraintSet.only("accuracy", max_tracking_error=2e-3).active == ("accuracy",)


def test_factors_and_checks_against_hand_values():
    fake = FakeSimulator()
    robot = FakeRobot()
    r0 = fake(robot, None, payload=0.0)
    r2 = fake(robot, None, payload=2.0)
    t, a, b, env = fake.grids()
    avail = env.min(axis=0) - a.max(axis=0)
    growth = (a + 2.0 * b).max(axis=0) - a.max(axis=0)
    assert load_factor(r0, r2) == pytest.approx(np.min(avail / growth))
    assert load_factor(r0, r0) == math.inf
    assert accuracy_factor(r2, 1e-3) == pytest.approx(1e-3 / r2.position_error.max())
    checks = check_constraints(r2, robot)
    assert list(checks) == ["torque", "accuracy", "tension", "interference"]
    assert checks["torque"].value == pytest.approx(r2.torque_margin.min())
    assert checks["tension"].excess == pytest.approx(0.0 - r2.tensions.min())
    assert checks["interference"].value == pytest.approx(r2.min_cable_distance.min())
    assert all(c.satisfied for c in checks.values())
    assert all(c.first_violation_time is None for c in checks.values())


def test_relaxed_result_reuses_the_bracket_when_it_can():
    from cablerobot.dlcc import relaxed_result

    robot = FakeRobot()
    # torque binds: dropping accuracy keeps the answer, no new runs
    fake = FakeSimulator(tau_scale=3.0)
    full = _search(fake, robot)
    relaxed = relaxed_result(full, robot, ConstraintSet(accuracy=False))
    assert relaxed is not None
    assert relaxed.payload_kg == full.payload_kg and relaxed.upper_kg == full.upper_kg
    assert relaxed.constraints == ("torque", "tension", "interference")
    assert "accuracy" not in relaxed.margins
    assert relaxed.binding.constraint == "torque"
    direct = _search(fake, robot, constraints=ConstraintSet(accuracy=False))
    assert direct.payload_kg <= fake.torque_capacity() < relaxed.upper_kg
    # accuracy binds: the looser capacity is unknown without new runs
    fake = FakeSimulator(k_known=2e-4)
    full = _search(fake, robot)
    assert full.binding.constraint == "accuracy"
    assert relaxed_result(full, robot, ConstraintSet(accuracy=False)) is None
    with pytest.raises(ValueError, match="limit max_tracking_error differs"):
        relaxed_result(full, robot, ConstraintSet(max_tracking_error=2e-3))
    only_torque = _search(fake, robot, constraints=ConstraintSet.only("torque"))
    with pytest.raises(ValueError, match="'accuracy' was not applied"):
        relaxed_result(only_torque, robot, ConstraintSet.only("torque", "accuracy"))


@pytest.mark.parametrize("tolerance", [0.05, 0.01, 1e-3])
@pytest.mark.parametrize("probe", [0.3, 1.0, 7.0])
def test_classic_bisection_halves_the_bracket_down_to_the_tolerance(tolerance, probe):
    # Without predictions the search brackets, then bisects: each bisection run sits at the
    # midpoint of the current bracket, the bracket halves, and the search stops at the first
    # width <= tolerance -- so ceil(log2(W0 / tolerance)) bisections from a first bracket W0.
    fake = FakeSimulator()
    exact = fake.torque_capacity()
    res = _search(fake, tolerance=tolerance, probe_payload=probe, max_predictions=0)
    assert res.status == "converged"
    assert res.payload_kg <= exact < res.upper_kg
    assert 0 < res.upper_kg - res.payload_kg <= tolerance
    steps = list(res.history)
    first = next(i for i, s in enumerate(steps) if s.phase == "bisect")
    lo = max(s.payload for s in steps[:first] if s.feasible)
    hi = min(s.payload for s in steps[:first] if not s.feasible)
    width = hi - lo  # the first bracket
    bisections = 0
    for s in steps[first:]:
        assert s.phase == "bisect"
        assert s.payload == pytest.approx(0.5 * (lo + hi), rel=1e-12)
        if s.feasible:
            lo = s.payload
        else:
            hi = s.payload
        bisections += 1
    assert (lo, hi) == (res.payload_kg, res.upper_kg)
    assert bisections == max(0, math.ceil(math.log2(width / tolerance)))


def test_binding_constraint_is_the_one_broken_first_then_the_larger_relative_excess():
    # Survivors of mutmut: nothing compared two broken constraints. Written out by hand here.
    from cablerobot.constraints import ConstraintCheck
    from cablerobot.constraints import first_violation as _first_violation

    def broken(name, first, excess, limit=1.0):
        return ConstraintCheck(name, False, limit - excess, limit, excess, first, (0,), ("c0",),
                               first, (0,))  # fmt: skip

    ok = ConstraintCheck("interference", True, 0.01, 0.002, -0.008, 0.0)
    late_big = broken("torque", first=2.0, excess=0.5)
    early_small = broken("tension", first=1.0, excess=0.01)
    assert _first_violation({"a": late_big, "b": early_small, "c": ok}) is early_small
    assert _first_violation({"b": early_small, "a": late_big}) is early_small
    # same time: the larger relative excess (excess / |limit|) wins
    tie_small = broken("torque", first=1.0, excess=0.02, limit=1.0)  # 2 %
    tie_big = broken("tension", first=1.0, excess=0.02, limit=0.1)  # 20 %
    assert _first_violation({"a": tie_small, "b": tie_big}) is tie_big
    assert _first_violation({"b": tie_big, "a": tie_small}) is tie_big
    assert _first_violation({"c": ok}) is None


def test_matrix_check_first_violation_and_a_value_exactly_at_the_limit():
    robot = FakeRobot()
    t = np.array([0.0, 0.1, 0.2, 0.3])
    margins = np.array(
        [
            [0.3, 0.2, 0.1, 0.4],
            [0.3, 0.0, 0.1, 0.4],
            [0.2, 0.1, -0.01, -0.02],
            [0.1, -0.5, 0.2, 0.3],
        ]
    )
    pairs = np.zeros((t.size, 2), dtype=int)
    res = FakeResult(t, margins, margins, margins, margins.min(axis=1), t, t + 1.0, pairs, False)
    check = check_constraints(res, robot, ConstraintSet.only("torque"))["torque"]
    assert not check.satisfied
    # a margin of exactly 0 (t = 0.1) meets the limit; the first row below it is t = 0.2,
    # where motor 3 is the lowest; the worst value overall is motor 1 at t = 0.3
    assert check.first_violation_time == 0.2
    assert check.first_violation_index == (3,)
    assert (check.index, check.time, check.value) == ((1,), 0.3, -0.5)
    assert check.excess == pytest.approx(0.5)
    exact = np.array([[0.3, 0.0], [0.0, 0.2]])
    res0 = FakeResult(
        t[:2], exact, exact, exact, exact.min(axis=1), t[:2], t[:2] + 1.0, pairs[:2], False
    )
    assert check_constraints(res0, robot, ConstraintSet.only("torque"))["torque"].satisfied


def test_plant_options_are_passed_on_and_saturation_drops_the_torque_constraint():
    fake = CountingSimulator(FakeSimulator())
    options = RunOptions(
        measurement_noise_position=1e-6,
        measurement_noise_velocity=1e-5,
        noise_seed=7,
        measurement_delay=0.002,
        computation_delay=True,
    )
    settings = DLCCSettings.saturating(simulation=options, tolerance=0.02)
    assert not settings.constraints.torque
    assert settings.constraints.active == ("accuracy", "tension", "interference")
    assert settings.simulation.saturate_motors is True
    result = find_dlcc(FakeRobot(), "p", "sdre", settings, simulator=fake)
    for call in fake.calls:
        assert call["saturate_motors"] is True
        assert call["measurement_noise_position"] == 1e-6
        assert call["measurement_noise_velocity"] == 1e-5
        assert call["noise_seed"] == 7
        assert call["measurement_delay"] == 0.002
        assert call["computation_delay"] is True
        assert not call["constraints"].torque
    # the torque constraint is off, so it is never reported as binding
    assert result.binding is not None and result.binding.constraint != "torque"
    assert "torque" not in result.constraints
    # options left unset are not passed (simulate()'s defaults apply)
    plain = CountingSimulator(FakeSimulator())
    find_dlcc(FakeRobot(), "p", "sdre", DLCCSettings(tolerance=0.02), simulator=plain)
    assert all("saturate_motors" not in c and "noise_seed" not in c for c in plain.calls)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"saturate_motors": 1}, "saturate_motors must be True or False"),
        ({"computation_delay": "yes"}, "computation_delay must be True or False"),
        ({"noise_seed": -1}, "noise_seed must be an integer from 0 to"),
        ({"noise_seed": 1.5}, "noise_seed must be an integer from 0 to"),
        (
            {"measurement_noise_position": -1e-3},
            "measurement_noise_position must be a finite number >= 0",
        ),
        (
            {"measurement_delay": math.inf},
            "measurement_delay must be a finite number >= 0, got inf",
        ),
    ],
)
def test_bad_plant_options(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RunOptions(**kwargs)


def test_torque_constraint_with_saturating_motors_is_refused():
    with pytest.raises(ValueError, match="torque constraint cannot bind"):
        DLCCSettings(simulation=RunOptions(saturate_motors=True))
    # ideal motors (False, or left unset) keep the torque constraint
    assert DLCCSettings(simulation=RunOptions(saturate_motors=False)).constraints.torque
