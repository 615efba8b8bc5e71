"""The controller comparison study (cablerobot.paper.controller_comparison, ``cablerobot paper --only
controllers``) with a cheap configuration: the paper's path cut to its first 2 s, a coarse DLCC
tolerance, three controllers, both motor models.

Structure: the Markdown/CSV table has one row per (controller, motors), every cell is run and
carries its numbers, and the figure is written. Physics on the same
runs: a controller that does not know the payload carries less than one that does, the
closed loops are then limited by accuracy, the static sag is linear in the unknown weight (the
error at 100 % is twice the one at 50 %), the open loop (no feedback) carries far less than the
closed loops; and each error in the table is that of an independent run of simulate() at that
fraction of the DLCC with the controller assuming 0 kg.
"""

from __future__ import annotations

import csv
import io
import os
import pickle

import cablerobot
import numpy as np
import pytest
from cablerobot.dlcc import RunOptions
from cablerobot.paper import controller_comparison as controller_study
from cablerobot.paper import studies
from cablerobot.paper.controller_comparison import ControllerStudySettings

matplotlib = pytest.importorskip("matplotlib")
from matplotlib.image import imread  # noqa: E402

pytestmark = pytest.mark.slow

OPTIONS = RunOptions(duration=2.0, output_dt=0.01)
TOLERANCE = 0.05
VARIANTS = ("open_loop", "lqr", "sdre", "sdre_integral", "sdre_estimator")


@pytest.fixture(scope="module")
def cheap(tmp_path_factory):
    out = tmp_path_factory.mktemp("controllers")
    settings = studies.PaperSettings(
        tolerance=TOLERANCE,
        simulation=OPTIONS,
        controllers=ControllerStudySettings(variants=VARIANTS),
    )
    report = studies.run_paper(out, settings, only=("controllers",), jobs=2)
    return out, report, settings


def _rows(report):
    return {(r["variant"], r["motors"]): r for r in report.studies["controllers"].data["rows"]}


def test_table_figure_and_csv_have_one_row_per_cell(cheap):
    out, report, _ = cheap
    files = set(os.listdir(out))
    assert {
        "controllers.md",
        "controllers.csv",
        "controllers_comparison.png",
        "results.md",
        "results.json",
    } <= files
    img = imread(str(out / "controllers_comparison.png"))
    assert img.shape[0] > 300 and img.shape[1] > 500 and img[..., :3].std() > 0.05
    table = list(csv.DictReader(io.StringIO((out / "controllers.csv").read_text())))
    assert len(table) == len(VARIANTS) * 2
    assert [(r["controller"], r["motors"]) for r in table] == [
        (v.label, m)
        for v in controller_study.VARIANTS
        if v.key in VARIANTS
        for m in controller_study.MOTOR_MODELS
    ]
    for r in table:
        numbers = (
            "dlcc_known_kg",
            "dlcc_unknown_kg",
            "max_error_50pct_m",
            "max_error_100pct_m",
            "max_error_50pct_settled_m",
            "max_error_100pct_settled_m",
        )
        assert "status" not in r and "skipped" not in r["note"], r
        assert all(float(r[k]) >= 0 for k in numbers), r
        assert int(r["runs"]) >= 5
        for f in ("50", "100"):  # the error after the transient is part of the whole run's
            assert float(r[f"max_error_{f}pct_settled_m"]) <= float(r[f"max_error_{f}pct_m"])
    md = (out / "controllers.md").read_text()
    assert md.count("\n| ") == len(table) + 1  # header + rows
    assert "closed-loop runs" in md and "s of run time" in md


