"""Closed-loop runs through cablerobot.simulate: the issue's claims on dual_stage and the paper's
path (SDRE under 1 mm with the payload known, open loop exact to 1e-6 m and out of the band
with 50 % payload error, SDRE vs LQR under uncertainty side by side), the rotational
variant, the monitors on constructed cases, the timing modes, results and their files, the
GIL released, and bad input."""

from __future__ import annotations

import contextlib
import pickle
import sys
import threading
import time

import cablerobot
import numpy as np
import pytest
from cablerobot import _core
from cablerobot.constraints import ConstraintSet, check_constraints


@pytest.fixture(scope="module")
def uncertain_runs(dual):
    """SDRE and LQR over the whole paper path, 0.5 kg carried, 0.25 kg assumed (50 %)."""
    path = cablerobot.paper_path()
    return {
        name: cablerobot.simulate(dual, path, name, payload=0.5, model_payload=0.25)
        for name in ("sdre", "lqr")
    }


@pytest.mark.slow
def test_sdre_keeps_the_error_under_a_millimetre_on_the_whole_path(dual):
    # End-effector 1.09 kg (the robot file) carrying 0.5 kg, the controller knowing it.
    result = cablerobot.simulate(dual, cablerobot.paper_path(), "sdre", payload=0.5)
    assert result.t[-1] == pytest.approx(20.0)
    assert len(result.t) == 20001
    assert not result.stopped_early
    worst = result.summary.max_position_error
    assert worst.value < 1e-3
    assert result.position_error.max() == worst.value
    assert result.min_tension.min() > 0
    assert result.summary.min_torque_margin.value > 0
    assert result.violation is None
    # first-order gain hold (the default): at most one update per 1 ms gain period, at least
    # one per max_gain_interval (20 ms)
    assert 1000 <= result.gain_update_time_us.count <= 20000
    assert result.feedback_time_us.count > 20000
    # Consistency of the statistics only: no test asserts on how long anything takes.
    stats = result.gain_update_time_us
    assert 0 <= stats.median_us <= stats.p99_us <= stats.max_us
    print(
        f"\nSDRE, payload known: max error {worst.value * 1e3:.4f} mm at {worst.time:.2f} s; "
        f"wall {result.wall_time_s:.2f} s; gain update median "
        f"{result.gain_update_time_us.median_us:.1f} us"
    )


@pytest.mark.slow
def test_sdre_and_lqr_stay_bounded_under_50_percent_payload_error(uncertain_runs):
    sdre, lqr = uncertain_runs["sdre"], uncertain_runs["lqr"]
    e_sdre = sdre.summary["max_position_error"]["value"]
    e_lqr = lqr.summary["max_position_error"]["value"]
    # Both bounded, inside the millimetre band, and much alike (docs/controllers.md: the
    # state-dependent matrices barely change along this path, so K(x) stays close to K(home);
    # the error is the static offset of the unknown weight under proportional feedback).
    assert e_sdre < 1e-3
    assert e_lqr < 1e-3
    assert abs(e_sdre - e_lqr) < 0.2 * max(e_sdre, e_lqr)
    # Bounded: the second half is no worse than twice the first.
    for result in (sdre, lqr):
        half = len(result.t) // 2
        assert result.position_error[half:].max() < 2 * result.position_error[:half].max()
    print("\n50 % payload uncertainty (0.5 kg carried, 0.25 kg assumed), whole paper path:")
    print(
        f"  {'controller':10s} {'max error [mm]':>15s} {'at [s]':>8s} {'rms [mm]':>9s} {'max |tau| [N m]':>16s}"
    )
    for name, result in uncertain_runs.items():
        worst = result.summary["max_position_error"]
        rms = np.sqrt(np.mean(result.position_error**2))
        print(
            f"  {name:10s} {worst['value'] * 1e3:15.4f} {worst['time']:8.2f} {rms * 1e3:9.4f} "
            f"{result.summary['max_abs_torque']['value']:16.4f}"
        )


def test_open_loop_with_an_exact_model_follows_the_path(dual):
    result = cablerobot.simulate(
        dual, cablerobot.paper_path(), "open_loop", payload=0.5, duration=1.0
    )
    assert result.position_error.max() < 1e-6
    assert np.abs(result.X - result.X_desired).max() < 1e-6


