"""What the command modules share: the usage error, the parser class, the number types of
the options, the robot, JSON and progress helpers and the ``--pose``/``--payload`` block."""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import sys
from typing import Any, Callable, Dict, NoReturn

from cablerobot._outputs import jsonable, write_file

#: The one-line help of each command (``cablerobot --help`` lists them without importing the
#: commands' modules; each module's parser uses its line).
COMMAND_HELP: Dict[str, str] = {
    "check": "validate a robot file; static feasibility at home",
    "pulley-errors": "the point model's length error against pulley variants",
    "pulley-study": "point model against pulley plants: lengths, DLCC, tracking",
    "simulate": "one closed-loop run on the paper's path",
    "dlcc": "dynamic load-carrying capacity on the paper's path",
    "paper": "every study of the paper: figures and results table",
    "workspace": "wrench-feasible workspace and static capacity map of a 2-D slice",
    "import": "convert another tool's robot model to a robot file",
    "show": "picture of a robot: 3D views (PNG) or an interactive page (HTML)",
    "animate": "animation of a saved run (MP4, GIF or an interactive HTML page)",
    "optimize": "the middle platform's path or the robot's design that maximise the capacity",
    "retime": "time-optimal motion along the paper's circle for a payload",
    "front": "payload against minimal traversal time along the paper's circle",
    "study": "uncertainty studies: run (on Dask, resumable), status, report",
    "calibrate": "calibrate a robot's geometry from encoder readings; plan the poses; simulate data",
    "modes": "natural frequencies and mode shapes with elastic cables",
    "sag": "per cable at a pose: sag over chord, tangent angles, tension change by the weight",
}


class UsageError(Exception):
    """Bad command-line input found after parsing (exit code 2)."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message: str) -> NoReturn:  # noqa: D401 - argparse API
        self.exit(2, f"{self.prog}: error: {message}\n")


def _number(text: str, accept: Callable[[float], bool], expected: str) -> float:
    """The float in ``text`` if ``accept(value)``, else an argparse error naming ``expected``."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and accept(value)):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return value


def _positive(text: str) -> float:
    return _number(text, lambda v: v > 0, "a finite number > 0")


def _non_negative(text: str) -> float:
    return _number(text, lambda v: v >= 0, "a finite number >= 0")


def _finite(text: str) -> float:
    return _number(text, lambda v: True, "a finite number")


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def _progress_enabled(args: argparse.Namespace) -> bool:
    return not getattr(args, "quiet", False) and sys.stdout.isatty()


def _print_json(obj: Dict[str, Any]) -> None:
    print(json.dumps(jsonable(obj), indent=2, allow_nan=False))


def add_pose_payload(p: argparse.ArgumentParser) -> None:
    """The ``--pose BODY=...`` (repeatable) and ``--payload KG`` options of a command that
    looks at a robot held still (``show``, ``modes``)."""
    p.add_argument(
        "--pose",
        action="append",
        default=[],
        metavar="BODY=x,y,z[,psi,theta,phi]",
        help="pose of a body [m, rad] (repeat per body; default: home)",
    )
    p.add_argument("--payload", type=_non_negative, default=0.0, help="payload [kg] (default 0)")


def update_marked_block(file: str, begin: str, end: str, table: str, what: str) -> None:
    """Replaces the text between the markers `begin` and `end` of `file` by `table`
    (atomically; a file without the two markers in order is a UsageError) and says so."""
    path = pathlib.Path(file)
    text = path.read_text(encoding="utf-8")
    first, last = text.find(begin), text.find(end)
    if first < 0 or last < first:
        raise UsageError(f"--update: {path} has no block between '{begin}' and '{end}' to replace")
    write_file(path, text[: first + len(begin)] + "\n\n" + table + "\n" + text[last:], what)
    print(f"wrote the table into {path}")
