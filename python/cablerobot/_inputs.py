"""Conversion of user arguments to the numbers and arrays the C++ core takes, refusing what
numpy or ``float()`` would silently change: complex values (cut to their real part), bools
(``True`` counted as 1 kg), non-integral or out-of-range counts (``max_steps=1.5`` became 1,
``2**63`` a pybind11 cast error). Every message names the function and the argument."""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np

__all__ = ["real_array", "real_number", "integer"]


def real_array(
    function: str, name: str, value: Any, expected: str = "an array of numbers"
) -> "np.ndarray[Any, np.dtype[np.float64]]":
    """``value`` as a float array; ValueError if it is complex or not numeric."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{function} fails: {name} must be {expected} ({error})") from None
    if np.iscomplexobj(raw):
        raise ValueError(f"{function} fails: {name} must be real, got a complex array")
    try:
        return np.asarray(raw, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{function} fails: {name} must be {expected} ({error})") from None


def real_number(function: str, name: str, value: Any) -> float:
    """``value`` as a float; ValueError for bools, complex numbers and non-numbers."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{function} fails: {name} must be a number, got the bool {value!r}")
    if isinstance(value, (complex, np.complexfloating)):
        raise ValueError(f"{function} fails: {name} must be real, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{function} fails: {name} must be a number, got {value!r}") from None


def integer(function: str, name: str, value: Any, minimum: int, maximum: int) -> int:
    """``value`` as an int in [minimum, maximum]; ValueError for bools, fractions, others."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        if isinstance(value, (float, np.floating)) and float(value).is_integer():
            value = int(value)
        else:
            raise ValueError(
                f"{function} fails: {name} must be an integer from {minimum} to {maximum}, "
                f"got {value!r}"
            )
    number = int(value)
    if not minimum <= number <= maximum:
        raise ValueError(
            f"{function} fails: {name} must be an integer from {minimum} to {maximum}, got {number}"
        )
    return number
