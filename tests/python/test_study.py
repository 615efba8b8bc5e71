"""Uncertainty studies (cablerobot.study): the plant/model split, perturbations, study files,
statistics, and execution on a real Dask LocalCluster of worker processes."""

from __future__ import annotations

import json
import os
import pathlib
import signal
import sqlite3
import subprocess
import sys
import threading
import time

import cablerobot as cr
import numpy as np
import pytest
from cablerobot import study
from cablerobot.study.perturb import nominal_robot, plant_robot
from cablerobot.study.runs import closed_loop
from cablerobot.study.standins import ISHIGAMI_INDICES

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


# ---- the controller's model may differ from the plant ------------------------------------
def test_model_robot_heavier_body_equals_model_payload():
    """A controller built from a robot whose C is 0.25 kg heavier sees exactly what a
    controller assuming a 0.25 kg payload sees (the payload is a point mass at C's origin)."""
    robot = cr.load_robot("dual_stage")
    text = robot.toml.replace("mass = 1.09", "mass = 1.34").replace('"dual_stage"', '"heavier"')
    heavier = cr.Robot.from_toml(text, "heavier")
    assert heavier.body_masses[1] == pytest.approx(1.34)
    path = cr.paper_path(duration=2.0)
    kw = dict(duration=0.05, output_dt=5e-3)
    reference = cr.simulate(robot, path, "sdre", payload=0.5, model_payload=0.25, **kw)
    split = cr.simulate(
        robot, path, "sdre", payload=0.5, model_payload=0.0, model_robot=heavier, **kw
    )
    same = cr.simulate(robot, path, "sdre", payload=0.5, model_payload=0.0, **kw)
    np.testing.assert_allclose(split.torques, reference.torques, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(
        split.position_error, reference.position_error, rtol=1e-7, atol=1e-13
    )
    # and the model matters: assuming no payload on the nominal robot is another run
    assert np.max(np.abs(same.torques - reference.torques)) > 1e-3
    assert split.settings["model_robot"] == "heavier"


def test_model_robot_must_have_the_plants_sizes():
    with pytest.raises(ValueError, match="model_robot 'single_stage' has 1 bodies and 6 cables"):
        cr.simulate(
            cr.load_robot("dual_stage"),
            cr.paper_path(),
            payload=0.1,
            duration=0.01,
            model_robot=cr.load_robot("single_stage"),
        )


# ---- perturbations ---------------------------------------------------------------------
def test_perturbations_change_only_their_fields():
    nominal = nominal_robot(cr.builtin_robot_toml("dual_stage"), "dual_stage")
    hows = {
        "points.A1.x": "add",
        "points.B2.z": "add",
        "motors.damping": "scale",
        "cables.q3.motor.drum_radius": "scale",
        "bodies.C.mass": "scale",
        "bodies.B.inertia": "scale",
    }
    params = {
        "points.A1.x": 0.001,
        "points.B2.z": -0.002,
        "motors.damping": 1.2,
        "cables.q3.motor.drum_radius": 0.9,
        "bodies.C.mass": 1.1,
        "bodies.B.inertia": 2.0,
    }
    plant = plant_robot(nominal, params, hows)
    zero = np.zeros(nominal.num_coordinates)
    for route, p, q in zip(
        nominal.cable_routes, nominal.cable_points(zero), plant.cable_points(zero), strict=True
    ):
        expected = np.array(p, dtype=float)
        for k, label in enumerate(route):
            if label == "A1":
                expected[k, 0] += 0.001
            if label == "B2":
                expected[k, 2] -= 0.002
        np.testing.assert_array_equal(np.asarray(q), expected)
    for k, (m0, m1) in enumerate(zip(nominal.motors, plant.motors, strict=True)):
        assert m1["damping"] == pytest.approx(1.2 * m0["damping"], rel=1e-15)
        scale = 0.9 if nominal.cable_names[k] == "q3" else 1.0
        assert m1["drum_radius"] == pytest.approx(scale * m0["drum_radius"], rel=1e-15)
        assert m1["stall_torque"] == m0["stall_torque"]
    assert plant.body_masses == [nominal.body_masses[0], pytest.approx(1.1 * 1.09)]
    np.testing.assert_allclose(plant.body_inertias[0], 2 * np.asarray(nominal.body_inertias[0]))
    # a zero perturbation of every point reproduces the nominal model exactly
    same = plant_robot(nominal, {"points.C1.y": 0.0}, {"points.C1.y": "add"})
    X = nominal.home
    np.testing.assert_array_equal(same.cable_jacobian(X), nominal.cable_jacobian(X))
    np.testing.assert_array_equal(same.mass_matrix(X, 0.3), nominal.mass_matrix(X, 0.3))
    # nothing shared was changed
    assert nominal.motors[0]["damping"] == 0.01
    # the plant pickles (it carries its own robot-file text)
    import pickle

    again = pickle.loads(pickle.dumps(plant))
    assert again.motors == plant.motors


def test_invalid_perturbation_is_a_robot_file_error():
    nominal = nominal_robot(cr.builtin_robot_toml("dual_stage"), "dual_stage")
    with pytest.raises(cr.RobotFileError, match=r"bodies 'C'\.mass: expected a positive number"):
        plant_robot(nominal, {"bodies.C.mass": -0.5}, {"bodies.C.mass": "scale"})


def _hand_written(table, **replace):
    """The dual stage's robot file with its [payload] table (the last one) replaced by
    ``table``, and lines replaced as given: a plant written by hand."""
    text = cr.builtin_robot_toml("dual_stage")
    head = text[: text.index("[payload]")]
    for old, new in replace.items():
        head = head.replace(old, new)
    return cr.Robot.from_toml(head + table, "hand-written")


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def test_payload_position_and_com_perturbations_are_the_robot_file_fields():
    """payload.position.* and bodies.<b>.com.* give the plant a robot file with those fields
    written by hand would give, and the mass matrix changes by the parallel-axis terms of an
    offset point mass (docs/model.md), computed here independently."""
    nominal = nominal_robot(cr.builtin_robot_toml("dual_stage"), "dual_stage")
    a = np.array([0.03, -0.01, -0.02])
    params = {f"payload.position.{axis}": float(v) for axis, v in zip("xyz", a, strict=True)}
    plant = plant_robot(nominal, params, {k: "add" for k in params})
    hand = _hand_written('[payload]\nbody = "C"\nposition = [0.03, -0.01, -0.02]\n')
    X, m_p = nominal.home, 0.7
    np.testing.assert_array_equal(plant.mass_matrix(X, m_p), hand.mass_matrix(X, m_p))
    # at home (zero angles: R = P = I) body C's block gains [[0, -[s]x], [[s]x, -m_p [a]x^2]]
    # with s = m_p a, beside the payload's mass m_p I3 the nominal model already has
    delta = plant.mass_matrix(X, m_p) - nominal.mass_matrix(X, m_p)
    expected = np.zeros_like(delta)
    c = slice(6, 12)
    expected[c, c] = np.block(
        [[np.zeros((3, 3)), -_skew(m_p * a)], [_skew(m_p * a), -m_p * _skew(a) @ _skew(a)]]
    )
    np.testing.assert_allclose(delta, expected, atol=1e-15)
    # and gravity now has a moment about C's origin: s x g
    zero = np.zeros(nominal.num_coordinates)
    torques = np.zeros(nominal.num_cables)
    np.testing.assert_array_equal(
        plant.forward_dynamics(X, zero, torques, m_p), hand.forward_dynamics(X, zero, torques, m_p)
    )
    # without a [payload] table the perturbation names the payload body (the last body)
    bare = cr.builtin_robot_toml("dual_stage")
    bare = bare[: bare.index("[payload]")]
    no_table = nominal_robot(bare, "no [payload]")
    moved = plant_robot(no_table, {"payload.position.x": 0.03}, {"payload.position.x": "add"})
    np.testing.assert_array_equal(
        moved.mass_matrix(X, m_p),
        _hand_written('[payload]\nbody = "C"\nposition = [0.03, 0.0, 0.0]\n').mass_matrix(X, m_p),
    )
    # a centre of mass: bodies.C.com.z = 0.01 ("value") is com = [0, 0, 0.01] in the file
    com = plant_robot(nominal, {"bodies.C.com.z": 0.01}, {"bodies.C.com.z": "value"})
    by_hand = _hand_written(
        '[payload]\nbody = "C"\n',
        **{
            "home = [0.0, 0.0, -0.45, 0.0, 0.0, 0.0]": "home = [0.0, 0.0, -0.45, 0.0, 0.0, 0.0]\ncom = [0.0, 0.0, 0.01]"
        },
    )
    assert not np.array_equal(com.mass_matrix(X, m_p), nominal.mass_matrix(X, m_p))
    np.testing.assert_array_equal(com.mass_matrix(X, m_p), by_hand.mass_matrix(X, m_p))


def _same_as_direct(output, spec, plant, payload, **options):
    """A study run's metrics are those of cablerobot.simulate run directly on ``plant`` with
    the controller on the nominal dual stage (a BASE study: 50 ms, assumed payload 0.25 kg)."""
    direct = cr.simulate(
        plant,
        cr.paper_path(duration=2.0),
        "sdre",
        payload=payload,
        model_payload=0.25,
        duration=0.05,
        model_robot=cr.load_robot("dual_stage"),
        **spec.timing,
        **options,
    )
    assert output.metrics["max_tracking_error"] == float(np.max(direct.position_error))
    assert output.metrics["max_abs_torque"] == float(np.max(np.abs(direct.torques)))
    assert output.metrics["min_tension"] == float(np.min(direct.tensions))


def test_a_run_with_a_payload_offset_is_the_run_of_the_hand_written_plant():
    """A study run with payload.position sampled gives exactly the metrics of the same
    closed-loop run done directly on a hand-written plant (controller on the nominal robot)."""
    spec = study.parse_study(
        BASE.replace("model = 0.25", "plant = 0.6\nmodel = 0.25")
        + "[[parameters]]\nname = 'payload.position.xz'\ndistribution = 'uniform'\n"
        "low = -0.03\nhigh = 0.03\n"
    )
    assert spec.parameter_names == ("payload.position.x", "payload.position.z")
    offset = closed_loop(
        spec.run_inputs(), {"payload.position.x": 0.03, "payload.position.z": -0.02}
    )
    centred = closed_loop(spec.run_inputs(), {"payload.position.x": 0.0, "payload.position.z": 0.0})
    hand = _hand_written('[payload]\nbody = "C"\nposition = [0.03, 0.0, -0.02]\n')
    _same_as_direct(offset, spec, hand, payload=0.6)
    # the offset reaches the plant: the controller, which assumes C's origin, tracks worse
    # (4.6 % in these first 50 ms)
    assert offset.metrics["max_tracking_error"] > 1.02 * centred.metrics["max_tracking_error"]


@pytest.mark.parametrize("noisy", [False, True])
def test_nested_dlcc_is_the_dlcc_of_the_plant(noisy):
    """Unperturbed, the nested DLCC is find_dlcc of the nominal robot (the plant equals the
    controller's model), with the study's constraints, assumed payload and timing (and with
    measurement noise, the run's noise in every run of the search)."""
    text = """
name = "d"
duration = 0.3
[trajectory]
duration = 20.0
[timing]
output_dt = 0.01
[payload]
model = 0.0
[constraints]
apply = ["torque", "accuracy"]
[[parameters]]
name = "motors.damping"
distribution = "uniform"
low = 0.5
high = 2.0
[design]
n = 2
[outputs]
dlcc = { tolerance = 0.02, max_payload = 5.0 }
"""
    noise = {}
    if noisy:
        from cablerobot.study.spec import noise_seed, run_key

        text += "[measurement_noise]\nposition = 1e-5\nvelocity = 1e-4\n"
        inputs = study.parse_study(text).run_inputs()
        noise = dict(
            measurement_noise_position=1e-5,
            measurement_noise_velocity=1e-4,
            noise_seed=noise_seed(run_key(inputs, {"motors.damping": 1.0})),
        )
    spec = study.parse_study(text)
    out = closed_loop(spec.run_inputs(), {"motors.damping": 1.0})
    settings = cr.DLCCSettings(
        constraints=cr.ConstraintSet.only("torque", "accuracy"),
        model_payload=0.0,
        tolerance=0.02,
        max_payload=5.0,
        simulation=cr.RunOptions(duration=0.3, output_dt=0.01, **noise),
    )
    direct = cr.find_dlcc(cr.load_robot("dual_stage"), cr.paper_path(), "sdre", settings)
    assert out.metrics["dlcc"] == direct.payload_kg
    assert 0.5 < direct.payload_kg < 5.0


# ---- study files ----------------------------------------------------------------------
BASE = """
name = "t"
duration = 0.05
[trajectory]
duration = 2.0
[timing]
output_dt = 0.005
[payload]
model = 0.25
[design]
type = "monte_carlo"
n = 4
seed = 3
"""


@pytest.mark.parametrize(
    "extra, message",
    [
        (
            "[[parameters]]\nname = 'payload'\ndistribution = 'uniform'\nlow = 0\nhihg = 1\n",
            "unknown key; did you mean 'high'",
        ),
        (
            "[[parameters]]\nname = 'payload'\ndistribution = 'gamma'\n",
            "parameters 'payload'.distribution: expected one of",
        ),
        (
            "[[parameters]]\nname = 'payload'\ndistribution = 'uniform'\nlow = 1\nhigh = 0\n",
            "expected low < high",
        ),
        (
            "[[parameters]]\nname = 'bodies.D.mass'\ndistribution = 'normal'\nmean = 1\nstd = 0.1\n",
            "expected a body among B, C, got 'D'",
        ),
        (
            "[[parameters]]\nname = 'payload.offset.x'\ndistribution = 'normal'\nmean = 0\nstd = 0.01\n",
            r"or payload\.position\.x\|y\|z\|xyz .*got 'payload\.offset\.x'",
        ),
        (
            "[[parameters]]\nname = 'payload.position.w'\ndistribution = 'normal'\nmean = 0\nstd = 0.01\n",
            r"expected payload\.position\.x\|y\|z\|xyz, got 'payload\.position\.w'",
        ),
        (
            "[[parameters]]\nname = 'payload.position.x'\nhow = 'scale'\ndistribution = 'normal'\nmean = 0\nstd = 0.01\n",
            "how: expected 'add' or 'value' for payload.position.x, got 'scale'",
        ),
        (
            "[[parameters]]\nname = 'bodies.C.com.q'\ndistribution = 'normal'\nmean = 0\nstd = 0.01\n",
            r"expected bodies\.C\.com\.x\|y\|z\|xyz",
        ),
        (
            "[[parameters]]\nname = 'points.A1.x'\nhow = 'scale'\ndistribution = 'normal'\nmean = 0\nstd = 0.01\n",
            "how: expected 'add' for points.A1.x, got 'scale'",
        ),
        (
            "[[parameters]]\nname = 'points.Z9.x'\ndistribution = 'normal'\nmean = 0\nstd = 0.01\n",
            "a point on a cable among A1",
        ),
        (
            "[[parameters]]\nname = 'payload'\nhow = 'scale'\ndistribution = 'normal'\nmean = 0\nstd = 0.01\n",
            "how: expected 'value' for payload, got 'scale'",
        ),
    ],
)
def test_study_file_errors_name_the_field(tmp_path, extra, message):
    with pytest.raises(study.StudyFileError, match=message):
        study.load_study(write(tmp_path, "s.toml", BASE + extra))


NOISE = "[measurement_noise]\nposition = 1e-5\nvelocity = 1e-4\n"


@pytest.mark.parametrize(
    "extra, message",
    [
        (
            "[measurement_noise]\nposition = -1e-5\n",
            r"measurement_noise\.position: expected a number >= 0",
        ),
        ("[measurement_noise]\nposition = 1e-5\nsed = 1\n", "unknown key; did you mean 'seed'"),
        (NOISE + "[timing]\nmode = 'exact'\n", "not with timing.mode = 'exact'"),
    ],
)
def test_measurement_noise_fields_are_checked(extra, message):
    text = BASE.replace("[timing]\noutput_dt = 0.005\n", "") + extra
    with pytest.raises(study.StudyFileError, match=message):
        study.parse_study(text)


def test_zero_measurement_noise_is_the_study_without_it():
    base = study.parse_study(BASE)
    zero = study.parse_study(BASE + "[measurement_noise]\nposition = 0.0\nseed = 4\n")
    assert zero.measurement_noise is None and zero.study_id == base.study_id


def test_a_noisy_run_is_simulate_with_the_noise_seed_of_its_key():
    """A run with [measurement_noise] is cablerobot.simulate with those standard deviations
    and noise_seed(run key): the same run alone or again sees the same noise, another seed in
    the study file other noise, and the noise reaches the controller."""
    from cablerobot.study.spec import noise_seed, run_key

    text = BASE.replace("model = 0.25", "plant = 0.3\nmodel = 0.25") + NOISE
    spec = study.parse_study(text)
    inputs, params = spec.run_inputs(), {}
    noisy = closed_loop(inputs, params)
    assert closed_loop(inputs, params).metrics == noisy.metrics
    _same_as_direct(
        noisy,
        spec,
        cr.load_robot("dual_stage"),
        payload=0.3,
        measurement_noise_position=1e-5,
        measurement_noise_velocity=1e-4,
        noise_seed=noise_seed(run_key(inputs, params)),
    )
    quiet = closed_loop(study.parse_study(text.replace(NOISE, "")).run_inputs(), params)
    other = closed_loop(study.parse_study(text + "seed = 7\n").run_inputs(), params)
    assert quiet.metrics["max_abs_torque"] != noisy.metrics["max_abs_torque"]
    assert other.metrics["max_abs_torque"] != noisy.metrics["max_abs_torque"]


def test_the_noise_seed_is_the_run_key_s_first_64_bits():
    from cablerobot.study.spec import noise_seed, run_key

    inputs = study.parse_study(BASE).run_inputs()
    a, b = run_key(inputs, {"payload": 0.1}), run_key(inputs, {"payload": 0.2})
    assert noise_seed(a) == int(a[:16], 16) and 0 <= noise_seed(a) < 2**64
    assert noise_seed(a) != noise_seed(b)


@pytest.mark.parametrize(
    "name", sorted(f for f in os.listdir(os.path.join(ROOT, "examples")) if f.startswith("study_"))
)
def test_the_example_study_files_are_valid(name):
    spec = study.load_study(os.path.join(ROOT, "examples", name))
    assert spec.parameters and spec.name


def test_study_file_wildcards_expand(tmp_path):
    s = study.load_study(
        write(
            tmp_path,
            "s.toml",
            BASE
            + "[[parameters]]\nname = 'points.A*.xyz'\ndistribution = 'uniform'\nlow = -0.002\nhigh = 0.002\n",
        )
    )
    assert s.parameter_names == tuple(f"points.A{i}.{a}" for i in (1, 2, 3) for a in "xyz")
    assert all(p.how == "add" for p in s.parameters)


def test_sobol_design_needs_a_power_of_two(tmp_path):
    text = BASE.replace('type = "monte_carlo"\nn = 4', 'type = "sobol"\nn = 6') + (
        "[[parameters]]\nname = 'payload'\ndistribution = 'uniform'\nlow = 0\nhigh = 1\n"
    )
    with pytest.raises(study.StudyFileError, match=r"design\.n: expected a power of 2"):
        study.load_study(write(tmp_path, "s.toml", text))


# ---- statistics ------------------------------------------------------------------------
@pytest.mark.parametrize("k, n", [(0, 10), (10, 10), (3, 17), (95, 100), (1, 1), (500, 1000)])
def test_clopper_pearson_matches_scipy_binomtest(k, n):
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    p = study.clopper_pearson(k, n)
    assert p.low == pytest.approx(ci.low, abs=1e-12)
    assert p.high == pytest.approx(ci.high, abs=1e-12)
    assert p.estimate == k / n


def test_distributions_sample_what_they_say():
    from cablerobot.study.distributions import Distribution, design_matrix

    dists = [
        Distribution("truncated_normal", mean=1.0, std=0.5, low=0.8, high=1.1),
        Distribution("discrete", values=(1.0, 2.0, 5.0), weights=(1.0, 2.0, 1.0)),
        Distribution("log_normal", median=2.0, sigma=0.3),
    ]
    X = design_matrix("monte_carlo", dists, 20000, 7, {})
    assert X[:, 0].min() >= 0.8 and X[:, 0].max() <= 1.1
    freq = [np.mean(X[:, 1] == v) for v in (1.0, 2.0, 5.0)]
    np.testing.assert_allclose(freq, [0.25, 0.5, 0.25], atol=0.015)
    assert np.median(X[:, 2]) == pytest.approx(2.0, rel=0.02)
    assert np.std(np.log(X[:, 2])) == pytest.approx(0.3, rel=0.03)
    grid = design_matrix("grid", dists[:2], 0, 0, {0: 4, 1: 0})
    assert grid.shape == (12, 2)
    np.testing.assert_allclose(np.unique(grid[:, 0]), np.linspace(0.8, 1.1, 4))


# ---- execution on a real LocalCluster --------------------------------------------------
@pytest.fixture(scope="module")
def client():
    from dask.distributed import Client, LocalCluster

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    cluster = LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", memory_limit=0
    )
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


