"""The settings of one run by the C++ field list (cpp/include/cablerobot/simulation/run_settings.hpp).

The C++ list names every field of ``SimulationSettings``, where scenario and study files give it
and its range check; the binding ``_core.SimulationSettings`` is generated from it and
``_core.RUN_SETTING_FIELDS`` describes it. This module builds a ``SimulationSettings`` from
keyword values by those names: :func:`cablerobot.simulate`'s keywords, :class:`cablerobot.RunOptions`
and the CLI's run options all go through :func:`settings_from_fields`, so a new field of the
list is a keyword of each without a line here. Defaults are the C++ default-constructed value's;
ranges are checked in C++ (``_core.check_run_settings``, simulate() for the combinations).
"""

from __future__ import annotations

from typing import Any, Dict, Mapping, Optional, Tuple

import numpy as np

from cablerobot import _core
from cablerobot._inputs import integer, real_number

__all__ = [
    "FIELD_NAMES",
    "FILE_FIELDS",
    "SimulationSettings",
    "defaults",
    "given_fields",
    "settings_from_fields",
]

#: The settings of one run (C++ SimulationSettings, generated from the field list).
SimulationSettings = _core.SimulationSettings

#: Every field of SimulationSettings, in the list's order.
FIELD_NAMES: Tuple[str, ...] = tuple(f["name"] for f in _core.RUN_SETTING_FIELDS)
#: The fields scenario and study files give, ``{name: (table, key)}``.
FILE_FIELDS: Dict[str, Tuple[str, str]] = {
    f["name"]: (f["table"], f["key"]) for f in _core.RUN_SETTING_FIELDS if f["table"] is not None
}
_CHECKS: Dict[str, str] = {f["name"]: f["check"] for f in _core.RUN_SETTING_FIELDS}
_DEFAULTS = _core.SimulationSettings()


def defaults() -> "_core.SimulationSettings":
    """The C++ default-constructed settings (a fresh copy)."""
    return _core.SimulationSettings()


def _value(where: str, name: str, value: Any) -> Any:
    """`value` as the type of the field's default (bool, float, int or an enum by its name),
    ValueError naming `where` and the field otherwise; the range is C++'s to check."""
    default = getattr(_DEFAULTS, name)
    if isinstance(default, bool):
        if not isinstance(value, (bool, np.bool_)):
            raise ValueError(f"{where} fails: {name} must be True or False, got {value!r}")
        return bool(value)
    if isinstance(default, float):
        return real_number(where, name, value)
    if isinstance(default, int):
        # The list's integer ranges: positive counts up to 1e9 (max_steps), others any
        # unsigned 64-bit value (noise_seed).
        if _CHECKS[name] == "positive":
            return integer(where, name, value, 1, 1_000_000_000)
        return integer(where, name, value, 0, 2**64 - 1)
    members = getattr(type(default), "__members__", None)
    if members is not None:
        if isinstance(value, type(default)):
            return value
        if not isinstance(value, str) or value not in members:
            raise ValueError(
                f"{where} fails: {name} must be one of {tuple(members)}, got {value!r}"
            )
        return members[value]
    return value  # constraints, initial_state: the binding converts or refuses them


def settings_from_fields(
    where: str,
    fields: Mapping[str, Any],
    base: Optional["_core.SimulationSettings"] = None,
    check: bool = True,
) -> "_core.SimulationSettings":
    """``base`` (default: the C++ defaults) with `fields` set by name; a field given as None
    keeps its value. Unknown names are a ValueError listing the fields; with `check` the given
    fields' ranges are checked (C++ ``check_run_settings``: finite, > 0, >= 0)."""
    unknown = [name for name in fields if name not in FIELD_NAMES]
    if unknown:
        raise ValueError(
            f"{where} fails: unknown setting {unknown[0]!r}, expected one of "
            + ", ".join(FIELD_NAMES)
        )
    values = {name: _value(where, name, v) for name, v in fields.items() if v is not None}
    settings = defaults() if base is None else _core.SimulationSettings(**base._asdict())
    for name, value in values.items():
        setattr(settings, name, value)
    if check:
        _core.check_run_settings(
            settings, [n for n in values if n not in ("constraints", "initial_state")], where
        )
    return settings


def given_fields(settings: "_core.SimulationSettings") -> Dict[str, Any]:
    """The fields of `settings` that differ from the C++ defaults, by name."""
    return {
        name: getattr(settings, name)
        for name in FIELD_NAMES
        if not _same(getattr(settings, name), getattr(_DEFAULTS, name))
    }


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    return bool(a == b)
