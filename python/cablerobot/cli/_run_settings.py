"""The command line's run settings, mapped onto the C++ field list of the run settings in one place.

Every field of the list that scenario files read from their ``[timing]`` table is a flag of the
"simulation" group: its name below where today's flag differs from the field's, otherwise
``--<field-name>`` (underscores as dashes), so a new field of the list is a flag without a line
here. The flags default to None (not given): the run then takes the C++ default; their help is
the list's description and their values are checked by C++ (``_core.check_run_settings``).
"""

from __future__ import annotations

import argparse
from typing import Any, Callable, Dict, Optional, Tuple

from cablerobot import _core

__all__ = ["TIMING_FLAGS", "add_timing_group", "timing_values"]

#: Field -> flag of the "simulation" group where the flag is not ``--<field>``; "duration" is
#: the run's duration (the top level of a scenario file), "timing" the file's ``timing.mode``.
TIMING_FLAGS: Dict[str, str] = {"duration": "--duration", "timing": "--timing"}
_HELP = {"duration": "simulated time [s] (default: the path's duration)"}
#: The fields of the timing table that the commands set in their own way, without a flag in
#: this group (stop_on_violation, set by the DLCC's --full-runs and simulate's own flag).
SKIP: Tuple[str, ...] = ("stop_on_violation",)


def _fields() -> Dict[str, Dict[str, Any]]:
    return {f["name"]: f for f in _core.RUN_SETTING_FIELDS}


def _group_fields() -> Dict[str, str]:
    """Field -> flag of the simulation group, in the list's order."""
    out: Dict[str, str] = {}
    for name, f in _fields().items():
        if name in SKIP:
            continue
        if name in TIMING_FLAGS or f["table"] == "timing":
            out[name] = TIMING_FLAGS.get(name, "--" + name.replace("_", "-"))
    return out


def _integer(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def add_timing_group(
    p: argparse.ArgumentParser,
    number_types: Dict[str, Callable[[str], float]],
) -> None:
    """The "simulation" group: one flag per field of the list's [timing] table (and the
    duration), default None; booleans are switches. `number_types` maps the list's checks
    ("positive", "nonnegative", "none") to the command line's number parsers."""
    g = p.add_argument_group("simulation")
    fields = _fields()
    default = _core.SimulationSettings()
    for name, flag in _group_fields().items():
        f = fields[name]
        value = getattr(default, name)
        doc = _HELP.get(name, f["doc"])
        dest = name  # the field's name: args.<field>
        members = getattr(type(value), "__members__", None)
        if members is not None:
            g.add_argument(
                flag,
                dest=dest,
                choices=tuple(members),
                default=None,
                help=f"{doc} (default: {value.name})",
            )
        elif isinstance(value, bool):
            g.add_argument(flag, dest=dest, action="store_true", default=None, help=doc)
        else:
            shown = "" if name == "duration" else f" (default {value:g})"
            kind = _integer if isinstance(value, int) else number_types[f["check"]]
            g.add_argument(flag, dest=dest, type=kind, default=None, help=doc + shown)


def timing_values(args: argparse.Namespace) -> Dict[str, Any]:
    """The fields the simulation group's flags gave (None: not given), by field name."""
    out: Dict[str, Any] = {}
    for name in _group_fields():
        value: Optional[Any] = getattr(args, name, None)
        if value is not None:
            out[name] = value
    return out