STANDIN = """
name = "standin"
[execution]
run_function = "cablerobot.study.standins:{function}"
[design]
type = "{design}"
n = {n}
seed = {seed}
"""


def standin(
    tmp_path, function="sleepy_sum", design="monte_carlo", n=8, seed=1, params="", name="s.toml"
):
    text = STANDIN.format(function=function, design=design, n=n, seed=seed) + params
    return write(tmp_path, name, text)


X01 = "[[parameters]]\nname = 'x'\ndistribution = 'uniform'\nlow = 0.0\nhigh = {high}\n"


@pytest.mark.system
def test_study_gives_the_metrics_of_the_runs_done_one_by_one(tmp_path, client):
    text = BASE + (
        "[[parameters]]\nname = 'payload'\ndistribution = 'uniform'\nlow = 0.2\nhigh = 0.6\n"
        "[[parameters]]\nname = 'motors.damping'\ndistribution = 'normal'\nmean = 1.0\nstd = 0.2\n"
        "[[parameters]]\nname = 'points.A2.z'\ndistribution = 'uniform'\nlow = -0.002\nhigh = 0.002\n"
        "[[parameters]]\nname = 'initial.C.x'\ndistribution = 'normal'\nmean = 0.0\nstd = 0.0005\n"
        "[[parameters]]\nname = 'payload.position.y'\ndistribution = 'uniform'\nlow = -0.02\nhigh = 0.02\n"
        "[outputs]\ntime_series = true\n"
    )
    text += NOISE  # the noise of a run is the same on a worker as alone (its key's seed)
    spec = study.load_study(write(tmp_path, "s.toml", text))
    db = str(tmp_path / "s.db")
    frame = study.run(spec, db, client=client)
    assert list(frame["status"]) == ["ok"] * 4
    inputs = spec.run_inputs()
    for _, row in frame.iterrows():
        params = {n: row[n] for n in spec.parameter_names}
        alone = closed_loop(inputs, params)
        for metric, value in alone.metrics.items():
            assert row[metric] == value, metric
        with np.load(os.path.join(db + ".series", row["series"])) as series:
            assert np.max(series["position_error"]) == row["max_tracking_error"]
    # the runs differ (the parameters reach the plant), and an offset start shows in the error
    assert frame["max_tracking_error"].nunique() == 4
    assert frame["max_tracking_error"].min() > 1e-5
    report = study.write_report(db, str(tmp_path / "report"))
    assert os.path.exists(tmp_path / "report" / "error_bands.png")
    assert "Probability that every constraint holds" in report.markdown


