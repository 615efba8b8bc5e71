"""The design of a study: its rows drawn from the study's distributions block by block, and
each row's run key (shared by the execution and the analysis of a study)."""

from __future__ import annotations

from typing import Any, Dict, Iterator, List, Tuple

import numpy as np

from cablerobot.study.distributions import Distribution, design_chunks, design_rows
from cablerobot.study.spec import KeyMaker

__all__ = [
    "count_runs",
    "design_blocks",
    "design_from_canonical",
    "design_size",
    "keyed_blocks",
    "samples",
]


def _design_spec(canonical: Dict[str, Any]) -> Tuple[List[str], List[Distribution], Dict[str, Any]]:
    names = [p["name"] for p in canonical["parameters"]]
    distributions = []
    levels: Dict[int, int] = {}
    design = canonical["design"]
    for i, p in enumerate(canonical["parameters"]):
        args = {k: v for k, v in p.items() if k not in ("name", "how", "levels", "distribution")}
        for key in ("values", "weights"):
            if key in args:
                args[key] = tuple(args[key])
        distributions.append(Distribution(p["distribution"], **args))
        levels[i] = int(p.get("levels") or design.get("levels", 0))
    options = {
        "kind": design["type"],
        "n": int(design.get("n", 0)),
        "seed": int(design.get("seed", 0)),
        "levels": levels,
        "second_order": bool(design.get("second_order", False)),
    }
    return names, distributions, options


def design_blocks(canonical: Dict[str, Any], rows: int = 0) -> Iterator[Tuple[int, np.ndarray]]:
    """The design of a study in canonical form in blocks of rows: (first row, block); the
    driver never holds more of it than a block (distributions.design_chunks)."""
    names, distributions, o = _design_spec(canonical)
    yield from design_chunks(
        o["kind"], distributions, o["n"], o["seed"], o["levels"], o["second_order"], names, rows
    )


def design_size(canonical: Dict[str, Any]) -> int:
    """The number of rows of a study's design."""
    _, distributions, o = _design_spec(canonical)
    return design_rows(o["kind"], distributions, o["n"], o["levels"], o["second_order"])


def design_from_canonical(canonical: Dict[str, Any]) -> Tuple[List[str], np.ndarray]:
    """Parameter names and the design matrix of a study in canonical form (the study file's
    or the one stored in a database: the same design either way). The whole matrix (for the
    report); the driver reads it in blocks (:func:`design_blocks`)."""
    names, distributions, _ = _design_spec(canonical)
    blocks = [b for _, b in design_blocks(canonical)]
    return names, np.vstack(blocks) if blocks else np.zeros((0, len(names)))


def keyed_blocks(
    canonical: Dict[str, Any], rows: int = 0
) -> Iterator[Tuple[int, List[List[float]], List[str]]]:
    """(first row, the rows' values, their keys), a block at a time."""
    names = [p["name"] for p in canonical["parameters"]]
    key = KeyMaker(canonical["run"])
    for start, block in design_blocks(canonical, rows):
        values = block.tolist()
        yield start, values, [key(dict(zip(names, row, strict=True))) for row in values]


def samples(canonical: Dict[str, Any]) -> Tuple[List[str], np.ndarray, List[str]]:
    """(names, design matrix, key of each row): the whole design (for the report)."""
    names, matrix = design_from_canonical(canonical)
    key = KeyMaker(canonical["run"])
    keys = [key(dict(zip(names, row, strict=True))) for row in matrix.tolist()]
    return names, matrix, keys


def count_runs(canonical: Dict[str, Any], rows: int = 0) -> int:
    """The number of distinct runs (keys) of a design, in about 9 bytes a design row (the
    first 64 bits of every key, sorted: 90 MB at the largest design, 10^7 rows) and one block
    of the design at a time. Rows whose 64-bit prefixes repeat (a design that repeats a
    sample, or a 2^-64 coincidence) are told apart by their whole keys in a second pass."""
    total = design_size(canonical)
    if total == 0:
        return 0
    prefixes = np.empty(total, dtype=np.uint64)
    for start, _, keys in keyed_blocks(canonical, rows):
        prefixes[start : start + len(keys)] = [int(k[:16], 16) for k in keys]
    prefixes.sort()
    new = np.empty(total, dtype=bool)
    new[0] = True
    np.not_equal(prefixes[1:], prefixes[:-1], out=new[1:])
    distinct = int(np.count_nonzero(new))
    if distinct == total:
        return total
    repeated = set(prefixes[1:][~new[1:]].tolist())
    del prefixes, new
    whole: set[str] = set()
    for _, _, keys in keyed_blocks(canonical, rows):
        whole.update(k for k in keys if int(k[:16], 16) in repeated)
    return distinct - len(repeated) + len(whole)
