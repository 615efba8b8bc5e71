"""Uncertainty studies (cablerobot.study): the plant/model split, perturbations, study files,
statistics, and execution on a real Dask LocalCluster of worker processes."""

from __future__ import annotations

import json
import os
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