@pytest.mark.system
def test_ishigami_sobol_indices_through_the_pipeline(tmp_path, client):
    params = "".join(
        f"[[parameters]]\nname = '{x}'\ndistribution = 'uniform'\nlow = -3.141592653589793\nhigh = 3.141592653589793\n"
        for x in ("x1", "x2", "x3")
    )
    path = standin(tmp_path, "ishigami", "sobol", 1024, 11, params)
    db = str(tmp_path / "ishigami.db")
    frame = study.run(path, db, client=client)
    assert len(frame) == 1024 * 5 and (frame["status"] == "ok").all()
    analysis = study.analyze(db)
    [indices] = [s for s in analysis.sobol if s.metric == "y"]
    for i, name in enumerate(indices.names):
        s1, st = ISHIGAMI_INDICES[name]
        assert abs(indices.S1[i] - s1) <= indices.S1_conf[i], (name, indices.S1[i], s1)
        assert abs(indices.ST[i] - st) <= indices.ST_conf[i], (name, indices.ST[i], st)
        assert indices.S1_conf[i] < 0.1
    study.write_report(db, str(tmp_path / "r"))
    assert os.path.exists(tmp_path / "r" / "sobol.png")
    assert (
        json.loads((tmp_path / "r" / "report.json").read_text())["sobol"][0]["metric"] == "feasible"
    )