def test_open_loop_with_50_percent_payload_error_leaves_the_band(dual):
    result = cablerobot.simulate(
        dual, cablerobot.paper_path(), "open_loop", payload=0.5, model_payload=0.25, duration=1.0
    )
    assert result.summary["max_position_error"]["value"] > 1e-3
    assert result.violation["limit"] == "max_tracking_error"
    stopped = cablerobot.simulate(
        dual,
        cablerobot.paper_path(),
        "open_loop",
        payload=0.5,
        model_payload=0.25,
        duration=1.0,
        stop_on_violation=True,
    )
    assert stopped.stopped_early
    assert stopped.t[-1] == pytest.approx(result.violation["time"])
    assert stopped.position_error[-1] > 1e-3 >= stopped.position_error[-2]


def test_constraints_decide_what_stops_a_run(dual):
    # The open loop with half the payload unknown leaves the 1 mm band; with only tension
    # applied it runs to the end, with only accuracy it stops at that band's first crossing,
    # with a looser e_w later. The reports are the full run's up to there.
    args = (dual, cablerobot.paper_path(), "open_loop")
    kw = dict(payload=0.5, model_payload=0.25, duration=1.0, stop_on_violation=True)
    tension_only = cablerobot.simulate(*args, constraints=ConstraintSet.only("tension"), **kw)
    assert not tension_only.stopped_early and tension_only.violation is None
    assert tension_only.t[-1] == pytest.approx(1.0)
    checks = check_constraints(tension_only, dual, ConstraintSet())
    first = checks["accuracy"].first_violation_time
    assert not checks["accuracy"].satisfied and 0 < first < 1.0
    accuracy = cablerobot.simulate(*args, constraints=ConstraintSet.only("accuracy"), **kw)
    assert accuracy.stopped_early and accuracy.t[-1] == first
    assert accuracy.violation.constraint == _core.Constraint.accuracy
    k = len(accuracy.t)
    assert accuracy.position_error[-1] > 1e-3 >= np.max(accuracy.position_error[:-1])
    np.testing.assert_array_equal(accuracy.X, tension_only.X[:k])
    e_w = 0.5 * (1e-3 + tension_only.position_error.max())
    looser = cablerobot.simulate(
        *args, constraints=ConstraintSet.only("accuracy", max_tracking_error=e_w), **kw
    )
    assert looser.stopped_early and looser.t[-1] > first
    assert looser.position_error[-1] > e_w >= np.max(looser.position_error[:-1])
    # the recorded reports are the same as the stored samples evaluated afterwards
    rec = check_constraints(looser, dual, ConstraintSet(max_tracking_error=e_w))
    rep = check_constraints(looser, dual, ConstraintSet(max_tracking_error=e_w * (1 + 1e-15)))
    assert rec["accuracy"].value == rep["accuracy"].value == looser.position_error.max()
    with pytest.raises(ValueError, match="constraints must be a ConstraintSet"):
        cablerobot.simulate(*args, constraints="accuracy")


def test_rotational_variant_runs(dual, single):
    for robot in (dual, single):
        result = cablerobot.simulate(
            robot, cablerobot.paper_path(rotation=True), "sdre", payload=0.5, duration=1.0
        )
        psi = 6 * robot.end_effector + 3
        np.testing.assert_allclose(result.X[:, psi], 0.03 * np.sin(np.pi * result.t / 2), atol=1e-5)
        assert result.summary["max_position_error"]["value"] < 1e-3


def test_computed_torque_tracks(dual):
    result = cablerobot.simulate(
        dual,
        cablerobot.paper_path(),
        cablerobot.ComputedTorque(),
        payload=0.5,
        model_payload=0.25,
        duration=1.0,
    )
    assert result.summary["max_position_error"]["value"] < 1e-3


