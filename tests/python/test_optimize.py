"""The middle-path parametrisation, the optimiser on a problem whose optimum is known from a
fine grid, reproducibility, the design mode and its bounds file, the command line."""

from __future__ import annotations

import json
import math

import cablerobot
import numpy as np
import pytest
from cablerobot.capacity import path_capacity
from cablerobot.optimize.search import (
    DesignSpec,
    EvaluationSettings,
    MiddlePathSpec,
    OptimizerSettings,
    evaluate_middle_path,
    optimize_design,
    optimize_middle_path,
    path_phase,
    read_design_bounds,
    read_middle_csv,
)

ROBOT = cablerobot.load_robot("dual_stage")
COARSE = EvaluationSettings(sample_dt=0.1, stride=1, height_dt=0.1)


def test_phase_is_one_turn_from_rest_to_rest():
    t = np.linspace(0, 20, 2001)
    phi = path_phase(t, 20.0)
    assert phi[0] == 0 and phi[-1] == pytest.approx(2 * math.pi)
    assert np.all(np.diff(phi) >= 0)
    X, _, _ = cablerobot.paper_path().evaluate(t, ROBOT)
    np.testing.assert_allclose(X[:, 6], 0.05 * np.cos(phi), atol=1e-12)
    np.testing.assert_allclose(X[:, 7], 0.05 * np.sin(phi), atol=1e-12)


def test_follow_and_fixed_parameters_reproduce_the_papers_middle_motions():
    spec = MiddlePathSpec()
    for p, ref in (
        (spec.follow(0.05), cablerobot.paper_path(middle="follow", middle_offset=(0, 0, -0.40))),
        (spec.fixed(-0.20), cablerobot.paper_path()),
    ):
        ours = path_capacity(ROBOT, spec.trajectory(p, ROBOT), sample_dt=0.01, stride=1)
        theirs = path_capacity(ROBOT, ref, sample_dt=0.01, stride=1)
        # B's path through a clamped spline of 201 knots: the same capacity to 0.1 %
        assert ours.payload_kg == pytest.approx(theirs.payload_kg, rel=1e-3)
        assert ours.binding.index == theirs.binding.index


def test_admissibility_height_and_interference_are_reported():
    spec = MiddlePathSpec(min_height_above=0.10)
    e = evaluate_middle_path(ROBOT, spec, spec.follow(0.05), COARSE)
    assert not e.admissible
    assert e.violations[0][0] == "height above C"
    assert e.violations[0][1] == pytest.approx(0.05, abs=1e-9)
    assert e.objective > 0
    ok = evaluate_middle_path(ROBOT, MiddlePathSpec(), MiddlePathSpec().follow(0.10), COARSE)
    assert ok.admissible and ok.objective == pytest.approx(-ok.capacity_kg)


def _family_spec() -> MiddlePathSpec:
    # two free parameters: B's constant roll and pitch, B following C 5 cm above
    fixed = (0.0, 0.0)
    return MiddlePathSpec(
        harmonics=0,
        constant_bounds=(fixed, fixed, (0.05, 0.05), (-0.15, 0.15), (-0.15, 0.15), fixed),
    )


def test_optimiser_finds_the_grid_optimum_of_a_two_parameter_family():
    spec = _family_spec()
    rolls = np.linspace(-0.15, 0.15, 21)  # spacing 0.015 rad
    pitches = np.linspace(-0.15, 0.15, 21)
    grid = np.full((rolls.size, pitches.size), -np.inf)
    for i, a in enumerate(rolls):
        for j, b in enumerate(pitches):
            e = evaluate_middle_path(ROBOT, spec, np.array([0, 0, 0.05, a, b, 0.0]), COARSE)
            if e.admissible:
                grid[i, j] = e.capacity_kg
    i, j = np.unravel_index(int(np.argmax(grid)), grid.shape)
    res = optimize_middle_path(
        ROBOT,
        spec,
        OptimizerSettings(seed=3, max_evaluations=300, workers=1, evaluation=COARSE),
    )
    assert res.evaluation.admissible
    a, b = res.parameters[3], res.parameters[4]
    spacing = 0.015 + 1e-9
    assert abs(a - rolls[i]) <= spacing and abs(b - pitches[j]) <= spacing, (a, b, i, j)
    # at least as good as the grid's best (the grid is a subset of the search space)
    assert res.evaluation.capacity_kg >= grid[i, j] - 1e-9
    assert res.evaluation.capacity_kg > res.start_evaluation.capacity_kg