@pytest.mark.system
def test_a_raising_run_is_stored_as_failed_with_its_message(tmp_path, client):
    path = standin(tmp_path, n=16, seed=5, params=X01.format(high=1.0))
    db = str(tmp_path / "f.db")
    frame = study.run(path, db, client=client)
    failed = frame[frame["status"] == "failed"]
    expected = frame["x"] > 0.9
    assert expected.sum() >= 1 and (frame["status"] == "failed").equals(expected)
    for _, row in failed.iterrows():
        assert row["error"] == f"ValueError: x = {row['x']:.6f} is above 0.9 (a stand-in failure)"
        assert np.isnan(row["y"])
    analysis = study.analyze(db)
    assert [f.index for f in analysis.failures] == list(failed["index"])
    assert analysis.failures[0].params == {"x": failed.iloc[0]["x"]}


@pytest.mark.system
def test_a_killed_worker_loses_no_run(tmp_path, client):
    path = standin(tmp_path, n=24, seed=2, params=X01.format(high=0.8))
    db = str(tmp_path / "k.db")
    pids = client.run(os.getpid)
    victim = sorted(pids.values())[0]
    killed_at = []

    def kill_in_the_middle():  # once some runs are stored, so others are in flight
        while _rows(db) < 4:
            time.sleep(0.02)
        killed_at.append(_rows(db))
        os.kill(victim, signal.SIGKILL)

    killer = threading.Thread(target=kill_in_the_middle, daemon=True)
    killer.start()
    frame = study.run(path, db, client=client, batch_size=2)
    killer.join(timeout=10)
    assert killed_at and killed_at[0] < 24  # it died in the middle of the study
    assert victim not in client.run(os.getpid).values()  # it really died (and was replaced)
    assert (frame["status"] == "ok").all() and len(frame) == 24
    connection = sqlite3.connect(db)
    keys = [k for (k,) in connection.execute("SELECT key FROM runs")]
    assert len(keys) == len(set(keys)) == 24
    np.testing.assert_allclose(frame["y"], frame["x"])


@pytest.mark.system
def test_execution_stats_account_for_the_workers_time(tmp_path, client):
    """execute() says where the workers' time went: the runs (as the database stores them),
    in tasks outside the runs, between tasks, before the first and after the last; every
    part is >= 0 (a worker thread runs one task at a time) and they add up to threads x wall."""
    from cablerobot.study.execute import execute

    client.wait_for_workers(2)  # a worker killed by an earlier test is back
    path = standin(tmp_path, n=12, seed=6, params=X01.format(high=0.8))
    db = str(tmp_path / "stats.db")
    stats = execute(path, db, client=client, batch_size=3)
    assert (stats.runs, stats.tasks, stats.threads) == (12, 4, 2)
    stored = sqlite3.connect(db).execute("SELECT SUM(wall_time) FROM runs").fetchone()[0]
    assert stats.run_seconds == pytest.approx(stored, rel=1e-12)
    assert stats.run_seconds >= 12 * 0.1  # each stand-in run sleeps 0.1 s
    parts = [stats.task_overhead_seconds, stats.gap_seconds, stats.head_seconds, stats.tail_seconds]
    assert all(p >= 0 for p in parts), parts
    assert stats.run_seconds + sum(parts) == pytest.approx(stats.threads * stats.wall, rel=1e-9)
    assert stats.overhead_per_run == pytest.approx(
        (stats.task_overhead_seconds + stats.gap_seconds) / 12
    )
    assert execute(path, db, client=client) is None  # nothing left to run


@pytest.mark.system
def test_resume_skips_finished_runs_and_a_changed_study_is_refused(tmp_path, client):
    path = standin(tmp_path, n=6, seed=4, params=X01.format(high=0.5))
    db = str(tmp_path / "r.db")
    first = study.run(path, db, client=client)
    finished = dict(sqlite3.connect(db).execute("SELECT key, finished FROM runs").fetchall())
    again = study.run(path, db, client=client)
    assert (
        dict(sqlite3.connect(db).execute("SELECT key, finished FROM runs").fetchall()) == finished
    )
    assert again.equals(first)
    changed = standin(tmp_path, n=6, seed=5, params=X01.format(high=0.5), name="changed.toml")
    with pytest.raises(study.StudyMismatchError, match=r"differs in: design\.seed"):
        study.run(changed, db, client=client)
    status = study.read_status(db)
    assert (status.total, status.done, status.failed) == (6, 6, 0)


