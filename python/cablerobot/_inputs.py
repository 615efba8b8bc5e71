"""Conversion of user arguments to the numbers and arrays the C++ core takes, refusing what
numpy or ``float()`` would silently change: complex values (cut to their real part), bools
(``True`` counted as 1 kg), non-integral or out-of-range counts (``max_steps=1.5`` became 1,
``2**63`` a pybind11 cast error). Every message names the function and the argument."""

from __future__ import annotations

import numbers
import os
from typing import Any

import numpy as np

from cablerobot import _core

__all__ = ["real_array", "real_number", "integer", "read_input_file", "read_input_text"]

MAX_CONFIG_FILE_BYTES: int = _core.MAX_CONFIG_FILE_BYTES  # robot, scenario, bounds files
MAX_CSV_FILE_BYTES: int = _core.MAX_CSV_FILE_BYTES  # trajectory and run tables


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
    if raw.dtype == object:  # None became NaN ("not finite (nan)" named the wrong thing)
        for index, item in np.ndenumerate(raw):
            if isinstance(item, (bool, np.bool_)) or not isinstance(item, numbers.Real):
                where = "".join(f"[{i}]" for i in index)
                raise ValueError(
                    f"{function} fails: {name} must be {expected}, got {item!r} at {name}{where}"
                )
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


def read_input_file(path: Any, what: str, max_bytes: int = MAX_CONFIG_FILE_BYTES) -> bytes:
    """The bytes of the input file `path` through the robot file's reader (C++
    ``read_text_file``): only a regular file (a FIFO would block, ``/dev/zero`` never ends),
    at most `max_bytes`. ValueError "<path>: cannot read the <what> (<reason>)"."""
    return _core._read_input_file(os.fspath(path), what, int(max_bytes))


def read_input_text(path: Any, what: str, max_bytes: int = MAX_CONFIG_FILE_BYTES) -> str:
    """:func:`read_input_file` decoded as UTF-8 (ValueError naming the file otherwise)."""
    data = read_input_file(path, what, max_bytes)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ValueError(
            f"{path}: cannot read the {what} (not UTF-8 text: byte {error.start})"
        ) from None
