"""The paper's studies: the static scan of the middle path, and the whole set written by
run_paper / ``cablerobot paper`` (with a reduced but real configuration: every study, every
figure and the table, each run 2 s long instead of 20 s, coarser DLCC tolerance)."""

from __future__ import annotations

import json
import os

import cablerobot
import numpy as np
import pytest
from cablerobot.dlcc import RunOptions
from cablerobot.paper import studies

matplotlib = pytest.importorskip("matplotlib")
from matplotlib.image import imread  # noqa: E402

EXPECTED_FIGURES = {
    "fig07_tracking",
    "fig08_torques",
    "fig09_rotation",
    "fig10_torque_saturation",
    "fig11_errors",
    "fig12_unknown_payload",
    "fig13_middle_path_scan",
    "fig13_torque_saturation",
    "fig14_errors",
}
PAPER_NUMBERS = {"4.5", "10.5", "0.3", "12.4", "11.8"}


def test_static_capacity_against_a_direct_computation():
    robot = cablerobot.load_robot("dual_stage")
    path = cablerobot.paper_path(middle="follow", middle_offset=(0.0, 0.0, -0.30))
    cap = studies.static_capacity(robot, path, num_samples=41)
    # direct: bisection on the payload, checking r T_i <= tau_s (1 - |beta'|/omega_0) and
    # T_i >= T_min at every sample
    times = np.linspace(0.0, 20.0, 41)
    X, Xd, _ = path.evaluate(times, robot)
    motor = robot.motors[0]

    def ok(m):
        for x, xd in zip(X, Xd, strict=True):
            T = robot.static_tensions(x, payload=m)
            speed = np.abs(robot.motor_speeds(x, xd))
            env = motor["stall_torque"] * (1 - speed / motor["free_speed"])
            if np.any(motor["drum_radius"] * T > env) or np.any(T < 0):
                return False
        return True

    lo, hi = 0.0, 50.0
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    assert cap == pytest.approx(lo, abs=1e-5)


def test_middle_path_scan_prefers_a_lower_following_b():
    settings = studies.PaperSettings(moving_scales=(0.0, 1.0), moving_heights=(-0.20, -0.30, -0.40))
    cap, best = studies.middle_path_scan(settings, num_samples=41)
    assert cap.shape == (3, 2)
    finite = np.where(np.isfinite(cap), cap, -np.inf)
    i, j = np.unravel_index(np.argmax(finite), cap.shape)
    assert best == (settings.moving_scales[j], settings.moving_heights[i])
    # docs/studies.md: a lower B that follows C carries more
    assert cap[2, 1] > cap[1, 1] > cap[0, 1]
    assert cap[0, 1] > cap[0, 0]