# ---- the driver killed, interrupted; the command line ---------------------------------
def _driver(path, db, log, *extra):
    env = dict(os.environ, CABLEROBOT_STUDY_TEST_LOG=log, OPENBLAS_NUM_THREADS="1")
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cablerobot",
            "study",
            "run",
            path,
            "--db",
            db,
            "--workers",
            "1",
            "--quiet",
            *extra,
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _rows(db):
    if not os.path.exists(db):
        return 0
    try:
        return sqlite3.connect(db).execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def _wait_rows(db, count, process, timeout=120):
    start = time.monotonic()
    while _rows(db) < count:
        assert process.poll() is None, process.communicate()
        assert time.monotonic() - start < timeout
        time.sleep(0.05)


def _executed(log):
    with open(log) as f:
        return [float(line) for line in f if line.strip()]


def _stored_x(db):
    return [json.loads(p)["x"] for (p,) in sqlite3.connect(db).execute("SELECT params FROM runs")]


@pytest.mark.system
def test_driver_killed_with_sigkill_then_resumed(tmp_path):
    path = standin(tmp_path, n=20, seed=8, params=X01.format(high=0.8))
    db = str(tmp_path / "d.db")
    first_log, second_log = str(tmp_path / "first.log"), str(tmp_path / "second.log")
    driver = _driver(path, db, first_log, "--batch-size", "1")
    _wait_rows(db, 4, driver)
    os.killpg(driver.pid, signal.SIGKILL)  # the driver and its workers, at once
    driver.communicate()
    assert sqlite3.connect(db).execute("PRAGMA integrity_check").fetchone() == ("ok",)
    stored = set(_stored_x(db))
    assert 4 <= len(stored) < 20
    again = _driver(path, db, second_log)
    out, err = again.communicate(timeout=180)
    assert again.returncode == 0, err
    assert "20 of 20 runs stored" in out
    keys = [k for (k,) in sqlite3.connect(db).execute("SELECT key FROM runs")]
    assert len(keys) == len(set(keys)) == 20
    rerun = _executed(second_log)
    assert not stored & set(rerun)  # no finished run was repeated
    assert set(rerun) | stored == set(_stored_x(db)) and len(rerun) == len(set(rerun))


@pytest.mark.system
def test_sigint_stops_cleanly_and_says_how_to_resume(tmp_path):
    path = standin(tmp_path, n=40, seed=9, params=X01.format(high=0.8))
    db = str(tmp_path / "i.db")
    driver = _driver(path, db, str(tmp_path / "log"))
    _wait_rows(db, 2, driver)
    driver.send_signal(signal.SIGINT)
    out, err = driver.communicate(timeout=60)
    assert driver.returncode == 130, err
    assert "Traceback" not in err
    assert f"resume with: cablerobot study run {path} --db {db}" in err
    assert sqlite3.connect(db).execute("PRAGMA integrity_check").fetchone() == ("ok",)
    status = subprocess.run(
        [sys.executable, "-m", "cablerobot", "study", "status", db], capture_output=True, text=True
    )
    assert status.returncode == 0 and "of 40 finished" in status.stdout


def test_study_status_counts_what_the_store_holds(tmp_path):
    """status is one aggregate query over the runs (its time on 100,000 rows is measured in
    benchmarks/bench_study.py)."""
    path = standin(tmp_path, n=20000, seed=1, params=X01.format(high=0.8))
    spec = study.load_study(path)
    from cablerobot.study.runs import RunRecord
    from cablerobot.study.store import Store

    store = Store(str(tmp_path / "big.db"), spec, 20000)
    store.add(
        RunRecord(
            f"{i:064x}", i, {"x": 0.5}, "ok" if i % 10 else "failed", {"y": 0.5}, wall_time=0.5
        )
        for i in range(12000)
    )
    store.close()
    status = study.read_status(str(tmp_path / "big.db"))
    assert (status.total, status.done, status.failed) == (20000, 12000, 1200)
    assert status.run_seconds == pytest.approx(6000.0)
    text = status.describe()
    assert "12000 of 20000 finished (10800 ok, 1200 failed), 8000 to go" in text
    assert "resume: cablerobot study run STUDY_FILE --db" in text


# ---- hardening (issue 22: H3-H10) -------------------------------------------------------
def _spec_store(tmp_path, n=4, params=None, name="h.db", **records):
    """A finished stand-in study database written through Store (no cluster)."""
    from cablerobot.study.runs import RunRecord
    from cablerobot.study.store import Store

    path = standin(tmp_path, n=n, seed=3, params=params or X01.format(high=0.5))
    spec = study.load_study(path)
    from cablerobot.study.execute import count_runs, samples

    names, matrix, keys = samples(spec.canonical())
    db = str(tmp_path / name)
    store = Store(db, spec, count_runs(spec.canonical()))
    store.add(
        RunRecord(
            k,
            i,
            dict(zip(names, row, strict=True)),
            "ok",
            {"y": row[0], "feasible": 1.0},
            wall_time=0.1,
        )
        for i, (k, row) in enumerate(zip(keys, matrix.tolist(), strict=True))
    )
    store.close()
    return path, db


def test_design_blocks_are_salib_numpy_and_meshgrid_designs():
    """H3: the driver reads the design in blocks; the blocks are the same numbers as SALib's
    Saltelli sample, numpy's default_rng(seed).random((n, d)) and the meshgrid of the levels."""
    from cablerobot.study.distributions import Distribution, design_chunks
    from SALib.sample import sobol

    unit = [Distribution("uniform", low=0.0, high=1.0)] * 3
    problem = {"num_vars": 3, "names": ["a", "b", "c"], "bounds": [[0.0, 1.0]] * 3}
    for second in (False, True):
        whole = sobol.sample(problem, 64, calc_second_order=second, seed=7)
        for rows in (1, 23, 64, 10_000):
            blocks = list(design_chunks("sobol", unit, 64, 7, {}, second, rows=rows))
            assert [s for s, _ in blocks] == list(np.cumsum([0] + [len(b) for _, b in blocks[:-1]]))
            np.testing.assert_array_equal(np.vstack([b for _, b in blocks]), whole)
    u = np.random.default_rng(11).random((1000, 3))
    blocks = [b for _, b in design_chunks("monte_carlo", unit, 1000, 11, {}, rows=77)]
    np.testing.assert_array_equal(np.vstack(blocks), u)
    dists = [
        Distribution("uniform", low=0.0, high=1.0),
        Distribution("discrete", values=(1.0, 2.0, 5.0)),
    ]
    axes = [np.linspace(0, 1, 4), np.array([1.0, 2.0, 5.0])]
    mesh = np.column_stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")])
    blocks = [b for _, b in design_chunks("grid", dists, 0, 0, {0: 4, 1: 0}, rows=5)]
    np.testing.assert_array_equal(np.vstack(blocks), mesh)


def _monte_carlo_canonical(n):
    spec = study.parse_study(
        STANDIN.format(function="sleepy_sum", design="monte_carlo", n=n, seed=1)
        + X01.format(high=1.0)
    )
    return spec.canonical()


