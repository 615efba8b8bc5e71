"""Continuous-time algebraic Riccati equation (CARE) solvers.

The stabilising solution ``X`` of ``A^T X + X A - X B R^-1 B^T X + Q = 0`` (or of the
generalised equation with ``E`` and ``S``, as :func:`scipy.linalg.solve_continuous_are`) by the
Schur method on the balanced Hamiltonian (cold) or by Newton-Kleinman from a previous solution
(warm), both in C++ (see ``docs/care.md``).
"""

from __future__ import annotations

import warnings
from typing import Any, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

from cablerobot import _core
from cablerobot._core import CareFallback, CareInfo, CareOptions
from cablerobot.errors import CareError

__all__ = [
    "CareAccuracyWarning",
    "CareError",
    "CareFallback",
    "CareInfo",
    "CareOptions",
    "CareSolver",
    "solve_care",
]

ArrayLike = npt.ArrayLike


class CareAccuracyWarning(RuntimeWarning):
    """The forward error bound of a CARE solution exceeds ``CareOptions.accuracy_threshold``:
    the problem's conditioning limits the accuracy (``solve_care(..., warn=True)``)."""


def _matrix(value: ArrayLike, name: str, function: str = "solve_care") -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.ndim == 0:
        array = array.reshape(1, 1)
    if array.ndim != 2:
        raise ValueError(f"{function} fails: {name} must be a 2-D array, got shape {array.shape}")
    return np.asfortranarray(array)


def solve_care(
    A: ArrayLike,
    B: ArrayLike,
    Q: ArrayLike,
    R: ArrayLike,
    E: Optional[ArrayLike] = None,
    S: Optional[ArrayLike] = None,
    *,
    X0: Optional[ArrayLike] = None,
    return_info: bool = False,
    options: Optional[CareOptions] = None,
    warn: bool = False,
) -> Union[np.ndarray, Tuple[np.ndarray, CareInfo]]:
    """Solve the continuous-time algebraic Riccati equation.

    Finds the stabilising solution ``X`` of

    ``A^T X + X A - X B R^-1 B^T X + Q = 0``,

    i.e. the one for which ``A - B K`` is Hurwitz, ``K = R^-1 B^T X``; with ``E`` and/or ``S``,
    of the generalised equation (the arguments and the equation of
    :func:`scipy.linalg.solve_continuous_are`)

    ``A^T X E + E^T X A - (E^T X B + S) R^-1 (B^T X E + S^T) + Q = 0``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m)
        Input matrix.
    Q : array_like, shape (n, n)
        State weight, symmetric (definite or not: the stabilising solution exists whenever the
        Hamiltonian has no eigenvalue on the imaginary axis and (A, B) is stabilisable).
    R : array_like or float, shape (m, m)
        Input weight, symmetric positive definite (a scalar for one input).
    E : array_like, shape (n, n), optional
        Non-singular descriptor matrix (default: identity).
    S : array_like, shape (n, m), optional
        Cross term (default: zero).
    X0 : array_like, shape (n, n), optional
        Initial guess (e.g. the solution of a nearby problem). When given, Newton-Kleinman
        starts from it and falls back to the Schur method if ``A - B R^-1 B^T X0`` is not
        Hurwitz or Newton does not converge. Without it, the Schur method on the balanced
        Hamiltonian is used.
    return_info : bool, optional
        Also return the diagnostics.
    options : CareOptions, optional
        Tolerance, iteration limit, balancing. Default ``CareOptions(estimate_accuracy=True)``
        whatever ``return_info`` says (the same X either way): the accuracy estimate and one
        Newton correction with a fresh closed-loop Schur form, kept when it lowers the
        residual. ``CareOptions()`` is the Schur method alone (about half the time; the
        correction then runs only above ``tolerance``).
    warn : bool, optional
        Estimate the accuracy and issue a :class:`CareAccuracyWarning` when the forward error
        bound exceeds ``options.accuracy_threshold`` (1e-8 by default).

    Returns
    -------
    X : numpy.ndarray, shape (n, n)
        The stabilising solution (symmetric; positive semi-definite when Q is).
    info : CareInfo
        Only if ``return_info``: ``relative_residual``
        (``||Res||_F / (||Q||_F + 2 ||A^T X||_F + ||X G X||_F)``), ``condition_estimate``,
        ``forward_error_bound``, ``accuracy_limited``, ``iterations``, ``warm_start``,
        ``fallback``, ``fallback_reason``, ``closed_loop_abscissa``, ...

    Raises
    ------
    ValueError
        Mismatched shapes, NaN or Inf, Q not symmetric, R not symmetric positive definite, E
        singular, X0 of the wrong shape or given with E or S.
    CareError
        No stabilising solution exists (Hamiltonian eigenvalues on or near the imaginary axis,
        (A, B) not stabilisable) or LAPACK failed.

    Examples
    --------
    >>> import numpy as np, cablerobot
    >>> X = cablerobot.solve_care([[0.0]], [[1.0]], [[1.0]], [[1.0]])
    >>> float(X[0, 0])
    1.0
    """
    a, b, q, r = (_matrix(v, name) for v, name in ((A, "A"), (B, "B"), (Q, "Q"), (R, "R")))
    e = None if E is None else _matrix(E, "E")
    s = None if S is None else _matrix(S, "S")
    # One code path whatever is returned: the same options give the same X, with or without
    # return_info (issue 22, H23: the plain call used to skip the accuracy estimate's Newton
    # correction and returned a less accurate X). By default the accuracy is estimated, which
    # runs one correction with a fresh closed-loop Schur form, kept when it lowers the
    # residual; options=CareOptions() is the Schur method alone (about half the time).
    if options is None:
        opts = CareOptions(estimate_accuracy=True)
    elif warn and not options.estimate_accuracy:
        opts = CareOptions(**{**options._asdict(), "estimate_accuracy": True})
    else:
        opts = options
    if X0 is None:
        X, info = _core.solve_care(a, b, q, r, opts, e, s)
    elif e is not None or s is not None:
        raise ValueError("solve_care fails: X0 (a warm start) is not supported with E or S")
    else:
        solver = _core.CareSolver(opts)
        X = solver.solve(a, b, q, r, _matrix(X0, "X0"))
        info = solver.info
    if warn and info.accuracy_limited:
        warnings.warn(
            f"solve_care: the forward error bound of X is {info.forward_error_bound:.2g} "
            f"(> accuracy_threshold {opts.accuracy_threshold:.2g}; condition estimate "
            f"{info.condition_estimate:.2g}, relative residual {info.relative_residual:.2g}): "
            "the problem's conditioning limits the accuracy",
            CareAccuracyWarning,
            stacklevel=2,
        )
    return (X, info) if return_info else X