def test_monitors_catch_a_constructed_negative_tension(dual, tmp_path):
    # C pulled down at 15 m/s^2 with B held: the cables would have to push.
    t = np.linspace(0.0, 0.1, 101)
    X = np.tile(dual.home, (101, 1))
    X[:, 8] -= 0.5 * 15.0 * t**2
    result = cablerobot.simulate(dual, cablerobot.SampledTrajectory(t, X), "open_loop")
    worst = result.summary["min_tension"]
    assert worst["value"] < -1.0
    assert result.min_tension_cable[np.argmin(result.min_tension)] == worst.index
    # The tension reported is the model's inverse dynamics of the commanded motion.
    k = int(np.argmin(result.min_tension))
    Xs, Xds, Xdds = cablerobot.SampledTrajectory(t, X).evaluate(result.t[k])
    tensions = dual.inverse_dynamics(Xs, Xds, Xdds).tensions
    assert tensions.min() == pytest.approx(worst.value, abs=1e-3)
    stopped = cablerobot.simulate(
        dual, cablerobot.SampledTrajectory(t, X), "open_loop", stop_on_violation=True
    )
    assert stopped.stopped_early and stopped.violation is not None
    # The typed violation: the first sample, its cable and bound, through pickle and npz.
    stopped = cablerobot.simulate(
        dual,
        cablerobot.SampledTrajectory(t, X),
        "open_loop",
        stop_on_violation=True,
        constraints=ConstraintSet.only("tension"),
    )
    v = stopped.violation
    assert isinstance(v, _core.LimitViolation) and v.constraint == _core.Constraint.tension
    assert (v.limit, v.time, v.limit_value) == (
        "min_tension",
        stopped.t[-1],
        dual.limits.min_tension,
    )
    assert stopped.tensions[-1, v.index] == v.value == stopped.min_tension[-1] < v.limit_value
    assert pickle.loads(pickle.dumps(stopped)).violation == v
    stopped.save_npz(tmp_path / "stopped.npz")
    assert cablerobot.SimulationResult.load_npz(tmp_path / "stopped.npz").violation == v


def test_monitors_catch_a_constructed_cable_crossing(single):
    # single_stage's C yawing from 1.9 to 2.3 rad twists cables v1 and v3 through each other.
    t = np.linspace(0.0, 0.4, 41)
    u = t / 0.4
    X = np.tile(single.home, (41, 1))
    X[:, 5] = 1.9 + 0.4 * (3 * u**2 - 2 * u**3)
    result = cablerobot.simulate(
        single, cablerobot.SampledTrajectory(t, X, boundary="clamped"), "open_loop"
    )
    worst = result.summary["min_cable_distance"]
    assert worst.value < 5e-4
    assert {worst.index, worst.index2} <= {0, 2, 4} and worst.index != worst.index2
    assert result.min_cable_distance[0] > 0.01 and result.min_cable_distance[-1] > 0.01
    np.testing.assert_array_equal(
        result.cable_pair[np.argmin(result.min_cable_distance)], (worst.index, worst.index2)
    )


def test_sampled_loop_is_reported_unstable_at_1khz(dual):
    def sampled(rate):
        return cablerobot.simulate(
            dual,
            cablerobot.paper_path(),
            "sdre",
            payload=0.5,
            duration=0.02,
            timing="sampled",
            control_rate=rate,
        )

    with pytest.raises(
        cablerobot.SimulationError, match=r"unstable at 1000 Hz: spectral radius 1[0-9]\."
    ):
        sampled(1000.0)
    assert issubclass(cablerobot.SimulationError, RuntimeError)
    ok = sampled(10000.0)
    assert 0.99 < ok.max_spectral_radius < 1.0


def test_exact_timing_is_close_to_the_default(dual):
    kwargs = dict(payload=0.5, model_payload=0.25, duration=0.1)
    held = cablerobot.simulate(dual, cablerobot.paper_path(), "sdre", **kwargs)
    exact = cablerobot.simulate(dual, cablerobot.paper_path(), "sdre", timing="exact", **kwargs)
    assert np.abs(held.X - exact.X).max() < 1e-6
    assert exact.controller_diagnostics.gain_updates > held.controller_diagnostics.gain_updates


def test_result_files_and_pickling(dual, tmp_path):
    result = cablerobot.simulate(dual, cablerobot.paper_path(), "lqr", payload=0.2, duration=0.01)
    assert result.X.shape == (11, 12) and result.torques.shape == (11, 12)
    assert result.cable_pair.shape == (11, 2)
    table = result.table()
    assert table.shape == (11, len(result.columns))
    result.save_csv(tmp_path / "r.csv")
    with open(tmp_path / "r.csv") as f:
        header = f.readline().strip().split(",")
    assert header == list(result.columns)
    np.testing.assert_array_equal(np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=1), table)
    result.save_npz(tmp_path / "r.npz")
    back = cablerobot.SimulationResult.load_npz(tmp_path / "r.npz")
    np.testing.assert_array_equal(back.X, result.X)
    assert back.summary == result.summary and back.columns == result.columns
    assert type(back.summary) is _core.RunSummary
    assert type(back.summary.min_tension) is _core.WorstSample
    typed = ("gain_update_time_us", "feedback_time_us", "controller_diagnostics", "integrator")
    for name in typed:
        assert getattr(back, name) == getattr(result, name)
        assert type(getattr(back, name)) is type(getattr(result, name))
    assert result.integrator.steps > 0 and result.integrator.rhs_evaluations > 0
    # JSON keeps the settings (the active constraints as a list: JSON has no tuples)
    assert back.settings == {**result.settings, "constraints": list(result.settings["constraints"])}
    again = pickle.loads(pickle.dumps(result))
    assert again.summary == result.summary and again.integrator == result.integrator
    np.testing.assert_array_equal(again.tensions, result.tensions)
    assert result.settings["controller"] == "lqr" and result.settings["payload"] == 0.2