def test_the_driver_memory_of_a_large_design_is_bounded():
    """H3: a design of N rows is counted in about 9 bytes a row (the keys' 64-bit prefixes
    and a flag; on main the design, every key and a dict per run were built whole: 1.4 kB a
    row, 1.4 GB) plus one block, and the runs of a 10^7-row design are taken a block at a
    time: taking its first 20,000 runs allocates what a few blocks hold, not what 10^7 rows
    would (the documented maximum failed with MemoryError)."""
    import tracemalloc

    from cablerobot.study.distributions import CHUNK_ROWS
    from cablerobot.study.execute import _Pending, count_runs

    n = 60_000  # the bound is per row (10^6 rows: the same; the time under tracemalloc is long)
    canonical = _monte_carlo_canonical(n)
    # one block: CHUNK_ROWS rows of a 64-character key (~113 B), a dict of one float (~250 B)
    # and the row's list and float (~150 B): ~0.5 kB a row
    block = CHUNK_ROWS * 600
    tracemalloc.start()
    try:
        assert count_runs(canonical) == n  # continuous samples: no two rows alike
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 9 * n + 2 * block, peak

    class NothingStored:
        def stored(self, keys):
            return set()

    outstanding: set = set()
    pending = _Pending(_monte_carlo_canonical(10_000_000), NothingStored(), outstanding)
    tracemalloc.start()
    try:
        taken = [pending.pop() for _ in range(20_000)]
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert [run[1] for run in taken] == list(range(20_000))  # design order, none skipped
    assert len(outstanding) == 20_000
    # the 20,000 runs taken (kept by this test) and two blocks in the making
    assert peak < 20_000 * 600 + 3 * block, peak


def test_the_adaptive_batch_counts_the_drivers_bookkeeping_and_is_bounded():
    """H3: runs of 10 us made batches of 180,000 runs (30 s between commits); the batch now
    holds about TARGET_BATCH_SECONDS of work counting the driver's time per run, at most
    MAX_BATCH_RUNS and a fair share of what is left."""
    from cablerobot.study.execute import MAX_BATCH_RUNS, TARGET_BATCH_SECONDS, adaptive_batch_size

    assert adaptive_batch_size(float("nan"), 0.0, 10**7, 2) == 1
    for run in (1e-6, 1e-5, 1e-3, 0.1, 0.7, 30.0):
        for driver in (0.0, 2e-5, 1.5e-4):
            for remaining in (1, 7, 1000, 10**7):
                size = adaptive_batch_size(run, driver, remaining, 2)
                assert 1 <= size <= MAX_BATCH_RUNS
                assert size <= max(1, -(-remaining // 4))
                # about 5 s of work and bookkeeping (a run longer than that: one a batch)
                assert size == 1 or size * (run + driver) <= TARGET_BATCH_SECONDS * (1 + 1e-9)
    assert adaptive_batch_size(1e-5, 1e-3, 10**7, 2) == int(TARGET_BATCH_SECONDS / 1.01e-3)


@pytest.mark.parametrize(
    "table, field",
    [
        ("distribution = 'log_normal'\nmedian = 1.0\nsigma = 1000.0", "sigma must be at most 84.1"),
        ("distribution = 'normal'\nmean = 0.0\nstd = 1e308", "std must be at most 1.218e+299"),
        ("distribution = 'uniform'\nlow = -1.7e308\nhigh = 1.7e308", "expected |low| <= 1e+300"),
        ("distribution = 'discrete'\nvalues = [1.0, 1e305]", "values of magnitude at most 1e+300"),
    ],
)
def test_distributions_whose_samples_overflow_are_refused(table, field):
    """H5: a log-normal of sigma = 1000 and a normal of std = 1e308 sampled inf and stored
    {"x":Infinity}; they are refused when the study file is read, naming the parameter."""
    text = STANDIN.format(function="sleepy_sum", design="monte_carlo", n=4, seed=1)
    text += f"[[parameters]]\nname = 'x'\n{table}\n"
    with pytest.raises(study.StudyFileError, match=r"parameters 'x'\.distribution: ") as error:
        study.parse_study(text, "h5.toml")
    assert field in str(error.value)


def test_the_runs_table_holds_only_json(tmp_path):
    """H5: a non-finite metric is stored as the string "inf"/"nan" (JSON; read back as the
    float); no row holds Infinity or NaN literals, which are not JSON."""
    from cablerobot.study.runs import RunRecord
    from cablerobot.study.store import Store

    path, db = _spec_store(tmp_path, n=2)
    spec = study.load_study(path)
    store = Store(db, spec)
    store.connection.execute("DELETE FROM runs")
    store.connection.commit()
    names, matrix, keys = __import__("cablerobot.study.execute", fromlist=["samples"]).samples(
        spec.canonical()
    )
    metrics = [{"y": float("inf"), "feasible": 1.0}, {"y": float("-inf"), "z": float("nan")}]
    store.add(
        RunRecord(k, i, {"x": row[0]}, "ok", m)
        for i, (k, row, m) in enumerate(zip(keys, matrix.tolist(), metrics, strict=True))
    )
    store.close()

    def strict(text):
        return json.loads(text, parse_constant=lambda c: pytest.fail(f"{c} in a row"))

    for params, metric_text in sqlite3.connect(db).execute("SELECT params, metrics FROM runs"):
        strict(params), strict(metric_text)
    frame = study.table(db)
    assert list(frame["y"]) == [float("inf"), float("-inf")]
    assert np.isnan(frame["z"].iloc[1])


def _silent_listener():
    """A loopback socket that accepts connections and never answers."""
    import socket

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    server.settimeout(0.1)  # the thread ends soon after the socket is closed
    accepted = []

    def accept():
        while server.fileno() >= 0:
            try:
                accepted.append(server.accept()[0])
            except OSError:
                continue

    threading.Thread(target=accept, daemon=True).start()
    return server, accepted


def _bounded(call, seconds=60):
    """call() in a daemon thread: (raised exception or None, finished in time)."""
    outcome = []

    def target():
        try:
            call()
            outcome.append(None)
        except BaseException as error:  # noqa: BLE001 - the test checks what came
            outcome.append(error)

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(seconds)
    return (outcome[0] if outcome else None), not thread.is_alive()


@pytest.mark.parametrize("answers", [False, True])
def test_a_scheduler_that_never_answers_fails_within_the_timeout_and_leaves_no_database(
    tmp_path, answers
):
    """H4: a port that accepts and never answers blocked `study run --scheduler` for minutes
    (Dask bounds the TCP connection, not its handshake), and a failed connection left an
    empty database. answers=True: a closed port (refused at once)."""
    from cablerobot.study.execute import execute

    path = standin(tmp_path, n=4, params=X01.format(high=0.5))
    db = str(tmp_path / "h4.db")
    if answers:  # a closed port: bound, not listening, so refused at once
        import socket

        server, accepted = socket.socket(), []
        server.bind(("127.0.0.1", 0))
    else:
        server, accepted = _silent_listener()
    port = server.getsockname()[1]
    try:
        error, ended = _bounded(
            lambda: execute(path, db, scheduler=f"tcp://127.0.0.1:{port}", connect_timeout=1.0)
        )
    finally:
        server.close()
        for connection in accepted:
            connection.close()
    assert ended, "execute did not return within 60 s"
    assert isinstance(error, RuntimeError), error
    assert f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}" in str(error)
    assert answers or accepted  # it was reached, and never answered
    assert not os.path.exists(db) and not os.path.exists(db + ".lock")
    assert sorted(os.listdir(tmp_path)) == ["s.toml"]


def test_a_second_driver_is_refused_and_a_stale_lock_is_taken_over(tmp_path, capsys):
    """H6: two drivers on one database both ran (318 executions of 160 runs), and two
    started together failed with "no such table: meta". The driver holds <db>.lock (an
    exclusive flock, with its PID): a second one is refused naming it; the lock file of a
    driver that died (its flock released by the kernel) is taken over, and said so."""
    from cablerobot.study.execute import execute
    from cablerobot.study.store import DriverLock

    path = standin(tmp_path, n=4, params=X01.format(high=0.5))
    db = str(tmp_path / "h6.db")
    with DriverLock(db) as held:
        assert f"process {os.getpid()} on " in pathlib.Path(held.path).read_text()
        with pytest.raises(
            study.StudyInUseError, match=f"in use by another study driver .process {os.getpid()} on"
        ):
            execute(path, db, workers=1)
    assert not os.path.exists(db) and not os.path.exists(db + ".lock")
    # a lock file whose process is gone (no flock held on it)
    with open(db + ".lock", "w") as stale:
        stale.write("process 999999999 on elsewhere\n")
    capsys.readouterr()
    with DriverLock(db):
        assert "process 999999999 on elsewhere" not in pathlib.Path(db + ".lock").read_text()
    err = capsys.readouterr().err
    assert "took over the lock" in err and "of process 999999999 on elsewhere" in err


@pytest.mark.system
def test_a_second_driver_process_is_refused_while_the_first_runs(tmp_path):
    """H6 with two `study run` processes: the second exits 2 at once naming the first's PID,
    and no run is executed twice (the first is then stopped with SIGINT)."""
    path = standin(tmp_path, n=2000, seed=12, params=X01.format(high=0.8))
    db = str(tmp_path / "two.db")
    log = str(tmp_path / "log")
    first = _driver(path, db, log)
    try:
        _wait_rows(db, 1, first)
        second = _driver(path, db, log)
        out, err = second.communicate(timeout=120)
        assert second.returncode == 2, err
        assert f"in use by another study driver (process {first.pid} on" in err
        assert "Traceback" not in err and err.count("\n") == 1, err
        assert first.poll() is None  # the first one still runs
        first.send_signal(signal.SIGINT)
        out, err = first.communicate(timeout=60)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    assert first.returncode == 130, err
    executed = _executed(log)
    assert len(executed) == len(set(executed)) >= 1
    assert set(_stored_x(db)) <= set(executed)
    assert not os.path.exists(db + ".lock")


LOCKER = (
    "import sqlite3, sys, time\n"
    "c = sqlite3.connect(sys.argv[1], isolation_level=None)\n"
    "c.execute('BEGIN IMMEDIATE')\n"
    "print('locked', flush=True)\n"
    "time.sleep(float(sys.argv[2]))\n"
    "c.execute('COMMIT')\n"
)


def _lock_database(db, seconds):
    locker = subprocess.Popen(
        [sys.executable, "-c", LOCKER, db, str(seconds)], stdout=subprocess.PIPE, text=True
    )
    assert locker.stdout.readline().strip() == "locked"
    return locker


@pytest.mark.system
def test_a_commit_waits_for_another_process_holding_the_database_locked(tmp_path, client, capfd):
    """H7: a database locked by another process ended the study after ~30 s with "database
    is locked", losing the runs in flight. The commit is retried with the runs kept."""
    client.wait_for_workers(2)
    path = standin(tmp_path, n=12, seed=13, params=X01.format(high=0.8))
    db = str(tmp_path / "h7.db")
    lockers = []

    def lock_in_the_middle():
        while _rows(db) < 2:
            time.sleep(0.02)
        lockers.append(_lock_database(db, 2.5))

    thread = threading.Thread(target=lock_in_the_middle, daemon=True)
    thread.start()
    frame = study.run(path, db, client=client, batch_size=1)
    thread.join(10)
    assert lockers
    lockers[0].communicate(timeout=30)
    assert lockers[0].returncode == 0
    assert (frame["status"] == "ok").all() and len(frame) == 12
    assert "is locked by another process; retrying" in capfd.readouterr().err


@pytest.mark.system
def test_a_database_locked_too_long_stops_the_study_with_the_resume_command(tmp_path, client):
    """H7: past the wait the study stops as on Ctrl-C: the runs stored are kept, the message
    counts them and gives the command that resumes; resuming then finishes the study."""
    from cablerobot.study.execute import StudyStopped, execute

    client.wait_for_workers(2)
    path = standin(tmp_path, n=10, seed=14, params=X01.format(high=0.8))
    db = str(tmp_path / "h7b.db")
    lockers = []

    def lock_in_the_middle():
        while _rows(db) < 2:
            time.sleep(0.02)
        lockers.append(_lock_database(db, 6.0))

    thread = threading.Thread(target=lock_in_the_middle, daemon=True)
    thread.start()
    with pytest.raises(StudyStopped) as stop:
        execute(path, db, client=client, batch_size=1, lock_wait=1.0)
    thread.join(10)
    assert lockers
    lockers[0].communicate(timeout=30)
    assert lockers[0].returncode == 0
    stored = _rows(db)
    assert 2 <= stored < 10
    message = str(stop.value)
    assert "stayed locked by another process for 1 s" in message
    assert (
        f"{stored} runs are stored in {db}; resume with: cablerobot study run {path} --db {db}"
        in message
    )
    assert not os.path.exists(db + ".lock")
    frame = study.run(path, db, client=client)
    assert (frame["status"] == "ok").all() and len(frame) == 10


def _cli_study(*args):
    import contextlib
    import io

    from cablerobot.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["study", *args])
    return code, out.getvalue(), err.getvalue()