class CareSolver:
    """Warm-started CARE solver for a sequence of nearby problems (e.g. an SDRE loop).

    Each :meth:`solve` starts Newton-Kleinman from the previous solution and falls back to the
    Schur method when that start is not stabilising or does not converge; the first solve (or
    one after :meth:`reset`) is a Schur solve. The C++ object keeps its workspaces.

    Parameters
    ----------
    options : CareOptions, optional
        Solver settings (defaults: ``CareOptions()``).

    Examples
    --------
    >>> import numpy as np, cablerobot
    >>> solver = cablerobot.CareSolver()
    >>> for a in (0.0, 0.01, 0.02):
    ...     X = solver.solve([[a]], [[1.0]], [[1.0]], [[1.0]])
    >>> bool(solver.info.warm_start)
    True
    """

    def __init__(self, options: Optional[CareOptions] = None) -> None:
        self._options = CareOptions() if options is None else options
        self._solver = _core.CareSolver(self._options)
        self._pending_start: Optional[np.ndarray] = None

    def solve(
        self, A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike, X0: Optional[ArrayLike] = None
    ) -> np.ndarray:
        """Solve one problem, warm-started from ``X0`` or the previous solution.

        Parameters
        ----------
        A, B, Q, R : array_like
            As in :func:`solve_care`.
        X0 : array_like, shape (n, n), optional
            Initial guess; default: the previous solution (if of the same size).

        Returns
        -------
        numpy.ndarray, shape (n, n)
            The stabilising solution.

        Raises
        ------
        ValueError, CareError
            As :func:`solve_care`.
        """
        a, b, q, r = (
            _matrix(v, n, "CareSolver.solve") for v, n in ((A, "A"), (B, "B"), (Q, "Q"), (R, "R"))
        )
        start = self._pending_start if X0 is None else _matrix(X0, "X0", "CareSolver.solve")
        if start is not None and start.shape != (a.shape[0], a.shape[0]):
            start = None if X0 is None else start
        X = self._solver.solve(a, b, q, r, start)
        self._pending_start = None
        return X

    def solve_cold(self, A: ArrayLike, B: ArrayLike, Q: ArrayLike, R: ArrayLike) -> np.ndarray:
        """Solve by the Schur method, ignoring any previous solution (see :func:`solve_care`)."""
        a, b, q, r = (
            _matrix(v, n, "CareSolver.solve_cold")
            for v, n in ((A, "A"), (B, "B"), (Q, "Q"), (R, "R"))
        )
        self._pending_start = None
        return self._solver.solve_cold(a, b, q, r)

    @property
    def solution(self) -> Optional[np.ndarray]:
        """The last solution ``X`` (None before the first solve)."""
        if self._pending_start is not None:
            return self._pending_start.copy()
        return self._solver.solution

    @property
    def gain(self) -> Optional[np.ndarray]:
        """The gain ``K = R^-1 B^T X`` (m x n) of the last solve (None before it)."""
        return self._solver.gain

    @property
    def info(self) -> CareInfo:
        """Diagnostics of the last solve."""
        return self._solver.info

    @property
    def options(self) -> CareOptions:
        """The solver settings."""
        return self._options

    def closed_loop_abscissa(self) -> float:
        """Largest real part of the eigenvalues of ``A - B K`` of the last solve.

        Returns
        -------
        float
            Negative when the closed loop is Hurwitz.
        """
        return float(self._solver.closed_loop_abscissa())

    def reset(self) -> None:
        """Forget the previous solution: the next :meth:`solve` is a Schur solve."""
        self._solver.reset()
        self._pending_start = None

    def __getstate__(self) -> Any:
        return {"options": self._options, "solution": self.solution}

    def __setstate__(self, state: Any) -> None:
        self._options = state["options"]
        self._solver = _core.CareSolver(self._options)
        solution = state["solution"]
        self._pending_start = None if solution is None else np.asfortranarray(solution)

    def __repr__(self) -> str:
        return f"CareSolver(options={self._options!r})"
