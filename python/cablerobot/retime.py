"""Time-optimal retiming of a geometric path by reachability analysis (docs/retime.md).

A geometric path ``X(s)``, ``s`` in ``[0, S]`` (any trajectory description read with its time
as the path parameter, e.g. :func:`circle_path`), is traversed as fast as the motors'
torque-speed envelopes and the tension bounds allow for a given payload. Along the path, with
``u = s''``, ``x = s'^2`` and ``v = s' = sqrt(x)``, ``X' = X'(s) v``, ``X'' = X'(s) u +
X''(s) x``, and the model's inverse dynamics (the one definition, ``Robot.inverse_dynamics``)
gives torques and tensions of the form ``a u + b x + d v + c`` (``b`` from the Coriolis terms
and ``L'``, ``d`` from the motors' viscous friction), the envelope ``E0 - E1 v`` (``E1 =
tau_s |beta'/s'| / omega_0``). Every constraint is a row ``A u + B x + G sqrt(x) + C <= 0``:
linear in ``u``, and in ``x`` through ``x`` and ``sqrt(x)``. The speed term is kept exactly:
the admissible ``u`` at a given ``x`` is an interval computed from the rows, and the sets of
``x`` (TOPP-RA's controllable sets) are found by evaluating that interval on candidates and
bisecting their ends, keeping the verified side.

The backward pass computes the controllable sets ``K_i`` (the speeds from which the end speed
can still be reached), the forward pass takes the largest admissible ``u`` that stays in
``K_{i+1}`` (TOPP-RA: H. Pham, Q.-C. Pham, IEEE T-RO 34(3), 2018). Between grid points ``u``
is constant (``x`` linear in ``s``): the trajectory handed out is exactly that
(:class:`RetimedTrajectory`, C++ ``RetimedTrajectory``), and it is checked on a grid ten
times denser than the solve's with the model's inverse dynamics (:class:`DenseCheck`); where
an interval breaks a limit by more than :data:`CHECK_TOLERANCE`, the speeds allowed at its
ends are lowered and the passes run again, until the check is clean. The coefficients and
the passes are C++ (``cablerobot/trajectory/retiming.hpp``).
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field, replace
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from cablerobot import _core
from cablerobot.constraints import check_constraints
from cablerobot.simulation import simulate
from cablerobot.trajectories import PAPER_PATH_DEFAULTS, PaperPath, Trajectory, _core_robot

__all__ = [
    "CHECK_TOLERANCE",
    "CirclePath",
    "circle_path",
    "RetimeSettings",
    "RetimedTrajectory",
    "DenseCheck",
    "Infeasibility",
    "Retiming",
    "retime",
    "check_retiming",
    "check_trajectory",
    "PayloadTimeFront",
    "payload_time_front",
    "path_rows",
]


#: The relative excess (of the stall torque, of the stall tension tau_s / r, of an s' or s''
#: limit) the dense re-check accepts; retime lowers the speeds where it finds more.
CHECK_TOLERANCE = 2e-3


# --------------------------------------------------------------------------------------
# Geometric paths and the handed-out trajectory
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CirclePath(PaperPath):
    """The paper's circle as a geometric path: ``theta = 2 pi s / duration`` (constant speed,
    ``X'(s)`` never zero), the middle platform as in :func:`cablerobot.paper_path`. Read as
    ``X(s)`` with ``s`` in ``[0, duration]``; see :func:`circle_path`."""

    def to_core(self, robot: Any) -> Any:
        if robot is None:
            raise ValueError("circle_path fails: evaluating the path needs the robot")
        middle_trajectory = None
        middle = self.middle
        if not isinstance(middle, str):
            middle_trajectory = middle.to_core()
            middle = "user"
        return _core._paper_path(
            _core_robot(robot),
            self.rotation,
            middle,
            np.array(self.middle_offset),
            self.middle_scale,
            self.duration,
            self.radius,
            np.array(self.center),
            middle_trajectory,
            uniform=True,
        )


def circle_path(
    middle: Any = PAPER_PATH_DEFAULTS["middle"],
    middle_offset: Tuple[float, float, float] = PAPER_PATH_DEFAULTS["middle_offset"],
    middle_scale: float = PAPER_PATH_DEFAULTS["middle_scale"],
    radius: float = PAPER_PATH_DEFAULTS["radius"],
    center: Tuple[float, float, float] = PAPER_PATH_DEFAULTS["center"],
    length: float = 1.0,
) -> CirclePath:
    """The paper's circle (one turn) as a geometric path ``X(s)``, ``s`` in ``[0, length]``.

    The same points as :func:`cablerobot.paper_path` without rotation (``middle`` ``"fixed"``,
    ``"follow"`` or a SampledTrajectory of B, given in the path parameter), parameterised
    uniformly.
    """
    return CirclePath(
        rotation=False,
        middle=middle,
        middle_offset=middle_offset,
        middle_scale=middle_scale,
        duration=length,
        radius=radius,
        center=center,
    )


def _path_length(path: Any, robot: Any) -> float:
    return float(path.to_core(robot).duration)


def _grid_times(s: np.ndarray, speed: np.ndarray) -> np.ndarray:
    ds = np.diff(s)
    return np.concatenate(([0.0], np.cumsum(2.0 * ds / (speed[:-1] + speed[1:]))))


@dataclass(frozen=True, eq=False)
class RetimedTrajectory(Trajectory):
    """``X(s(t))``: the geometric `path` with the speeds `speed` (``s'``) on the grid `s`,
    ``s''`` constant between grid points (C++ ``RetimedTrajectory``). A trajectory
    description like :func:`cablerobot.paper_path`: ``cablerobot.simulate`` runs it."""

    path: Any
    s: np.ndarray
    speed: np.ndarray

    def __post_init__(self) -> None:
        s = np.array(self.s, dtype=float)
        v = np.array(self.speed, dtype=float)
        s.setflags(write=False)
        v.setflags(write=False)
        object.__setattr__(self, "s", s)
        object.__setattr__(self, "speed", v)

    @property
    def times(self) -> np.ndarray:
        """The grid times t_i [s]."""
        return _grid_times(self.s, self.speed)

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    def to_core(self, robot: Any) -> Any:
        return _core._retimed_trajectory(self.path.to_core(robot), self.s, self.speed)

    def parameter(self, t: Any, robot: Any) -> np.ndarray:
        """``(len(t), 3)``: s, s', s'' at the times `t` (from the C++ trajectory)."""
        return np.asarray(
            _core._retimed_times(
                self.path.to_core(robot), self.s, self.speed, np.atleast_1d(np.asarray(t, float))
            )[1]
        )


# --------------------------------------------------------------------------------------
# Settings and results
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RetimeSettings:
    """Settings of :func:`retime`.

    Attributes
    ----------
    grid_points
        Number of grid intervals N (N + 1 points, uniform in s).
    start_speed, end_speed
        ``s'`` at the ends [1/s] (0: from rest to rest).
    max_speed
        Limit on ``s'`` [1/s] (None: none).
    max_acceleration
        Limit on ``|s''|`` [1/s^2] (None: none).
    envelope
        ``"speed"`` (the torque-speed envelope, ``Robot.torque_limits``) or ``"stall"``
        (``|tau| <= tau_s``, the speed term dropped: what a TOPP-RA torque constraint
        expresses).
    torque_margin
        Fraction of the envelope kept in reserve (for a controller's feedback),
        ``0 <= margin < 1``; the retiming keeps ``|tau| <= (1 - margin) env``.
    tension
        Keep ``T_min <= T <= T_max`` (the robot's ``tension_bounds``).
    check_factor
        The dense re-check's sub-intervals per grid interval (10).
    candidates
        Candidate speeds per grid point of the set computation.
    end_tolerance
        Both passes also require the next point's rows at the end of each interval (its
        ``s''`` and the ``s'`` it reaches) to hold within this (relative, as
        :class:`DenseCheck`; default 0: exactly); ``inf`` gives TOPP-RA's collocation.
    """

    grid_points: int = 1000
    start_speed: float = 0.0
    end_speed: float = 0.0
    max_speed: Optional[float] = None
    max_acceleration: Optional[float] = None
    envelope: str = "speed"
    torque_margin: float = 0.0
    tension: bool = True
    check_factor: int = 10
    candidates: int = 48
    end_tolerance: float = 0.0

    def __post_init__(self) -> None:
        def bad(name: str, expected: str) -> None:
            raise ValueError(
                f"RetimeSettings fails: {name} must be {expected}, got {getattr(self, name)!r}"
            )

        if not isinstance(self.grid_points, (int, np.integer)) or self.grid_points < 2:
            bad("grid_points", "an integer >= 2")
        for name in ("start_speed", "end_speed"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not np.isfinite(value) or value < 0:
                bad(name, "a finite number >= 0")
        for name in ("max_speed", "max_acceleration"):
            value = getattr(self, name)
            if value is not None and (
                not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0
            ):
                bad(name, "None or a finite number > 0")
        if self.envelope not in ("speed", "stall"):
            bad("envelope", "'speed' or 'stall'")
        m = self.torque_margin
        if not isinstance(m, (int, float)) or not (0.0 <= m < 1.0):
            bad("torque_margin", "a number in [0, 1)")
        if not isinstance(self.check_factor, (int, np.integer)) or self.check_factor < 1:
            bad("check_factor", "an integer >= 1")
        if not isinstance(self.candidates, (int, np.integer)) or self.candidates < 8:
            bad("candidates", "an integer >= 8")
        e = self.end_tolerance
        if isinstance(e, bool) or not isinstance(e, (int, float)) or not e >= 0.0:
            bad("end_tolerance", "a number >= 0 (inf: collocation)")


@dataclass(frozen=True)
class Infeasibility:
    """Why no parameterisation exists: the first grid point where no speed is admissible
    (``reason = "no_admissible_speed"``), or, when every point admits some speed, the first
    where the end speed cannot be reached any more (``"not_controllable"``) or the start speed
    is too high (``"start_speed"``); and the constraint that empties the set there."""

    reason: str
    index: int
    s: float
    constraint: str
    constraint_index: int
    side: int
    against: str
    message: str


@dataclass(frozen=True)
class DenseCheck:
    """The re-check of the handed-out trajectory at ``check_factor`` sub-intervals per grid
    interval (uniform in time) and at each interval's end (its left limit: ``factor + 1``
    samples per interval), with the model's inverse dynamics at the payload.

    Excesses are relative: torque ``(|tau| - (1 - margin) env) / tau_s``, tension ``(T_min -
    T) / (tau_s / r)`` and ``(T - T_max) / (tau_s / r)``, speed ``s' / max - 1``,
    acceleration ``|s''| / max - 1``; ``<= 0`` means kept. ``worst`` names the largest.
    """

    samples: int
    factor: int
    torque_excess: float
    tension_excess: float
    speed_excess: float
    acceleration_excess: float
    worst_constraint: str
    worst_index: int
    worst_time: float
    tolerance: float

    @property
    def worst_excess(self) -> float:
        return max(
            self.torque_excess, self.tension_excess, self.speed_excess, self.acceleration_excess
        )

    @property
    def passed(self) -> bool:
        return self.worst_excess <= self.tolerance


@dataclass(frozen=True)
class Retiming:
    """Result of :func:`retime`.

    feasible, payload, settings; per grid point (N + 1): ``s``, ``speed`` (s'),
    ``acceleration`` (s'' of the interval that starts there; the last repeats), ``times``,
    the controllable sets ``controllable_lo/hi`` (bounds of s'^2), and the binding constraint
    at ``(s''_i, s'_i)``: ``binding`` (``"torque"``, ``"tension"``, ``"speed"``,
    ``"acceleration"``), ``binding_index`` (motor or cable), ``binding_side`` (+1 upper /
    -1 lower limit), ``binding_slack`` (relative, as :class:`DenseCheck`). ``trajectory``: the
    :class:`RetimedTrajectory` handed out (None when infeasible); ``check``: its dense
    re-check; ``infeasibility`` when infeasible. ``solve_seconds``: wall time of the passes,
    ``model_seconds`` of the rows, ``check_seconds`` of the re-checks, ``check_rounds``: how
    often the re-check lowered speeds and the passes ran again.
    """

    feasible: bool
    payload: float
    settings: RetimeSettings
    s: np.ndarray
    speed: np.ndarray
    acceleration: np.ndarray
    times: np.ndarray
    controllable_lo: np.ndarray
    controllable_hi: np.ndarray
    binding: List[str]
    binding_index: np.ndarray
    binding_side: np.ndarray
    binding_slack: np.ndarray
    cable_names: List[str]
    trajectory: Optional[RetimedTrajectory] = None
    check: Optional[DenseCheck] = None
    infeasibility: Optional[Infeasibility] = None
    solve_seconds: float = 0.0
    model_seconds: float = 0.0
    check_seconds: float = 0.0
    check_rounds: int = 0

    @property
    def duration(self) -> float:
        """Traversal time [s] (inf when infeasible)."""
        return float(self.times[-1]) if self.feasible else float("inf")

    def binding_summary(self) -> List[Tuple[str, float, float]]:
        """Runs of one binding constraint along the path: (label, s from, s to)."""
        out: List[Tuple[str, float, float]] = []
        for i, label in enumerate(self.labels()):
            if out and out[-1][0] == label:
                out[-1] = (label, out[-1][1], float(self.s[i]))
            else:
                out.append((label, float(self.s[i]), float(self.s[i])))
        return out

    def labels(self) -> List[str]:
        """The binding constraint of every grid point as text ("torque c3 +")."""
        out = []
        for kind, j, side in zip(self.binding, self.binding_index, self.binding_side, strict=True):
            name = self.cable_names[j] if kind in ("torque", "tension") and j >= 0 else ""
            out.append(f"{kind} {name} {'+' if side > 0 else '-'}".replace("  ", " ").strip())
        return out

    def describe(self) -> str:
        if not self.feasible:
            assert self.infeasibility is not None
            return f"infeasible at {self.payload:g} kg: {self.infeasibility.message}"
        text = (
            f"{self.payload:g} kg: traversal {self.duration:.4f} s on {len(self.s) - 1} grid "
            f"intervals; binding: "
            + ", ".join(f"{lab} (s {a:.3g}-{b:.3g})" for lab, a, b in self.binding_summary()[:6])
        )
        if self.check is not None:
            text += (
                f"; dense re-check ({self.check.samples} samples): worst excess "
                f"{self.check.worst_excess:.3g} ({self.check.worst_constraint}), "
                f"{'passed' if self.check.passed else 'FAILED'} at tolerance "
                f"{self.check.tolerance:g}"
            )
        return text


# --------------------------------------------------------------------------------------
# The constraint rows along the path
# --------------------------------------------------------------------------------------
@dataclass
class _Rows:
    A: np.ndarray  # (P, R)
    B: np.ndarray
    G: np.ndarray
    C: np.ndarray
    scale: np.ndarray  # (P, R) normalisation of the slack
    kind: List[str]  # (R,)
    index: np.ndarray  # (R,)
    side: np.ndarray  # (R,)


def path_rows(
    robot: Any, path: Any, payload: float, s: np.ndarray, settings: RetimeSettings
) -> _Rows:
    """The constraint rows ``A u + B x + G sqrt(x) + C <= 0`` at the path points `s`.

    Torques and tensions come from the model's inverse dynamics at four (s'', s') pairs per
    point (exact: they are affine in s'' and quadratic in s'); a fifth pair checks it (a
    tension distribution that is not affine, e.g. a bounded QP of a redundant robot with an
    active bound, raises ValueError).
    """
    core = _core_robot(robot)
    m = int(core.num_cables)
    P = len(s)
    motors = core.motors
    tau_s = np.array([mo.stall_torque for mo in motors])
    radius = np.array([mo.drum_radius for mo in motors])
    E0 = np.asarray(core.torque_limits(np.zeros(m)))
    lower, upper = (np.asarray(b, dtype=float) for b in _core.tension_bounds(core))
    keep = 1.0 - settings.torque_margin
    co = _core._retime_coefficients(core, path.to_core(robot), np.asarray(s, float), payload)
    coef_tau = np.asarray(co["tau"])
    coef_T = np.asarray(co["T"])
    E1 = np.array(co["envelope_slope"])
    bad = np.flatnonzero(np.asarray(co["form_error"]) > 1e-7)
    if bad.size:
        raise ValueError(
            f"retime fails: the torques and tensions along the path are not affine in s'' and "
            f"quadratic in s' at s = {s[int(bad[0])]:.6g} (a tension distribution with an "
            "active bound, e.g. the QP of a redundant robot): retime needs as many cables as "
            "coordinates or an unbounded distribution"
        )
    if settings.envelope == "stall":
        E1[:] = 0.0
    e0 = keep * E0[None, :] * np.ones((P, 1))
    e1 = keep * E1
    a, b, d, c = coef_tau
    aT, bT, dT, cT = coef_T
    blocks_A = [a, -a]
    blocks_B = [b, -b]
    blocks_G = [d + e1, -d + e1]
    blocks_C = [c - e0, -c - e0]
    tau_scale = np.ones((P, 1)) * tau_s[None, :]
    scales = [tau_scale, tau_scale]
    kind = ["torque"] * (2 * m)
    index = list(range(m)) * 2
    side = [1] * m + [-1] * m
    if settings.tension:
        t_scale = np.ones((P, 1)) * (tau_s / radius)[None, :]
        blocks_A.append(-aT)
        blocks_B.append(-bT)
        blocks_G.append(-dT)
        blocks_C.append(lower[None, :] - cT)
        scales.append(t_scale)
        kind += ["tension"] * m
        index += list(range(m))
        side += [-1] * m
        finite = np.isfinite(upper)
        if finite.any():
            blocks_A.append(aT[:, finite])
            blocks_B.append(bT[:, finite])
            blocks_G.append(dT[:, finite])
            blocks_C.append(cT[:, finite] - upper[None, finite])
            scales.append(t_scale[:, finite])
            kind += ["tension"] * int(finite.sum())
            index += [int(j) for j in np.flatnonzero(finite)]
            side += [1] * int(finite.sum())
    ones = np.ones((P, 1))
    zeros = np.zeros((P, 1))
    if settings.max_speed is not None:
        vmax = float(settings.max_speed)
        blocks_A.append(zeros)
        blocks_B.append(ones)
        blocks_G.append(zeros)
        blocks_C.append(-(vmax**2) * ones)
        scales.append(vmax**2 * ones)
        kind.append("speed")
        index.append(-1)
        side.append(1)
    if settings.max_acceleration is not None:
        amax = float(settings.max_acceleration)
        for sign in (1.0, -1.0):
            blocks_A.append(sign * ones)
            blocks_B.append(zeros)
            blocks_G.append(zeros)
            blocks_C.append(-amax * ones)
            scales.append(amax * ones)
            kind.append("acceleration")
            index.append(-1)
            side.append(int(sign))
    return _Rows(
        A=np.hstack(blocks_A),
        B=np.hstack(blocks_B),
        G=np.hstack(blocks_G),
        C=np.hstack(blocks_C),
        scale=np.hstack(scales),
        kind=kind,
        index=np.array(index, dtype=int),
        side=np.array(side, dtype=int),
    )


# --------------------------------------------------------------------------------------
# The sets
# --------------------------------------------------------------------------------------
_BIG = 1e300


class _Point:
    """The rows of one grid point, split by the sign of their u coefficient."""

    def __init__(self, rows: _Rows, i: int) -> None:
        A = rows.A[i]
        tiny = 1e-13 * max(1.0, float(np.max(np.abs(A))))
        self.up = np.flatnonzero(A > tiny)
        self.lo = np.flatnonzero(A < -tiny)
        self.flat = np.flatnonzero(np.abs(A) <= tiny)
        self.A, self.B, self.G, self.C = A, rows.B[i], rows.G[i], rows.C[i]
        self.scale = rows.scale[i]
        # the rows of each kind divided by -A once (u <= or >= B' x + G' sqrt(x) + C')
        self._up = self._divided(self.up)
        self._lo = self._divided(self.lo)

    def _divided(self, idx: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        a = -self.A[idx][:, None]
        return self.B[idx, None] / a, self.G[idx, None] / a, self.C[idx, None] / a

    def bounds(self, x: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """umin(x), umax(x) and whether the rows without u hold, for an array of x."""
        v = np.sqrt(x)
        if self.up.size:
            b, g, c = self._up
            umax = np.min(b * x + g * v + c, axis=0)
        else:
            umax = np.full(x.shape, _BIG)
        if self.lo.size:
            b, g, c = self._lo
            umin = np.max(b * x + g * v + c, axis=0)
        else:
            umin = np.full(x.shape, -_BIG)
        if self.flat.size:
            f = self.flat
            rest = self.B[f, None] * x + self.G[f, None] * v + self.C[f, None]
            flat_ok = np.all(rest <= 1e-12 * self.scale[f, None], axis=0)
        else:
            flat_ok = np.ones(x.shape, dtype=bool)
        return umin, umax, flat_ok

    def slack(self, u: float, x: float) -> np.ndarray:
        """-(row value) / scale at (u, x): >= 0 kept."""
        value = self.A * u + self.B * x + self.G * np.sqrt(x) + self.C
        return np.asarray(-value / self.scale)


def _name(rows: _Rows, r: int, names: Sequence[str]) -> str:
    kind = rows.kind[r]
    j = int(rows.index[r])
    side = int(rows.side[r])
    if kind == "torque":
        return f"torque of motor {names[j]} ({'+' if side > 0 else '-'}env)"
    if kind == "tension":
        return f"tension of cable {names[j]} ({'T_max' if side > 0 else 'T_min'})"
    return f"{kind} limit ({'+' if side > 0 else '-'})"


def _conflict(pt: _Point, rows: _Rows, x: float) -> Tuple[int, int]:
    """The rows that set umax and umin at x (the pair that empties the set), or a row
    without u broken at x (returned twice)."""
    xv = np.array([x])
    v = np.sqrt(xv)
    rest = pt.B * xv[0] + pt.G * v[0] + pt.C
    if pt.flat.size:
        bad = pt.flat[rest[pt.flat] > 1e-12 * pt.scale[pt.flat]]
        if bad.size:
            r = int(bad[np.argmax(rest[bad] / pt.scale[bad])])
            return r, r
    r_up = int(pt.up[np.argmin(-rest[pt.up] / pt.A[pt.up])]) if pt.up.size else -1
    r_lo = int(pt.lo[np.argmax(-rest[pt.lo] / pt.A[pt.lo])]) if pt.lo.size else -1
    return r_up, r_lo


# --------------------------------------------------------------------------------------
# retime
# --------------------------------------------------------------------------------------
def _empty_result(
    payload: float, settings: RetimeSettings, s: np.ndarray, names: List[str], infeas: Any
) -> Retiming:
    n = len(s)
    nan = np.full(n, np.nan)
    return Retiming(
        feasible=False,
        payload=payload,
        settings=settings,
        s=s,
        speed=nan,
        acceleration=nan,
        times=np.full(n, np.inf),
        controllable_lo=nan,
        controllable_hi=nan,
        binding=[""] * n,
        binding_index=np.full(n, -1),
        binding_side=np.zeros(n, dtype=int),
        binding_slack=nan,
        cable_names=names,
        infeasibility=infeas,
    )


def retime(
    robot: Any,
    path: Any,
    payload: float = 0.0,
    settings: Optional[RetimeSettings] = None,
    check: bool = True,
    check_tolerance: float = CHECK_TOLERANCE,
) -> Retiming:
    """The time-optimal parameterisation of `path` for `payload` (see the module doc).

    Parameters
    ----------
    robot : Robot
    path : trajectory description read as ``X(s)`` (e.g. :func:`circle_path`)
    payload : float [kg]
    settings : RetimeSettings
    check : re-check the handed-out trajectory on the dense grid (:func:`check_trajectory`)
        and, where an interval breaks a limit by more than `check_tolerance`, lower the
        speeds allowed at its two grid points (by twice the excess, at least 1 %, doubled
        each time the same interval fails again) and solve again (at most 40 rounds, ``Retiming.check_rounds``); ``check`` is the re-check of
        the trajectory handed out.
    check_tolerance : the relative excess the dense re-check accepts (``DenseCheck.passed``).

    Returns
    -------
    Retiming
        ``feasible = False`` with ``infeasibility`` when no parameterisation exists (a finding,
        not an exception).
    """
    settings = settings or RetimeSettings()
    if isinstance(payload, bool) or not isinstance(payload, (int, float)) or not payload >= 0:
        raise ValueError(f"retime fails: payload must be a number >= 0 kg, got {payload!r}")
    if not isinstance(path, Trajectory):
        raise ValueError(
            "retime fails: path must be a trajectory description read as X(s) "
            f"(e.g. cablerobot.retime.circle_path()), got {type(path).__name__}"
        )
    core = _core_robot(robot)
    names = [str(n) for n in core.cable_names]
    S = _path_length(path, robot)
    N = int(settings.grid_points)
    s = np.linspace(0.0, S, N + 1)
    delta = S / N
    t0 = _time.perf_counter()
    rows = path_rows(robot, path, float(payload), s, settings)
    t1 = _time.perf_counter()
    x_end = float(settings.end_speed) ** 2
    x_start = float(settings.start_speed) ** 2
    caps = np.asarray(_core._retime_speed_caps(rows.A, rows.B, rows.G, rows.C, rows.scale))
    if not np.all(np.isfinite(caps)):
        i = int(np.flatnonzero(~np.isfinite(caps))[0])
        raise ValueError(
            f"retime fails: no constraint bounds the speed at s = {s[i]:.6g}; give max_speed"
        )

    def passes(ceiling: np.ndarray) -> Dict[str, Any]:
        out: Dict[str, Any] = _core._retime_passes(
            rows.A,
            rows.B,
            rows.G,
            rows.C,
            rows.scale,
            ceiling,
            delta,
            x_start,
            x_end,
            int(settings.candidates),
            float(settings.end_tolerance),
        )
        return out

    ceiling = caps.copy()
    hits = np.zeros(N, dtype=int)
    got = passes(ceiling)
    t2 = _time.perf_counter()
    solve = t2 - t1
    check_time = 0.0
    dense: Optional[DenseCheck] = None
    rounds = 0
    while not got["failure"] and check:
        # the dense re-check of the trajectory handed out; where an interval breaks a limit
        # by more than the tolerance, lower the speeds allowed at its ends and solve again
        traj = RetimedTrajectory(path=path, s=s, speed=np.sqrt(np.asarray(got["x"])))
        t3 = _time.perf_counter()
        dense, per_interval = _dense_check(robot, traj, float(payload), settings, check_tolerance)
        check_time += _time.perf_counter() - t3
        bad = np.flatnonzero(per_interval > check_tolerance)
        if bad.size == 0 or rounds >= _MAX_ROUNDS:
            break
        rounds += 1
        x_now = np.asarray(got["x"])
        # twice the excess, at least 1 %, doubled each time the same interval fails again
        hits[bad] += 1
        cut = np.minimum(0.5, np.maximum(2.0 * per_interval[bad], 0.01) * 2.0 ** (hits[bad] - 1))
        for ends in (bad, bad + 1):
            ceiling[ends] = np.minimum(ceiling[ends], x_now[ends] * (1.0 - cut))
        ceiling[0] = max(ceiling[0], x_start)
        ceiling[N] = max(ceiling[N], x_end)
        t3 = _time.perf_counter()
        tighter = passes(ceiling)
        solve += _time.perf_counter() - t3
        if tighter["failure"]:
            break  # keep the last solution, its re-check reports the excess (not seen)
        got = tighter
    if got["failure"]:
        return _failure(got, rows, s, names, settings, float(payload), x_start, x_end)
    lo = np.asarray(got["lo"])
    hi = np.asarray(got["hi"])
    x = np.asarray(got["x"])
    u = np.asarray(got["u"])
    speed = np.sqrt(x)
    # the binding constraint at every grid point: the row with the smallest slack
    slack = -(rows.A * u[:, None] + rows.B * x[:, None] + rows.G * speed[:, None] + rows.C)
    slack /= rows.scale
    r = np.argmin(slack, axis=1)
    b_kind = [rows.kind[int(k)] for k in r]
    traj = RetimedTrajectory(path=path, s=s, speed=speed)
    return Retiming(
        feasible=True,
        payload=float(payload),
        settings=settings,
        s=s,
        speed=speed,
        acceleration=u,
        times=_grid_times(s, speed),
        controllable_lo=lo,
        controllable_hi=hi,
        binding=b_kind,
        binding_index=rows.index[r],
        binding_side=rows.side[r],
        binding_slack=slack[np.arange(N + 1), r],
        cable_names=names,
        trajectory=traj,
        check=dense,
        solve_seconds=solve,
        model_seconds=t1 - t0,
        check_seconds=check_time,
        check_rounds=rounds,
    )


_MAX_ROUNDS = 40


def _failure(
    got: Dict[str, Any],
    rows: _Rows,
    s: np.ndarray,
    names: List[str],
    settings: RetimeSettings,
    payload: float,
    x_start: float,
    x_end: float,
) -> Retiming:
    """The infeasible result: the first point where no speed is admissible, else the pass'
    failure, with the constraint that empties the set."""
    first = int(got["first_inadmissible"])
    if first >= 0:
        pt = _Point(rows, first)
        r_up, r_lo = _conflict(pt, rows, 0.0)
        r = r_up if r_up >= 0 else r_lo
        against = _name(rows, r_lo, names) if r_lo >= 0 and r_lo != r else ""
        msg = (
            f"no speed is admissible at grid point {first} (s = {s[first]:.6g}): "
            f"{_name(rows, r, names)}"
            + (f" against {against}" if against else "")
            + " leave no s'' at rest, and no speed does better"
        )
        inf = Infeasibility(
            "no_admissible_speed",
            first,
            float(s[first]),
            rows.kind[r],
            int(rows.index[r]),
            int(rows.side[r]),
            against,
            msg,
        )
        return _empty_result(payload, settings, s, names, inf)
    reason = str(got["failure"])
    i = int(got["failure_index"])
    x = {"end_speed": x_end, "start_speed": x_start}.get(reason, 0.0)
    r_up, r_lo = _conflict(_Point(rows, i), rows, x)
    r = r_lo if reason == "not_controllable" and r_lo >= 0 else r_up
    if reason == "start_speed":
        hi0 = float(np.asarray(got["hi"])[0])
        msg = (
            f"the start speed s' = {settings.start_speed:g} is not in the controllable set "
            f"at s = 0 (largest {np.sqrt(max(hi0, 0.0)):.6g}): {_name(rows, r, names)}"
        )
    elif reason == "end_speed":
        msg = f"the end speed s' = {settings.end_speed:g} is not admissible at the end: " + (
            _name(rows, r, names)
        )
    else:
        msg = (
            f"from grid point {i} (s = {s[i]:.6g}) no admissible speed reaches the end "
            f"speed: {_name(rows, r, names)} cannot brake enough"
        )
    inf = Infeasibility(
        reason, i, float(s[i]), rows.kind[r], int(rows.index[r]), int(rows.side[r]), "", msg
    )
    return _empty_result(payload, settings, s, names, inf)


def _replace(result: Retiming, **changes: Any) -> Retiming:
    return replace(result, **changes)


def check_retiming(
    robot: Any,
    result: Retiming,
    factor: Optional[int] = None,
    tolerance: float = CHECK_TOLERANCE,
) -> DenseCheck:
    """Re-checks the handed-out trajectory (``result.trajectory``, the C++ object the closed
    loop follows): :func:`check_trajectory` with the retiming's payload and settings."""
    if result.trajectory is None:
        raise ValueError("check_retiming fails: the retiming is infeasible (no trajectory)")
    return check_trajectory(
        robot, result.trajectory, result.payload, result.settings, factor, tolerance
    )


def check_trajectory(
    robot: Any,
    traj: RetimedTrajectory,
    payload: float,
    settings: Optional[RetimeSettings] = None,
    factor: Optional[int] = None,
    tolerance: float = CHECK_TOLERANCE,
) -> DenseCheck:
    """Checks a :class:`RetimedTrajectory` at `factor` sub-intervals per grid interval,
    uniform in time, with the model's inverse dynamics at `payload`, against the limits of
    `settings` (envelope, torque margin, tensions, s' and s'' limits). Independent of the
    rows of the solve."""
    return _dense_check(robot, traj, payload, settings or RetimeSettings(), tolerance, factor)[0]


def _dense_check(
    robot: Any,
    traj: RetimedTrajectory,
    payload: float,
    st: RetimeSettings,
    tolerance: float,
    factor: Optional[int] = None,
) -> Tuple[DenseCheck, np.ndarray]:
    """:func:`check_trajectory` and the worst relative excess of each grid interval."""
    k = int(factor or st.check_factor)
    core = _core_robot(robot)
    traj_core = traj.to_core(robot)  # first: the C++ object refuses a bad grid clearly
    tg = traj.times
    # per interval: k uniform sub-samples from its start and its end (the left limit: the
    # interval's s'' at the next grid point's speed, where the speed term is largest)
    sub = np.concatenate((np.arange(k) / k, [1.0 - 1e-9]))[None, :]
    t = (tg[:-1, None] + sub * np.diff(tg)[:, None]).ravel()
    par = traj.parameter(t, robot)
    tau, T, env_speed = (
        np.asarray(a) for a in _core._sample_inverse_dynamics(core, traj_core, t, float(payload))
    )
    motors = core.motors
    m = int(core.num_cables)
    tau_s = np.array([mo.stall_torque for mo in motors])
    radius = np.array([mo.drum_radius for mo in motors])
    lower, upper = (np.asarray(b, dtype=float) for b in _core.tension_bounds(core))
    keep = 1.0 - st.torque_margin
    env = (
        np.asarray(core.torque_limits(np.zeros(m)))[None, :]
        if st.envelope == "stall"
        else env_speed
    )
    torque_ex = (np.abs(tau) - keep * env) / tau_s
    if st.tension:
        tension_ex = np.maximum(lower - T, T - upper) / (tau_s / radius)
    else:
        tension_ex = np.full_like(torque_ex, -np.inf)
    speed_s = np.full(len(t), -np.inf) if st.max_speed is None else par[:, 1] / st.max_speed - 1.0
    acc_s = (
        np.full(len(t), -np.inf)
        if st.max_acceleration is None
        else np.abs(par[:, 2]) / st.max_acceleration - 1.0
    )
    speed_ex = float(np.max(speed_s))
    acc_ex = float(np.max(acc_s))
    cands = [
        ("torque", float(np.max(torque_ex))),
        ("tension", float(np.max(tension_ex))),
        ("speed", speed_ex),
        ("acceleration", acc_ex),
    ]
    worst = max(cands, key=lambda c: c[1])[0]
    if worst in ("torque", "tension"):
        arr = torque_ex if worst == "torque" else tension_ex
        nj = np.unravel_index(int(np.argmax(arr)), arr.shape)
        wt, wi = float(t[int(nj[0])]), int(nj[1])
    else:
        col = 1 if worst == "speed" else 2
        wt, wi = float(t[int(np.argmax(np.abs(par[:, col])))]), -1
    per_sample = np.maximum.reduce(
        [np.max(torque_ex, axis=1), np.max(tension_ex, axis=1), speed_s, acc_s]
    )
    per_interval = np.max(per_sample.reshape(len(tg) - 1, k + 1), axis=1)
    check = DenseCheck(
        samples=len(t),
        factor=k,
        torque_excess=cands[0][1],
        tension_excess=cands[1][1],
        speed_excess=speed_ex,
        acceleration_excess=acc_ex,
        worst_constraint=worst,
        worst_index=wi,
        worst_time=wt,
        tolerance=float(tolerance),
    )
    return check, per_interval


# --------------------------------------------------------------------------------------
# The payload-versus-time front
# --------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PayloadTimeFront:
    """Payload against minimal traversal time: ``payloads`` [kg], ``durations`` [s] (inf:
    infeasible), ``binding`` (the binding constraint at the start of each retiming, or the
    one that empties the set), ``check_excess`` (each dense re-check's worst excess) and,
    when asked, ``closed_loop``: per payload the SDRE closed loop on the retimed path at that
    payload (``cablerobot.simulate`` and ``check_constraints``) as ``(all kept, worst
    constraint, its excess)``, None where infeasible."""

    payloads: np.ndarray
    durations: np.ndarray
    binding: List[str]
    check_excess: np.ndarray
    settings: RetimeSettings = field(default_factory=RetimeSettings)
    closed_loop: Optional[List[Optional[Tuple[bool, str, float]]]] = None

    def rows(self) -> List[Dict[str, Any]]:
        out = []
        for k, (p, d, b, e) in enumerate(
            zip(self.payloads, self.durations, self.binding, self.check_excess, strict=True)
        ):
            row: Dict[str, Any] = {
                "payload_kg": float(p),
                "duration_s": float(d),
                "binding": b,
                "check_excess": float(e),
            }
            if self.closed_loop is not None:
                cl = self.closed_loop[k]
                row["closed_loop_ok"] = None if cl is None else cl[0]
                row["closed_loop_worst"] = None if cl is None else cl[1]
                row["closed_loop_excess"] = None if cl is None else cl[2]
            out.append(row)
        return out


def _dominant(result: Retiming) -> str:
    if not result.feasible:
        assert result.infeasibility is not None
        return "infeasible: " + result.infeasibility.message
    labels = result.labels()
    counts: Dict[str, int] = {}
    for lab in labels:
        counts[lab] = counts.get(lab, 0) + 1
    ranked = sorted(counts.items(), key=lambda kv: -kv[1])
    return "; ".join(f"{lab} {100.0 * n / len(labels):.0f} %" for lab, n in ranked[:3])


def payload_time_front(
    robot: Any,
    path: Any,
    payloads: Sequence[float],
    settings: Optional[RetimeSettings] = None,
    check: bool = True,
    closed_loop: bool = False,
) -> PayloadTimeFront:
    """One retiming per payload (a pure function of picklable inputs); with `closed_loop`
    each feasible one is also run by the SDRE closed loop at its payload and its constraints
    checked (``PayloadTimeFront.closed_loop``)."""
    settings = settings or RetimeSettings()
    durations, binding, excess = [], [], []
    loops: List[Optional[Tuple[bool, str, float]]] = []
    for p in payloads:
        r = retime(robot, path, float(p), settings, check=check)
        durations.append(r.duration)
        binding.append(_dominant(r))
        excess.append(r.check.worst_excess if r.check is not None else np.nan)
        if closed_loop:
            if r.trajectory is None:
                loops.append(None)
                continue
            run = simulate(robot, r.trajectory, "sdre", payload=float(p))
            checks = check_constraints(run, robot)
            name, worst = max(((k, c.excess) for k, c in checks.items()), key=lambda kc: kc[1])
            ok = all(c.satisfied for c in checks.values()) and not run.stopped_early
            loops.append((bool(ok), str(name), float(worst)))
    return PayloadTimeFront(
        payloads=np.asarray(payloads, dtype=float),
        durations=np.asarray(durations),
        binding=binding,
        check_excess=np.asarray(excess),
        settings=settings,
        closed_loop=loops if closed_loop else None,
    )