def test_seeded_runs_repeat_and_the_pool_does_not_change_the_result():
    spec = _family_spec()
    runs = [
        optimize_middle_path(
            ROBOT,
            spec,
            OptimizerSettings(seed=5, max_evaluations=60, workers=w, evaluation=COARSE),
        )
        for w in (1, 2, 1)
    ]
    for r in runs[1:]:
        np.testing.assert_array_equal(r.parameters, runs[0].parameters)
        assert r.evaluations == runs[0].evaluations


def test_design_bounds_file_errors_name_the_entry(tmp_path):
    good = tmp_path / "b.toml"
    good.write_text('[bounds]\n"rings.A.radius" = [0.5, 0.9]\n"bodies.B.home_z" = [-0.4, -0.15]\n')
    params = read_design_bounds(good, ROBOT)
    assert params == (("rings.A.radius", 0.5, 0.9), ("bodies.B.home_z", -0.4, -0.15))
    for text, match in (
        ('[bounds]\n"rings.Z.radius" = [0.5, 0.9]\n', "no ring with prefix 'Z'"),
        ('[bounds]\n"rings.A.colour" = [0.5, 0.9]\n', "unknown parameter"),
        ('[bounds]\n"rings.A.radius" = [0.9, 0.5]\n', "low <= high"),
        ('[bounds]\n"rings.A.radius" = [-0.1, 0.5]\n', "radius must be > 0"),
        ("[other]\n", "expected \\[bounds\\]"),
        ("[bounds\n", "b.toml"),
    ):
        good.write_text(text)
        with pytest.raises(ValueError, match=match):
            read_design_bounds(good, ROBOT)


def test_design_mode_changes_the_geometry_and_writes_a_loadable_robot(tmp_path):
    spec = DesignSpec(
        parameters=(("rings.A.radius", 0.40, 0.68), ("bodies.B.home_z", -0.40, -0.15))
    )
    designed = spec.robot(ROBOT, np.array([0.5, -0.3]))
    pts = designed.cable_points(designed.home)
    assert np.hypot(*pts[0][0, :2]) == pytest.approx(0.5)  # A1, (k, 3) rows
    assert designed.home[2] == pytest.approx(-0.3)
    res = optimize_design(
        ROBOT, spec, OptimizerSettings(seed=2, max_evaluations=40, workers=1, evaluation=COARSE)
    )
    assert res.evaluation.admissible
    assert res.evaluation.capacity_kg >= res.start_evaluation.capacity_kg
    path = tmp_path / "robot.toml"
    path.write_text(spec.robot(ROBOT, res.parameters).toml)
    again = cablerobot.load_robot(str(path))
    cap = path_capacity(again, spec.path_for(again), sample_dt=0.1, stride=1)
    assert cap.payload_kg == pytest.approx(res.evaluation.capacity_kg, rel=1e-9)


def test_cli_middle_path_writes_files_that_dlcc_accepts(tmp_path, capsys):
    from cablerobot.cli import main

    out = tmp_path / "opt"
    code = main(
        [
            "optimize",
            "middle-path",
            "--out",
            str(out),
            "--max-evaluations",
            "30",
            "--workers",
            "1",
            "--no-verify",
            "--json",
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["evaluations"] >= 30
    for name in summary["files"]:
        assert (out / name).is_file(), name
    middle = read_middle_csv(out / "middle_path.csv")
    assert middle.X.shape == (201, 6)
    # the fast capacity of the written path is the reported optimum
    path = cablerobot.paper_path(middle=middle)
    assert path_capacity(ROBOT, path).payload_kg == pytest.approx(
        summary["optimum"]["capacity_kg"], rel=1e-9
    )
    code = main(
        [
            "dlcc",
            "--middle-file",
            str(out / "middle_path.csv"),
            "--duration",
            "0.5",
            "--json",
            "--quiet",
        ]
    )
    assert code == 0
    assert json.loads(capsys.readouterr().out)["payload_kg"] > 0


def test_cli_bad_bounds_file_is_an_error_not_a_traceback(tmp_path, capsys):
    from cablerobot.cli import main

    bounds = tmp_path / "b.toml"
    bounds.write_text('[bounds]\n"rings.Q.radius" = [0.1, 0.2]\n')
    code = main(["optimize", "design", "--bounds", str(bounds), "--out", str(tmp_path / "o")])
    assert code == 2
    assert "no ring with prefix 'Q'" in capsys.readouterr().err