def _damage(db, how):
    if how == "garbage":
        with open(db, "wb") as f:
            f.write(os.urandom(4096))
        return "not a study database (file is not a database)"
    connection = sqlite3.connect(db)
    if how == "dropped-table":
        connection.execute("DROP TABLE runs")
        message = "not a study database (no table runs)"
    elif how == "schema-999":
        connection.execute("UPDATE meta SET value = '999' WHERE key = 'schema_version'")
        message = "has schema version '999'; this cablerobot reads version 1"
    elif how == "finished-1e308":
        connection.execute("UPDATE runs SET finished = 1e308 WHERE idx = 2")
        message = "the row of run 2 (key "
    elif how == "bad-json":
        connection.execute("UPDATE runs SET metrics = '{\"y\": 0.5,' WHERE idx = 1")
        message = "the row of run 1 (key "
    connection.commit()
    connection.close()
    return message


@pytest.mark.parametrize(
    "how", ["garbage", "dropped-table", "schema-999", "finished-1e308", "bad-json"]
)
def test_a_damaged_database_gets_one_message_and_exit_code_from_every_command(tmp_path, how):
    """H8: garbage bytes were exit 2 from one command and `failed: DatabaseError` exit 1 from
    another, finished = 1e308 an OverflowError in status, a bad JSON row named no row,
    schema version 999 was read silently: one opening function, one message, exit 2."""
    path, db = _spec_store(tmp_path)
    expected = _damage(db, how)
    commands = {
        "status": ("status", db),
        "report": ("report", db, "--out", str(tmp_path / "out")),
        "run": ("run", path, "--db", db, "--quiet"),
    }
    for command, args in commands.items():
        code, out, err = _cli_study(*args)
        if how == "bad-json" and command == "status":
            assert code == 0, err  # status reads the progress columns only, not the metrics
            continue
        assert code == 2, (command, err)
        assert err.startswith(f"cablerobot study: error: study {command} fails: {db}: "), err
        assert expected in err, (command, err)
        assert err.count("\n") == 1 and "Traceback" not in err
        if how in ("finished-1e308", "bad-json"):
            assert "(key " in err
    assert not os.path.exists(tmp_path / "out" / "report.md")


