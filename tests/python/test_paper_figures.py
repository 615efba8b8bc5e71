"""The figure functions: labelled axes with units, the limits drawn, PNGs that are not blank.

Synthetic runs (arrays with the attributes of a SimulationResult) are enough here: the
figures of the real studies are produced and checked in test_paper_studies.py.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
from cablerobot.paper import figures  # noqa: E402
from matplotlib.image import imread  # noqa: E402


def _run(n_coords=12, n_cables=12, offset=6, scale=1.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 20.0, 401)
    theta = 2 * np.pi * t / 20
    Xd = np.zeros((len(t), n_coords))
    Xd[:, offset] = 0.05 * np.cos(theta)
    Xd[:, offset + 1] = 0.05 * np.sin(theta)
    Xd[:, offset + 2] = -0.45
    X = Xd + 2e-4 * scale * np.sin(3 * t)[:, None]
    tau = 0.1 + 0.05 * np.sin(t[:, None] + np.arange(n_cables)) * scale
    env = 0.3 * (1 - 0.05 * np.abs(np.cos(t))[:, None])
    return SimpleNamespace(
        t=t,
        X=X,
        X_desired=Xd,
        torques=tau,
        torque_margin=env - np.abs(tau),
        position_error=np.linalg.norm((X - Xd)[:, offset : offset + 3], axis=1)
        + 1e-6 * rng.random(len(t)),
    )


def _limit_lines(ax):
    return [
        ln
        for ln in ax.get_lines()
        if ln.get_linestyle() == "--" and matplotlib.colors.same_color(ln.get_color(), "crimson")
    ]


def _check_png(fig, path):
    figures.save_figure(fig, path)
    img = imread(str(path))
    assert img.shape[0] > 300 and img.shape[1] > 400
    # not blank: many distinct colours, not only white
    assert img[..., :3].std() > 0.05
    return img


def _assert_units(ax):
    assert "[" in ax.get_xlabel() and "]" in ax.get_xlabel(), ax.get_xlabel()
    assert "[" in ax.get_ylabel() and "]" in ax.get_ylabel(), ax.get_ylabel()


def test_tracking_figure(tmp_path):
    runs = {
        "single stage": {"open loop": _run(6, 6, 0, 5.0), "SDRE": _run(6, 6, 0)},
        "dual stage": {"LQR": _run(scale=2.0), "SDRE": _run()},
    }
    fig = figures.plot_tracking(runs, {"single stage": 0, "dual stage": 6}, 1e-3, title="t")
    axes = fig.get_axes()
    assert len(axes) == 4
    for ax in axes:
        _assert_units(ax)
    err_axes = [ax for ax in axes if ax.get_yscale() == "log"]
    assert len(err_axes) == 2
    for ax in err_axes:
        (lim,) = _limit_lines(ax)
        assert np.allclose(lim.get_ydata(), 1.0)  # e_w = 1 mm
    _check_png(fig, tmp_path / "tracking.png")


def test_torque_and_saturation_figures(tmp_path):
    runs = {"dual": _run(), "single": _run(6, 6, 0)}
    fig = figures.plot_torques(runs, title="torques")
    for ax, res in zip(fig.get_axes(), runs.values(), strict=False):
        _assert_units(ax)
        (env,) = _limit_lines(ax)  # torques are all positive here: no -envelope
        assert np.allclose(env.get_ydata(), (res.torque_margin + np.abs(res.torques)).min(axis=1))
        assert ax.get_ylim()[0] == 0.0
    neg = _run(6, 6, 0)
    neg.torques = neg.torques - 0.2
    neg.torque_margin = 0.3 - np.abs(neg.torques)
    fig2 = figures.plot_torques({"neg": neg})
    assert len(_limit_lines(fig2.get_axes()[0])) == 2  # +- envelope
    _check_png(fig, tmp_path / "torques.png")
    fig = figures.plot_torque_saturation(runs, title="saturation")
    for ax, res in zip(fig.get_axes(), runs.values(), strict=False):
        _assert_units(ax)
        (line,) = _limit_lines(ax)
        assert np.allclose(line.get_ydata(), 1.0)
        use = [ln.get_ydata() for ln in ax.get_lines() if ln not in _limit_lines(ax)]
        expected = np.abs(res.torques) / (res.torque_margin + np.abs(res.torques))
        assert np.allclose(np.array(use).T, expected)
        assert any("binding" in t.get_text() for t in ax.get_legend().get_texts())
    _check_png(fig, tmp_path / "saturation.png")


def test_error_figure_band_and_values(tmp_path):
    a, b = _run(), _run(scale=30.0, seed=1)
    fig = figures.plot_xy_errors({"a": a, "b": b}, {"a": 6, "b": 6}, 1e-3, symlog=True)
    ax_x, ax_y = fig.get_axes()
    for ax in (ax_x, ax_y):
        _assert_units(ax)
        ys = sorted(float(ln.get_ydata()[0]) for ln in _limit_lines(ax))
        assert ys == pytest.approx([-1.0, 1.0])
        assert ax.get_yscale() == "symlog"
    curve = ax_x.get_lines()[0].get_ydata()
    assert np.allclose(curve, (a.X[:, 6] - a.X_desired[:, 6]) * 1e3)
    _check_png(fig, tmp_path / "errors.png")


def test_rotation_and_scan_figures(tmp_path):
    fixed, varying = _run(), _run(scale=1.5)
    varying.X[:, 9] = 0.03 * np.sin(np.pi * varying.t / 2)
    lengths = 0.6 + 0.01 * np.sin(fixed.t)[:, None] * np.ones((1, 12))
    fig = figures.plot_rotation_effect(
        fixed, varying, lengths, lengths * 1.01, 6, list(range(6, 12)), [f"c{i}" for i in range(12)]
    )
    assert len(fig.get_axes()) == 8  # 6 panels + 2 twin angle axes
    for ax in fig.get_axes():
        assert "[" in ax.get_ylabel()
    _check_png(fig, tmp_path / "rotation.png")
    cap = np.array([[1.0, 2.0], [3.0, np.nan]])
    fig = figures.plot_middle_path_scan([0.0, 1.0], [-0.2, -0.3], cap, (0.0, -0.3))
    ax = fig.get_axes()[0]
    _assert_units(ax)
    star = [ln for ln in ax.get_lines() if ln.get_marker() == "*"]
    assert star and star[0].get_ydata()[0] == 3.0
    _check_png(fig, tmp_path / "scan.png")
