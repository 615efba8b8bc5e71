"""The gain hold and the skip rule of gain updates (issue 30, docs/simulation.md "Gain hold").

The first-order hold (the default) against the zero-order hold (the scheme before) and the
"exact" law (the gain re-solved at every right-hand side, the reference of the continuous SDRE
law) on the paper's 20 s runs: the worst tracking error, which the DLCC search and the paper's
table read, within 1e-3 relative or 1e-9 m; the skip rule's counts; the settings' errors.
"""

import cablerobot
import numpy as np
import pytest


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= max(1e-3 * abs(b), 1e-9)


@pytest.mark.parametrize("rotation", [False, True])
def test_first_order_hold_keeps_the_paper_runs_worst_error(dual, rotation):
    path = cablerobot.paper_path(rotation=rotation)
    kwargs = dict(payload=0.5, model_payload=0.25)
    first = cablerobot.simulate(dual, path, "sdre", **kwargs)
    zero = cablerobot.simulate(dual, path, "sdre", gain_hold="zero_order", **kwargs)
    exact = cablerobot.simulate(dual, path, "sdre", timing="exact", **kwargs)
    assert first.settings["gain_hold_used"] == "first_order"
    assert zero.settings["gain_hold_used"] == "zero_order"
    for other in (zero, exact):
        assert _close(
            first.summary.max_position_error.value, other.summary.max_position_error.value
        )
        # the other constraints' worst values too (the DLCC reads them)
        assert _close(first.summary.min_torque_margin.value, other.summary.min_torque_margin.value)
        assert _close(first.summary.min_tension.value, other.summary.min_tension.value)
    # The path itself stays within a few micrometres of the exact law (measured 7e-7 m).
    assert np.abs(first.X - exact.X).max() < 5e-6
    # No integrator stop at every update: far fewer steps and gain updates than 1 per ms.
    assert first.integrator.steps < zero.integrator.steps / 5
    assert first.gain_update_time_us.count < zero.gain_update_time_us.count / 5
    assert zero.gain_update_time_us.count == 20000


def test_longer_gain_intervals_move_the_path_more(dual):
    kwargs = dict(payload=0.5, model_payload=0.25, duration=4.0)
    path = cablerobot.paper_path()
    exact = cablerobot.simulate(dual, path, "sdre", timing="exact", **kwargs)
    gaps = [
        np.abs(
            cablerobot.simulate(dual, path, "sdre", max_gain_interval=h, **kwargs).X - exact.X
        ).max()
        for h in (0.002, 0.05)
    ]
    assert gaps[0] < gaps[1]


def test_skip_rule_counts(dual):
    kwargs = dict(payload=0.5, model_payload=0.25, duration=2.0, gain_hold="zero_order")
    path = cablerobot.paper_path()
    plain = cablerobot.simulate(dual, path, "sdre", **kwargs)
    zero_tol = cablerobot.simulate(dual, path, "sdre", gain_tolerance=0.0, **kwargs)
    assert zero_tol.controller_diagnostics.gain_solves_skipped == 0
    assert zero_tol.controller_diagnostics.gain_updates == zero_tol.gain_update_time_us.count
    np.testing.assert_array_equal(zero_tol.X, plain.X)
    skipping = cablerobot.simulate(dual, path, "sdre", gain_tolerance=1e-4, **kwargs)
    d = skipping.controller_diagnostics
    assert d.gain_solves_skipped > 0
    assert d.gain_updates + d.gain_solves_skipped == skipping.gain_update_time_us.count
    assert 0.0 < d.max_skip_error_estimate <= 1e-4
    assert _close(skipping.summary.max_position_error.value, plain.summary.max_position_error.value)
    assert np.abs(skipping.X - plain.X).max() < 1e-6
    # the first-order hold skips too
    first = cablerobot.simulate(
        dual, path, "sdre", payload=0.5, model_payload=0.25, duration=2.0, gain_tolerance=1e-2
    )
    assert first.controller_diagnostics.gain_solves_skipped > 0


def test_controllers_with_internal_state_run_zero_order(dual):
    path = cablerobot.paper_path()
    integral = cablerobot.SDRE(integral=cablerobot.IntegralAction(weights=2e4))
    r = cablerobot.simulate(dual, path, integral, payload=0.5, duration=0.05)
    assert r.settings["gain_hold_used"] == "zero_order"
    assert r.gain_update_time_us.count == 50
    noisy = cablerobot.simulate(
        dual, path, "sdre", payload=0.5, duration=0.05, measurement_noise_position=1e-6
    )
    assert noisy.settings["gain_hold_used"] == "zero_order"


def test_bad_gain_settings(dual):
    path = cablerobot.paper_path()
    with pytest.raises(ValueError, match="gain_hold"):
        cablerobot.simulate(dual, path, duration=0.01, gain_hold="second_order")
    with pytest.raises(ValueError, match="gain_tolerance"):
        cablerobot.simulate(dual, path, duration=0.01, gain_tolerance=-1e-3)
    with pytest.raises(ValueError, match="max_gain_interval"):
        cablerobot.simulate(dual, path, duration=0.01, max_gain_interval=0.0)


@pytest.mark.system
def test_the_command_line_and_run_options_carry_the_gain_settings(tmp_path):
    # The three settings reach the run from the DLCC's RunOptions and from the CLI's flags.
    import json
    import subprocess
    import sys

    from cablerobot.dlcc import RunOptions

    options = RunOptions(duration=0.2, gain_hold="zero_order", gain_tolerance=1e-4)
    robot = cablerobot.load_robot("single_stage")
    run = cablerobot.simulate(robot, cablerobot.paper_path(), "sdre", **options.kwargs())
    assert run.settings["gain_hold_used"] == "zero_order"
    assert run.controller_diagnostics.gain_solves_skipped > 0  # the tolerance arrived
    with pytest.raises(ValueError, match="RunOptions fails: gain_tolerance"):
        RunOptions(gain_tolerance=-1.0)
    with pytest.raises(ValueError, match="RunOptions fails: gain_hold must be one of"):
        RunOptions(gain_hold=1)
    out = tmp_path / "run.json"
    args = ["simulate", "--robot", "single_stage", "--duration", "0.2", "--json"]
    for hold in ("zero_order", "first_order"):
        proc = subprocess.run(
            [sys.executable, "-m", "cablerobot", *args, "--gain-hold", hold],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 0, proc.stderr
        out.write_text(proc.stdout)
        assert json.loads(out.read_text())["gain_hold"] == hold