@pytest.mark.parametrize("where", ["directory", "missing-folder", "device"])
def test_a_db_that_cannot_be_written_is_an_output_error(tmp_path, where):
    """H8: `--db` a directory, in a missing folder or /dev/full was `failed:` exit 1;
    docs/bad-input.md says OutputError, exit 2, before anything runs."""
    path = standin(tmp_path, n=4, params=X01.format(high=0.5))
    db = {
        "directory": str(tmp_path),
        "missing-folder": str(tmp_path / "no" / "such" / "s.db"),
        "device": "/dev/full",
    }[where]
    code, _, err = _cli_study("run", path, "--db", db, "--quiet")
    assert code == 2, err
    assert f"error: study run --db fails: cannot write '{db}'" in err
    assert not os.path.exists(tmp_path / "no")
    code, _, err = _cli_study("status", db)
    assert code == 2 and f"error: study status fails: {db}: " in err, err


def test_report_out_that_cannot_be_written_is_an_output_error(tmp_path):
    _, db = _spec_store(tmp_path)
    (tmp_path / "file").write_text("x")
    out = str(tmp_path / "file" / "report")
    code, _, err = _cli_study("report", db, "--out", out)
    assert code == 2, err
    assert f"error: study report --out fails: cannot write '{out}'" in err


@pytest.mark.system
def test_a_wal_database_on_read_only_storage_is_read(tmp_path):
    """H8: a valid WAL database on read-only storage (SQLite cannot create its -shm file)
    was "not a study database"; it is opened read-only and immutable. The storage is made
    read-only by a bind mount in a user namespace (skipped where that is not allowed)."""
    import shutil

    path, db = _spec_store(tmp_path / "ro" if (tmp_path / "ro").mkdir() is None else tmp_path)
    connection = sqlite3.connect(db)
    assert connection.execute("PRAGMA journal_mode").fetchone() == ("wal",)
    connection.close()
    assert not os.path.exists(db + "-shm")
    unshare = shutil.which("unshare")
    if unshare is None:
        pytest.skip("no unshare")
    folder = os.path.dirname(db)
    script = (
        f"mount --bind -o ro {folder} {folder} && touch {folder}/x 2>/dev/null && exit 9; "
        f"exec {sys.executable} -m cablerobot study status {db}"
    )
    probe = subprocess.run(
        [unshare, "-rm", "sh", "-c", f"mount --bind -o ro {folder} {folder}"], capture_output=True
    )
    if probe.returncode != 0:
        pytest.skip(f"no read-only bind mount here ({probe.stderr.decode().strip()})")
    result = subprocess.run(
        [unshare, "-rm", "sh", "-c", script], capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert "runs: 4 of 4 finished (4 ok, 0 failed)" in result.stdout


def test_a_run_whose_torque_limit_reaches_zero_counts_those_samples(tmp_path):
    """H9: where a motor's torque limit is zero (a motor above its free speed) |tau| / limit
    was inf; those samples are counted and left out of peak_torque_ratio, which is checked
    against the recorded torques and margins of the same run."""
    text = BASE + (
        "[[parameters]]\nname = 'motors.free_speed'\ndistribution = 'uniform'\n"
        "low = 0.001\nhigh = 0.002\n[outputs]\ntime_series = true\n"
    )
    spec = study.load_study(write(tmp_path, "s.toml", text))
    inputs = spec.run_inputs()
    output = closed_loop(inputs, {"motors.free_speed": 0.0015})
    from cablerobot.study.perturb import plant_robot

    nominal = nominal_robot(inputs["robot_toml"], inputs["robot_name"])
    plant = plant_robot(nominal, {"motors.free_speed": 0.0015}, inputs["hows"])
    path = cr.paper_path(duration=2.0)
    result = cr.simulate(
        plant,
        path,
        "sdre",
        payload=0.0,
        model_payload=0.25,
        duration=0.05,
        model_robot=nominal,
        output_dt=0.005,
    )
    torques = np.abs(np.asarray(result.torques))
    limits = torques + np.asarray(result.torque_margin)
    zero = limits <= 0
    assert zero.any() and not zero.all()  # the case: some limits reach zero, not all
    assert output.metrics["zero_torque_limit_samples"] == np.count_nonzero(zero.any(axis=1))
    expected = max(
        t / lim for t, lim in zip(torques.ravel(), limits.ravel(), strict=True) if lim > 0
    )
    assert output.metrics["peak_torque_ratio"] == pytest.approx(expected, rel=1e-12)
    assert np.isfinite(output.metrics["peak_torque_ratio"])


def test_the_report_of_infinite_metric_values_counts_them_without_warnings(tmp_path):
    """H9: `study report` printed a numpy RuntimeWarning and inf/nan percentiles for
    peak_torque_ratio (runs stored inf where a limit reached zero). The statistics are over
    the finite values; the runs with an infinite value are counted; the runs in which a limit
    reached zero are named."""
    import warnings

    from cablerobot.study.store import Store

    path, db = _spec_store(tmp_path, n=6)
    spec = study.load_study(path)
    store = Store(db, spec)
    store.connection.execute(
        "UPDATE runs SET metrics = json_set(metrics, '$.peak_torque_ratio', "
        "CASE WHEN idx < 2 THEN 'inf' ELSE 0.5 + idx / 10.0 END, "
        "'$.zero_torque_limit_samples', CASE WHEN idx < 2 THEN 3 ELSE 0 END)"
    )
    store.connection.commit()
    store.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        report = study.write_report(db, str(tmp_path / "r"))
    [ratio] = [m for m in report.analysis.metrics if m.name == "peak_torque_ratio"]
    finite = [0.5 + i / 10 for i in range(2, 6)]
    assert (ratio.count, ratio.nonfinite) == (4, 2)
    assert ratio.maximum == pytest.approx(max(finite)) and ratio.mean == pytest.approx(
        np.mean(finite)
    )
    assert ratio.percentile(50.0) == pytest.approx(np.percentile(finite, 50))
    assert report.analysis.zero_limit_runs == (0, 1)
    assert "peak_torque_ratio: 2 successful runs have an infinite value" in report.markdown
    assert (
        "2 runs reached a torque limit of zero" in report.markdown
        and "runs 0, 1." in report.markdown
    )
    assert (
        "nan" not in report.markdown.split("## ")[0].split("| peak_torque_ratio")[1].split("\n")[0]
    )


def test_a_study_file_is_read_as_the_robot_file_is(tmp_path):
    # issue 22, H14 for study files: a FIFO blocked open() and /dev/zero read until memory ran
    # out; the robot file's reader takes only a regular file of bounded size.
    from cablerobot.study.spec import StudyFileError, load_study

    fifo = tmp_path / "study.toml"
    os.mkfifo(fifo)
    for path, reason in ((str(fifo), "not a regular file"), ("/dev/zero", "not a regular file")):
        with pytest.raises(StudyFileError, match=f"cannot read the study file \\({reason}\\)"):
            load_study(path)
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (2 << 20))
    with pytest.raises(StudyFileError, match="more than the limit of"):
        load_study(str(big))
