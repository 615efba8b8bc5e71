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
import warnings
from dataclasses import dataclass
from typing import Any, Dict, Iterator, List, Mapping, Sequence, Tuple

import numpy as np

__all__ = [
    "DISTRIBUTIONS",
    "Distribution",
    "CHUNK_ROWS",
    "CHUNK_VALUES",
    "MAX_SAMPLE_MAGNITUDE",
    "design_chunks",
    "design_matrix",
    "design_rows",
    "saltelli_unit_points",
]

#: The largest magnitude a sampled value may have. A study stores every sample as JSON and
#: applies it to a robot file (a value, a scale or an offset): an infinite sample (a normal
#: of std = 1e308, a log-normal of sigma = 1000) is refused when the study file is read.
MAX_SAMPLE_MAGNITUDE = 1e300

#: The extreme probabilities a design maps through a quantile function. numpy's
#: ``Generator.random`` and SALib's Sobol' points give ``u`` in [0, 1) in steps of 2^-53, so
#: every sample lies between ``ppf(2^-53)`` and ``ppf(1 - 2^-53)`` (``u = 0`` itself, 2^-53
#: likely per draw, is caught where the design is made).
TAIL_PROBABILITY = 2.0**-53

#: The design is made a block of rows at a time (:func:`design_chunks`): at most CHUNK_ROWS
#: rows and CHUNK_VALUES values a block, so the driver's memory for the design (the block,
#: its rows as Python floats, their keys) is a few megabytes whatever the design's size.
CHUNK_ROWS = 8192
#: The most values (rows times parameters) in one block of the design (:data:`CHUNK_ROWS`).
CHUNK_VALUES = 1 << 16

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
        self._check_magnitude()

    def _check_magnitude(self) -> None:
        """Every sample finite, of magnitude at most :data:`MAX_SAMPLE_MAGNITUDE`."""
        bound = MAX_SAMPLE_MAGNITUDE
        if self.kind in ("uniform", "truncated_normal"):
            for key in ("low", "high"):
                if not abs(getattr(self, key)) <= bound:
                    raise ValueError(
                        f"expected |{key}| <= {bound:g} (the largest sample allowed), "
                        f"got {key} = {getattr(self, key)}"
                    )
        if self.kind == "discrete":
            if not all(abs(v) <= bound for v in self.values):
                raise ValueError(
                    f"expected values of magnitude at most {bound:g}, got {self.values}"
                )
        from scipy.stats import norm

        z = float(norm.isf(TAIL_PROBABILITY))  # 8.2: the largest |u-quantile| of a design
        if self.kind == "normal":
            limit = (bound - abs(self.mean)) / z
            if not (abs(self.mean) <= bound and self.std <= limit):
                raise ValueError(
                    f"expected samples of magnitude at most {bound:g}: mean = {self.mean}, "
                    f"std = {self.std} reach mean +- {z:.3g} std (at probability 2^-53); "
                    f"std must be at most {max(limit, 0.0):.4g}"
                )
        if self.kind == "log_normal":
            log_bound = math.log(bound)
            limit = (log_bound - math.log(self.median)) / z
            if not (self.median <= bound and self.sigma <= limit):
                raise ValueError(
                    f"expected samples of magnitude at most {bound:g}: median = {self.median}, "
                    f"sigma = {self.sigma} reach median * exp({z:.3g} sigma) (at probability "
                    f"1 - 2^-53); sigma must be at most {max(limit, 0.0):.4g}"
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


def design_rows(
    kind: str,
    distributions: Sequence[Distribution],
    n: int,
    levels: Mapping[int, int],
    second_order: bool = False,
) -> int:
    """The number of rows of a design (see :func:`design_matrix`)."""
    d = len(distributions)
    if kind == "monte_carlo":
        return n
    if kind == "sobol":
        return n * (2 * d + 2 if second_order else d + 2)
    if kind == "grid":
        return math.prod(len(dist.grid(levels[i])) for i, dist in enumerate(distributions))
    raise ValueError(f"unknown design {kind!r}")


def _saltelli_rows(base: np.ndarray, d: int, second_order: bool) -> np.ndarray:
    """SALib's Saltelli rows of base points ``[A | B]`` (``sobol.sample``'s loop, for a block
    of base points at once): per point A, then A with column k from B for every k, (with
    second order: B with column k from A), then B."""
    m = len(base)
    A, B = base[:, :d], base[:, d:]
    per = 2 * d + 2 if second_order else d + 2
    out = np.empty((m, per, d))
    out[:, 0, :] = A
    for k in range(d):
        out[:, 1 + k, :] = A
        out[:, 1 + k, k] = B[:, k]
        if second_order:
            out[:, 1 + d + k, :] = B
            out[:, 1 + d + k, k] = A[:, k]
    out[:, per - 1, :] = B
    return out.reshape(m * per, d)


def design_chunks(
    kind: str,
    distributions: Sequence[Distribution],
    n: int,
    seed: int,
    levels: Mapping[int, int],
    second_order: bool = False,
    names: Sequence[str] = (),
    rows: int = 0,
) -> Iterator[Tuple[int, np.ndarray]]:
    """The design of :func:`design_matrix` in blocks of consecutive rows: ``(first row,
    block)``, each of at most ``rows`` rows (default: about :data:`CHUNK_VALUES` values),
    the same numbers as the whole matrix. A block whose samples are not finite (``u = 0``
    through an unbounded quantile function) raises ValueError naming the parameter."""
    d = len(distributions)
    if rows <= 0:
        rows = max(1, min(CHUNK_ROWS, CHUNK_VALUES // max(d, 1)))
    total = design_rows(kind, distributions, n, levels, second_order)
    if d == 0:
        for start in range(0, total, rows):
            yield start, np.zeros((min(rows, total - start), 0))
        return

    def mapped(start: int, u: np.ndarray) -> Tuple[int, np.ndarray]:
        block = np.column_stack([dist.ppf(u[:, i]) for i, dist in enumerate(distributions)])
        bad = ~np.isfinite(block)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            name = names[col] if col < len(names) else f"parameter {col}"
            raise ValueError(
                f"the design's row {start + int(row)} samples {name} = {block[row, col]} "
                f"(at probability u = {u[row, col]!r}): not a finite number"
            )
        return start, block

    if kind == "monte_carlo":
        rng = np.random.default_rng(seed)
        for start in range(0, n, rows):  # row blocks of one stream: the matrix's numbers
            yield mapped(start, rng.random((min(rows, n - start), d)))
    elif kind == "sobol":
        from scipy.stats import qmc

        per = 2 * d + 2 if second_order else d + 2
        points = max(1, rows // per)
        points = 1 << (points.bit_length() - 1)  # a power of 2: Sobol' balance per block
        sequence = qmc.Sobol(d=2 * d, scramble=True, seed=seed)  # as SALib's sample
        for first in range(0, n, points):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # balance warnings: n is a power of 2
                base = sequence.random(min(points, n - first))
            yield mapped(first * per, _saltelli_rows(base, d, second_order))
    elif kind == "grid":
        axes: List[np.ndarray] = [dist.grid(levels[i]) for i, dist in enumerate(distributions)]
        shape = tuple(len(a) for a in axes)
        for start in range(0, total, rows):
            index = np.unravel_index(np.arange(start, min(start + rows, total)), shape)
            yield start, np.column_stack([a[i] for a, i in zip(axes, index, strict=True)])
    else:
        raise ValueError(f"unknown design {kind!r}")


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
    parameter's grid levels, ``levels[i]`` for parameter i). The whole matrix: a study's
    driver reads it in blocks (:func:`design_chunks`).
    """
    blocks = [b for _, b in design_chunks(kind, distributions, n, seed, levels, second_order)]
    d = len(distributions)
    return np.vstack(blocks) if blocks else np.zeros((0, d))
