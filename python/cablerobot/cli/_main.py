"""The ``cablerobot`` command line::

    cablerobot check ROBOT [--payload KG] [--json]
    cablerobot simulate [--robot R] [--controller C] [--payload KG] [--model-payload KG]
                        [path and timing options] [--out FILE.npz|FILE.csv] [--json]
    cablerobot dlcc [--robot R] [--controller C] [--unknown-payload | --model-payload KG]
                    [--constraints LIST] [--max-error M] [--tolerance KG] ... [--json] [--quiet]
    cablerobot paper --out DIR [--jobs N] [--only STUDY,...] [--quiet]
    cablerobot workspace ROBOT --slice z=VALUE [--range x=LO:HI ...] --out DIR
    cablerobot import caspr BODIES.xml CABLES.xml --out ROBOT.toml
    cablerobot show ROBOT [--pose BODY=x,y,z[,psi,theta,phi]] [--payload KG] --out FILE.png|FILE.html
    cablerobot animate RUN.npz|RUN.csv [--robot R] --out FILE.mp4|FILE.gif|FILE.html [--fps F]
    cablerobot calibrate ROBOT DATA.csv --params FILE --out calibrated.toml (and plan, simulate)
    cablerobot modes ROBOT [--pose BODY=x,y,z[,psi,theta,phi]] [--payload KG] [--ea N] [--out FIG]

Without options ``simulate`` and ``dlcc`` use the paper's section 7 path (C on the 5 cm
circle at z = -0.45 m, 20 s) with the middle platform B fixed 0.20 m below A, and SDRE.
Exit codes: 0 success; 1 a run failed or (``check``) the robot is not statically feasible at
home; 2 bad arguments or a bad robot file (one line on stderr).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
import threading
from typing import Any, Dict, List, Optional, Sequence

from cablerobot._core import __version__
from cablerobot.cli._common import COMMAND_HELP, UsageError, _Parser, _print_json
from cablerobot.errors import OutputError

__all__ = ["main", "build_parser", "COMMANDS"]

#: Each command and the module of cablerobot.cli that registers (``register(subparsers)``)
#: and runs it (``run(args)``), in the order ``cablerobot --help`` lists them. A command's
#: module is imported only when that command runs (or when the whole parser is built).
COMMANDS: Dict[str, str] = {
    "check": "check",
    "pulley-errors": "pulley_errors",
    "pulley-study": "pulley_study",
    "simulate": "simulate",
    "dlcc": "dlcc",
    "paper": "paper",
    "workspace": "workspace",
    "import": "caspr_import",
    "show": "viz",
    "animate": "viz",
    "optimize": "optimize",
    "retime": "retime",
    "front": "retime",
    "study": "study",
    "calibrate": "calibrate",
    "modes": "modes",
    "sag": "sag",
}


def _module(command: str) -> Any:
    return importlib.import_module(f"cablerobot.cli.{COMMANDS[command]}")


def build_parser(
    command: Optional[str] = None, *, listing_only: bool = False
) -> argparse.ArgumentParser:
    """The argparse parser of ``cablerobot`` (exposed for docs and tests): every command's
    options; with `command`, only that command's; with `listing_only`, none (the commands
    listed by name and help, for ``cablerobot --help``). The modules of the commands left out
    are not imported, so ``cablerobot --help`` and a command's start stay cheap."""
    parser = _Parser(
        prog="cablerobot",
        description="Model, control and rate multi-stage cable-driven parallel robots.",
    )
    parser.add_argument("--version", action="version", version=f"cablerobot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    registered: List[str] = []
    for name, module in COMMANDS.items():
        if module in registered:
            continue
        if not listing_only and (command is None or COMMANDS.get(command) == module):
            _module(name).register(sub)
            registered.append(module)
        else:
            sub.add_parser(name, help=COMMAND_HELP[name])
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of ``cablerobot``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    known = bool(argv) and argv[0] in COMMANDS
    parser = build_parser(argv[0] if known else None, listing_only=not known)
    args = parser.parse_args(argv)
    prog = f"cablerobot {args.command}"
    try:
        return int(_module(args.command).run(args))
    except BaseException as exc:  # every failure: one line (JSON with --json), an exit code
        return _fail(prog, args, exc)


def _exit_code(exc: BaseException) -> int:
    """The exit code of a failure (docs/bad-input.md): 2 bad input (arguments, files that
    cannot be read or written), 1 a numerical failure or another OS error, 130 Ctrl-C."""
    if isinstance(exc, KeyboardInterrupt):
        return 130
    if isinstance(exc, (UsageError, ValueError, OutputError)):
        return 2
    if isinstance(exc, (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError)):
        return 2
    return 1


def _fail(prog: str, args: Any, exc: BaseException) -> int:
    if isinstance(exc, SystemExit):
        raise exc
    if isinstance(exc, BrokenPipeError):
        # the reader went away (e.g. `| head`): no traceback; silence the final flush too
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    if not isinstance(exc, (Exception, KeyboardInterrupt)):
        raise exc
    code = _exit_code(exc)
    message = " ".join(str(exc).split())
    if isinstance(exc, KeyboardInterrupt):
        saved = getattr(exc, "saved", None)
        kept = getattr(exc, "kept", None)  # what the command kept, in its own words
        line = "interrupted" + (f" (finished jobs kept in {saved})" if saved else "")
        line += f" ({kept})" if kept else ""
    elif code == 2:
        line = f"error: {message}"
    else:
        line = f"failed: {type(exc).__name__}: {message}"
    if getattr(args, "json", False):
        # --json: stdout always carries one JSON object, also on failure.
        with contextlib.suppress(OSError):
            _print_json({"error": {"type": type(exc).__name__, "message": line, "exit_code": code}})
    with contextlib.suppress(OSError):
        print(f"{prog}: {line}", file=sys.stderr)
        sys.stderr.flush()
        sys.stdout.flush()
    if isinstance(exc, KeyboardInterrupt) and threading.active_count() > 1:
        # Worker threads still running C++ jobs (paper --jobs 2) cannot be interrupted and
        # the interpreter would wait for them at exit: leave now, what finished is saved.
        os._exit(code)
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
