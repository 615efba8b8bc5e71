"""Distributions of the uncertain parameters and the designs that sample them.

Every distribution is defined once, by its quantile function (``ppf``, from SciPy): a
Monte Carlo design draws uniform numbers ``u`` in [0, 1) from a seeded generator and maps them
through the quantile functions; a Saltelli/Sobol' design asks SALib for its points in the unit
hypercube and maps them the same way (Sobol' indices are invariant under such a per-input
transform, so SALib's uniform analysis of ``u -> Y`` gives the indices of the parameters); a
full-factorial grid takes each parameter's grid levels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Sequence, Tuple

import numpy as np

__all__ = ["DISTRIBUTIONS", "Distribution", "design_matrix", "saltelli_unit_points"]

#: Distribution kinds and the keys each takes (required, optional).
DISTRIBUTIONS: Dict[str, Tuple[Tuple[str, ...], Tuple[str, ...]]] = {
    "uniform": (("low", "high"), ()),
    "normal": (("mean", "std"), ()),
    "truncated_normal": (("mean", "std", "low", "high"), ()),
    "log_normal": (("median", "sigma"), ()),
    "discrete": (("values",), ("weights",)),
}


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution (see :data:`DISTRIBUTIONS` for the keys)."""

    kind: str
    low: float = math.nan
    high: float = math.nan
    mean: float = math.nan
    std: float = math.nan
    median: float = math.nan
    sigma: float = math.nan
    values: Tuple[float, ...] = ()
    weights: Tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in DISTRIBUTIONS:
            raise ValueError(
                f"expected a distribution among {', '.join(DISTRIBUTIONS)}, got {self.kind!r}"
            )
        if self.kind in ("uniform", "truncated_normal") and not self.low < self.high:
            raise ValueError(f"expected low < high, got low = {self.low}, high = {self.high}")
        if self.kind in ("normal", "truncated_normal") and not self.std > 0:
            raise ValueError(f"expected std > 0, got {self.std}")
        if self.kind == "log_normal":
            if not self.median > 0:
                raise ValueError(f"expected median > 0, got {self.median}")
            if not self.sigma > 0:
                raise ValueError(f"expected sigma > 0, got {self.sigma}")
        if self.kind == "discrete":
            if not self.values:
                raise ValueError("expected at least one value in values, got none")
            if self.weights:
                if len(self.weights) != len(self.values):
                    raise ValueError(
                        f"expected {len(self.values)} weights (one per value), "
                        f"got {len(self.weights)}"
                    )
                if any(not (w >= 0 and math.isfinite(w)) for w in self.weights) or not (
                    sum(self.weights) > 0
                ):
                    raise ValueError(
                        f"expected weights >= 0 with a positive sum, got {self.weights}"
                    )

    def _scipy(self) -> Any:
        from scipy import stats  # on use: faster CLI start

        if self.kind == "uniform":
            return stats.uniform(loc=self.low, scale=self.high - self.low)
        if self.kind == "normal":
            return stats.norm(loc=self.mean, scale=self.std)
        if self.kind == "truncated_normal":
            a = (self.low - self.mean) / self.std
            b = (self.high - self.mean) / self.std
            return stats.truncnorm(a, b, loc=self.mean, scale=self.std)
        if self.kind == "log_normal":
            return stats.lognorm(s=self.sigma, scale=self.median)
        raise AssertionError(self.kind)  # pragma: no cover - discrete handled by ppf

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """The quantile function at probabilities ``u`` in [0, 1)."""
        u = np.asarray(u, dtype=float)
        if self.kind == "discrete":
            weights = np.asarray(self.weights or [1.0] * len(self.values), dtype=float)
            cdf = np.cumsum(weights) / weights.sum()
            index = np.searchsorted(cdf, u, side="right")
            return np.asarray(self.values, dtype=float)[np.minimum(index, len(self.values) - 1)]
        return np.asarray(self._scipy().ppf(u), dtype=float)

    def grid(self, levels: int) -> np.ndarray:
        """Grid levels: a discrete distribution's values; ``levels`` points from low to high
        for a bounded one; the midpoints of ``levels`` equal-probability cells otherwise."""
        if self.kind == "discrete":
            return np.asarray(self.values, dtype=float)
        if self.kind in ("uniform", "truncated_normal"):
            return np.linspace(self.low, self.high, levels)
        return self.ppf((np.arange(levels) + 0.5) / levels)

    def to_dict(self) -> Dict[str, Any]:
        """The keys of the study file that made it (canonical form)."""
        required, optional = DISTRIBUTIONS[self.kind]
        out: Dict[str, Any] = {"distribution": self.kind}
        for key in required + optional:
            value = getattr(self, key)
            if isinstance(value, tuple):
                if value:
                    out[key] = list(value)
            else:
                out[key] = value
        return out


def saltelli_unit_points(dimension: int, n: int, seed: int, second_order: bool) -> np.ndarray:
    """SALib's Saltelli/Sobol' points in the unit hypercube, ``n (D + 2)`` rows (``n (2D +
    2)`` with second-order indices)."""
    from SALib.sample import sobol as sobol_sample

    problem = {
        "num_vars": dimension,
        "names": [f"u{i}" for i in range(dimension)],
        "bounds": [[0.0, 1.0]] * dimension,
    }
    points = sobol_sample.sample(problem, n, calc_second_order=second_order, seed=seed)
    return np.asarray(points, dtype=float)


def design_matrix(
    kind: str,
    distributions: Sequence[Distribution],
    n: int,
    seed: int,
    levels: Mapping[int, int],
    second_order: bool = False,
) -> np.ndarray:
    """The sample matrix (rows = runs, columns = parameters) of a design.

    ``kind``: ``"monte_carlo"`` (n rows from ``numpy.random.default_rng(seed)``), ``"sobol"``
    (SALib's Saltelli scheme with base size n), ``"grid"`` (the full factorial of every
    parameter's grid levels, ``levels[i]`` for parameter i).
    """
    d = len(distributions)
    if kind == "monte_carlo":
        u = np.random.default_rng(seed).random((n, d))
    elif kind == "sobol":
        u = saltelli_unit_points(d, n, seed, second_order)
    elif kind == "grid":
        axes: List[np.ndarray] = [dist.grid(levels[i]) for i, dist in enumerate(distributions)]
        mesh = np.meshgrid(*axes, indexing="ij")
        return np.column_stack([m.ravel() for m in mesh]) if d else np.zeros((1, 0))
    else:
        raise ValueError(f"unknown design {kind!r}")
    columns = [dist.ppf(u[:, i]) for i, dist in enumerate(distributions)]
    return np.column_stack(columns) if d else np.zeros((len(u), 0))