@contextlib.contextmanager
def ticking(ticks: list):
    """A thread appending to `ticks` every 0.2 ms, giving the GIL up in between, under a
    switch interval of an hour (the interpreter never takes the GIL from a thread by force);
    entered once the thread has ticked."""
    stop = threading.Event()

    def ticker():
        while not stop.is_set():
            ticks.append(time.monotonic())
            time.sleep(0.0002)  # gives the GIL up

    old_interval = sys.getswitchinterval()
    sys.setswitchinterval(3600.0)
    worker = threading.Thread(target=ticker)
    try:
        worker.start()
        while not ticks:
            time.sleep(0.001)
        yield
    finally:
        stop.set()
        sys.setswitchinterval(old_interval)
        worker.join()


def test_the_gil_is_released_during_a_run(dual, monkeypatch):
    """Another Python thread makes progress while the C++ run is in flight.

    No wall-time threshold: with a switch interval of an hour the interpreter never takes the
    GIL from a thread by force, so the ticker can only run when a thread gives the GIL up.
    The count of its ticks is read just before and just after the C++ call (inside a wrapper
    of the binding, with no blocking call in between); ticks that fall between those two
    reads happened while C++ ran without the GIL. With the GIL held through the run there
    would be none, on any machine, however fast or loaded."""
    import cablerobot.simulation as simulation_module

    ticks: list = []
    original = simulation_module._core._simulate
    in_flight: list = []

    def wrapped(*args):
        before = len(ticks)
        raw = original(*args)
        in_flight.append(len(ticks) - before)
        return raw

    monkeypatch.setattr(simulation_module._core, "_simulate", wrapped)
    trajectory = cablerobot.paper_path()
    with ticking(ticks):
        # Several runs, so that a ticker thread the OS does not schedule for one whole run
        # (a loaded machine) cannot fail the test; one run with progress proves the release.
        for _ in range(10):
            cablerobot.simulate(dual, trajectory, "sdre", payload=0.5, duration=0.05)
            if in_flight[-1] > 0:
                break
    assert max(in_flight) > 0, in_flight


def test_the_gil_test_sees_a_held_gil():
    """The check above can fail: work that keeps the GIL (a pure Python loop) lets the ticker
    make no progress at all under the same switch interval."""
    ticks: list = []
    with ticking(ticks):
        before = len(ticks)
        sum(i * i for i in range(300_000))
        during = len(ticks) - before
    assert during == 0


def test_bad_arguments_raise_value_error(dual, single):
    path = cablerobot.paper_path()
    with pytest.raises(ValueError, match="timing"):
        cablerobot.simulate(dual, path, timing="discrete")
    with pytest.raises(ValueError, match="longer than the trajectory"):
        cablerobot.simulate(dual, path, duration=25.0)
    with pytest.raises(ValueError, match="payload"):
        cablerobot.simulate(dual, path, payload=-1.0)
    with pytest.raises(ValueError, match="model_payload"):
        cablerobot.simulate(dual, path, model_payload=float("nan"))
    with pytest.raises(ValueError, match="gain_rate"):
        cablerobot.simulate(dual, path, gain_rate=0.0, duration=0.01)
    with pytest.raises(ValueError, match="initial_state"):
        cablerobot.simulate(dual, path, initial_state=np.zeros(3))
    with pytest.raises(ValueError, match="trajectory must be"):
        cablerobot.simulate(dual, "paper")
    with pytest.raises(ValueError, match="coordinates"):
        cablerobot.simulate(dual, cablerobot.SampledTrajectory([0.0, 1.0], np.zeros((2, 6))))
    with pytest.raises(ValueError, match="stop_on_violation"):
        cablerobot.simulate(single, path, stop_on_violation="yes")