@pytest.fixture(scope="module")
def reduced_paper(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    settings = studies.PaperSettings(
        tolerance=0.05, simulation=RunOptions(duration=2.0, output_dt=0.005)
    )
    report = studies.run_paper(out, settings, jobs=2)
    return out, report


@pytest.mark.slow
def test_run_paper_writes_every_figure_and_the_table(reduced_paper):
    out, report = reduced_paper
    files = set(os.listdir(out))
    assert {f"{stem}.png" for stem in EXPECTED_FIGURES} <= files
    assert {"results.md", "results.json"} <= files
    for stem in EXPECTED_FIGURES:
        img = imread(str(out / f"{stem}.png"))
        assert img.shape[0] > 300 and img.shape[1] > 500
        assert img[..., :3].std() > 0.05, stem  # not blank
    table = json.loads((out / "results.json").read_text())
    rows = table["rows"]
    assert {r["paper"] for r in rows} >= PAPER_NUMBERS
    for r in rows:
        assert r["computed"] and r["note"] and r["unit"]
    studies_done = {r["study"] for r in rows}
    assert {
        "Fig. 7",
        "Fig. 8",
        "Fig. 9",
        "Figs. 10-11",
        "Fig. 12",
        "Fig. 13",
        "Fig. 14",
    } <= studies_done
    md = (out / "results.md").read_text()
    assert md.count("\n|") >= len(rows) + 1
    for number in PAPER_NUMBERS:
        assert f"| {number} |" in md


@pytest.mark.slow
def test_run_paper_numbers_are_consistent(reduced_paper):
    out, report = reduced_paper
    data = {k: v.data for k, v in report.studies.items()}
    fixed = data["fig10_11"]
    assert fixed["single_stage/dlcc_kg"] > 0 and fixed["dual_stage/dlcc_kg"] > 0
    assert fixed["ratio"] == pytest.approx(
        fixed["dual_stage/dlcc_kg"] / fixed["single_stage/dlcc_kg"]
    )
    for key in ("single_stage/search", "dual_stage/search"):
        search = fixed[key]
        assert search["upper_kg"] - search["payload_kg"] <= 0.05
    moving = data["fig13_14"]
    # adding the accuracy bound can only lower the capacity
    assert moving["dlcc_kg"] <= moving["torque_saturated_kg"] + 1e-12
    # the moving middle platform (chosen by the scan) carries more than B fixed at -0.20 m
    assert moving["dlcc_kg"] > fixed["dual_stage/dlcc_kg"]
    unknown = data["fig12"]
    assert unknown["unknown_payload_kg"] == fixed["dual_stage/dlcc_kg"]
    assert unknown["open_loop/accuracy_capacity_kg"] < unknown["sdre/unknown_payload_dlcc_kg"]
    assert unknown["open_loop/max_error_m"] > unknown["sdre/max_error_m"]
    tracking = data["fig07"]
    for robot in ("single_stage", "dual_stage"):
        assert tracking[f"{robot}/open_loop/max_error_m"] > tracking[f"{robot}/sdre/max_error_m"]


def test_run_paper_rejects_bad_input(tmp_path):
    with pytest.raises(ValueError, match="unknown study 'fig99'"):
        studies.run_paper(tmp_path, only=("fig99",))
    with pytest.raises(ValueError, match="jobs"):
        studies.run_paper(tmp_path, jobs=0)
    with pytest.raises(ValueError, match="load_uncertainty"):
        studies.PaperSettings(load_uncertainty=1.5)


def test_jobs_and_results_pickle_and_runs_are_pure():
    import pickle

    opts = RunOptions(duration=0.5, output_dt=0.01)
    job = studies.DLCCJob(
        "single_stage",
        studies.PathSpec(),
        "sdre",
        studies.PaperSettings(simulation=opts, tolerance=0.05).dlcc_settings(),
    )
    clone = pickle.loads(pickle.dumps(job))
    assert clone == job
    a, b = job.run(), clone.run()
    assert [s.payload for s in a.history] == [s.payload for s in b.history]
    assert a.payload_kg == b.payload_kg
    again = pickle.loads(pickle.dumps(a))
    assert again.payload_kg == a.payload_kg
    assert np.array_equal(again.feasible_run.torques, a.feasible_run.torques)
    sim = studies.SimJob(
        "dual_stage",
        studies.PathSpec(middle="follow", middle_offset=(0, 0, -0.3)),
        "lqr",
        0.5,
        0.25,
        opts,
    )
    assert np.array_equal(pickle.loads(pickle.dumps(sim)).run().X, sim.run().X)


def test_run_paper_sequential_with_dependent_studies(tmp_path):
    settings = studies.PaperSettings(
        tolerance=0.05,
        moving_heights=(-0.30, -0.40),
        simulation=RunOptions(duration=0.5, output_dt=0.01),
    )
    report = studies.run_paper(tmp_path, settings, only=("fig12", "fig13_14"), jobs=1)
    assert set(report.studies) == {"fig12", "fig13_14"}
    assert {os.path.basename(f) for f in report.files} == {
        "fig12_unknown_payload.png",
        "fig13_middle_path_scan.png",
        "fig13_torque_saturation.png",
        "fig14_errors.png",
        "results.md",
        "results.json",
    }
    fig12 = report.studies["fig12"].data
    assert fig12["unknown_payload_kg"] > 0
    moving = report.studies["fig13_14"].data
    assert moving["middle_height_m"] in (-0.30, -0.40)
    assert moving["dlcc_kg"] <= moving["torque_saturated_kg"] + 1e-12