def test_physics_of_the_comparison(cheap):
    _, report, settings = cheap
    rows = _rows(report)
    robot = cablerobot.load_robot("dual_stage")
    e_w = robot.limits["max_tracking_error"]
    sdre, lqr, ol = rows[("sdre", "ideal")], rows[("lqr", "ideal")], rows[("open_loop", "ideal")]
    for r in (sdre, lqr):
        # without integral action the unknown weight leaves a static sag: accuracy binds, far
        # below the known-payload capacity (torque)
        assert r["binding_known"].startswith("torque")
        assert r["binding_unknown"].startswith("accuracy")
        assert r["dlcc_unknown_kg"] < 0.5 * r["dlcc_known_kg"]
        err = dict((e["fraction"], e["max_error_m"]) for e in r["errors"])
        assert err[1.0] > e_w  # the whole DLCC unknown leaves the 1 mm band
        assert err[1.0] == pytest.approx(2 * err[0.5], rel=0.05)  # sag linear in the weight
    # no feedback: an unknown weight makes C sink, so the open loop carries grams
    assert ol["dlcc_unknown_kg"] < 0.1 * sdre["dlcc_unknown_kg"]
    for motors in ("ideal", "saturating"):
        r = rows[("sdre", motors)]
        if motors == "saturating":
            # the plant clips the torque: never the binding constraint, and every payload the
            # ideal motors carry the saturating ones carry too
            assert not r["binding_known"].startswith("torque")
            assert r["dlcc_known_kg"] >= sdre["dlcc_known_kg"] - TOLERANCE
        # the table's error is that of a run at that fraction with the model assuming 0 kg
        run = cablerobot.simulate(
            robot,
            cablerobot.paper_path(),
            "sdre",
            payload=0.5 * r["dlcc_known_kg"],
            model_payload=0.0,
            **dict(
                OPTIONS.kwargs(), **({"saturate_motors": True} if motors == "saturating" else {})
            ),
        )
        err = dict((e["fraction"], e["max_error_m"]) for e in r["errors"])
        assert err[0.5] == pytest.approx(float(np.max(run.position_error)), rel=1e-9)
    for variant in ("sdre_integral", "sdre_estimator"):
        r = rows[(variant, "ideal")]
        # what integral action / estimation are for: the unknown payload no longer costs the
        # capacity that the plain SDRE loses to its sag
        assert r["dlcc_unknown_kg"] > sdre["dlcc_unknown_kg"]
        # and after the transient in which it takes the weight up, C stays within e_w carrying
        # the whole known-payload DLCC unknown (Fig. 12's claim)
        late = dict((e["fraction"], e["max_error_m"]) for e in r["settled_errors"])
        assert late[1.0] < e_w


def test_paper_rows_and_results_table(cheap):
    out, report, _ = cheap
    rows = report.studies["controllers"].rows
    assert any("Fig. 12" in r.paper for r in rows)
    assert any("Fig. 7" in r.paper for r in rows)
    for r in rows:
        assert r.computed and r.note and r.unit
    assert "| controllers |" in (out / "results.md").read_text()


def test_jobs_pickle_and_settings_are_checked():
    s = studies.PaperSettings(
        simulation=RunOptions(duration=0.2, output_dt=0.05),
        controllers=ControllerStudySettings(variants=("lqr",), motors=("ideal",)),
    )
    context = controller_study.prepare(s)
    jobs = controller_study.jobs(s, context)
    assert set(jobs) == {
        "dlcc/controllers/lqr/ideal/known",
        "dlcc/controllers/lqr/ideal/unknown",
    }
    for job in jobs.values():
        assert pickle.loads(pickle.dumps(job)) == job
    assert jobs["dlcc/controllers/lqr/ideal/unknown"].settings.model_payload == 0.0
    assert jobs["dlcc/controllers/lqr/ideal/known"].settings.model_payload is None
    assert controller_study.follow_up_keys(s, context) == ("dlcc/controllers/lqr/ideal/known",)
    with pytest.raises(ValueError, match="unknown variant 'pid'"):
        ControllerStudySettings(variants=("pid",))
    with pytest.raises(ValueError, match="unknown motor model 'ideal2'"):
        ControllerStudySettings(motors=("ideal2",))
    with pytest.raises(ValueError, match="fractions"):
        ControllerStudySettings(fractions=(0.0,))
    # the comparison is asked for by name: the default paper run is the paper's figures
    assert "controllers" in studies.STUDIES and "controllers" not in studies.DEFAULT_STUDIES
