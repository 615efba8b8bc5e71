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
