"""``cablerobot optimize middle-path|design|controller`` (docs/optimize.md, docs/tuning.md):
the options; the searches are :mod:`cablerobot.optimize.search` and :mod:`cablerobot.tune`,
the reports :mod:`cablerobot.optimize.reports` and :mod:`cablerobot.optimize.tuning`."""

from __future__ import annotations

import argparse
import json
from typing import Any, Tuple

from cablerobot._outputs import jsonable
from cablerobot.cli._common import COMMAND_HELP, _finite
from cablerobot.optimize.reports import Finding, design_report, middle_path_report
from cablerobot.optimize.tuning import run_controller

__all__ = ["register", "run", "SEED_MAX"]


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


SEED_MAX = 2**32 - 1  # numpy's seed range; CMA-ES takes seed 0 for "from the clock"


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if not 1 <= value <= SEED_MAX:
        raise argparse.ArgumentTypeError(
            f"expected an integer from 1 to {SEED_MAX} (0 would seed CMA-ES from the clock), "
            f"got {text!r}"
        )
    return value


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--robot", default="dual_stage", metavar="ROBOT", help="built-in name or robot file"
    )
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument(
        "--seed", type=_seed, default=1, help=f"CMA-ES seed, 1 to {SEED_MAX} (default 1)"
    )
    p.add_argument(
        "--max-evaluations",
        type=_positive_int,
        default=1500,
        help="candidates rated at most (default 1500)",
    )
    p.add_argument(
        "--workers", type=_positive_int, default=2, help="processes rating candidates (default 2)"
    )
    p.add_argument(
        "--min-height",
        type=_finite,
        default=0.05,
        help="B's lowest allowed height above C [m] (default 0.05)",
    )
    p.add_argument(
        "--no-verify",
        action="store_true",
        help="skip the closed-loop DLCC of the optimum (and of the references)",
    )
    p.add_argument("--rotation", action="store_true", help="C's path with psi_C (Eqs. 29-30)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quiet", action="store_true", help="no progress output")


def register(sub: Any) -> None:
    """Adds ``optimize`` and its subcommands to the top-level subparsers `sub`."""
    p = sub.add_parser(
        "optimize",
        help=COMMAND_HELP["optimize"],
        description="Optimise B's path (middle-path) or the geometry (design) for the "
        "closed-form capacity along the paper's path (CMA-ES), then verify the optimum "
        "with the closed-loop DLCC (docs/optimize.md).",
    )
    what = p.add_subparsers(dest="optimize_what", metavar="WHAT", parser_class=type(p))
    what.required = True
    m = what.add_parser(
        "middle-path",
        help="B's path along C's (Fourier offsets in the path phase)",
        description="Optimise B's pose along the paper's path; write B's path (CSV for "
        "simulate/dlcc --middle-file and cablerobot-run), a scenario file, figures and a table.",
    )
    _common(m)
    m.add_argument(
        "--harmonics", type=int, default=1, help="Fourier harmonics per coordinate (default 1)"
    )
    d = what.add_parser(
        "design",
        help="ring radii, anchor angles and B's home height within bounds from a file",
        description="Optimise the geometry within the bounds of a TOML file; write the new "
        "robot file, figures and a table.",
    )
    _common(d)
    add_controller_parser(what)  # cablerobot optimize controller (docs/tuning.md)
    d.add_argument("--bounds", required=True, metavar="FILE", help="TOML file with [bounds]")
    d.add_argument(
        "--middle",
        choices=("fixed", "follow"),
        default="fixed",
        help="B's motion on the path: fixed at its home (default) or following C",
    )
    d.add_argument(
        "--middle-offset",
        nargs=3,
        type=_finite,
        metavar=("X", "Y", "Z"),
        default=(0.0, 0.0, -0.40),
        help="with --middle follow: B's offset (default 0 0 -0.40)",
    )


def _parameter(text: str) -> Tuple[str, float, float]:
    try:
        name, bounds = text.split("=", 1)
        low, high = (float(x) for x in bounds.split(":", 1))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected NAME=LOW:HIGH (e.g. R=0.1:1000), got {text!r}"
        ) from None
    return name.strip(), low, high


def add_controller_parser(what: Any) -> None:
    """Register ``controller`` under ``cablerobot optimize``."""
    c = what.add_parser(
        "controller",
        help="the SDRE/LQR weights that maximise the DLCC with the payload unknown, "
        "stable sampled at the control rate",
        description="Tune the controller's weights (Q per body and position/velocity, R, "
        "integral weights, estimator) for the DLCC with the payload unknown in sampled timing "
        "(CMA-ES or a grid), verify the result on the full path and on held-out noise seeds "
        "beside the hand-picked weights, and write a table and a figure (docs/tuning.md).",
    )
    c.add_argument(
        "--robot", default="dual_stage", metavar="ROBOT", help="built-in name or robot file"
    )
    c.add_argument("--out", required=True, metavar="DIR", help="output directory")
    c.add_argument("--controller", choices=("sdre", "lqr"), default="sdre")
    c.add_argument(
        "--law",
        choices=("plain", "integral", "estimator"),
        default="integral",
        help="the controller's extension: none, integral action (default) or payload estimation",
    )
    c.add_argument(
        "--param",
        type=_parameter,
        action="append",
        metavar="NAME=LOW:HIGH",
        help="a parameter and its bounds (repeat; replaces the defaults): Q, Q.position, "
        "Q.velocity, Q.<body>.position, Q.<body>.velocity, R, integral, forgetting_time, "
        "prior_weight",
    )
    c.add_argument("--rate", type=_finite, default=1000.0, help="control rate [Hz] (default 1000)")
    c.add_argument(
        "--gain-rate", type=_finite, default=100.0, help="gain updates [Hz] (default 100)"
    )
    c.add_argument(
        "--no-computation-delay",
        action="store_true",
        help="apply each torque at its own sample (default: one sample of computation delay)",
    )
    c.add_argument(
        "--measurement-delay", type=_finite, default=0.0, help="measurement delay [s] (default 0)"
    )
    c.add_argument(
        "--duration",
        type=_finite,
        default=1.0,
        help="rate candidates on the path's first DURATION s (0: all of it; default 1)",
    )
    c.add_argument("--tolerance", type=_finite, default=0.01, help="DLCC tolerance [kg]")
    c.add_argument(
        "--noise-position", type=_finite, default=1e-6, help="measurement noise [m] (default 1e-6)"
    )
    c.add_argument(
        "--noise-velocity",
        type=_finite,
        default=1e-5,
        help="measurement noise [m/s] (default 1e-5)",
    )
    c.add_argument(
        "--design-seeds",
        type=_positive_int,
        default=1,
        help="noise seeds of the tuning design, 1..N (common to every candidate; default 1)",
    )
    c.add_argument(
        "--held-out", type=_positive_int, default=2, help="held-out noise seeds (default 2)"
    )
    c.add_argument("--method", choices=("cma", "grid"), default="cma")
    c.add_argument("--grid", type=_positive_int, default=5, help="grid points per parameter")
    c.add_argument("--seed", type=_seed, default=1, help="CMA-ES seed (default 1)")
    c.add_argument(
        "--max-evaluations", type=_positive_int, default=64, help="candidates (default 64)"
    )
    c.add_argument("--popsize", type=_positive_int, default=8, help="CMA-ES population (default 8)")
    c.add_argument("--workers", type=_positive_int, default=2, help="processes (default 2)")
    c.add_argument("--no-verify", action="store_true", help="skip the full-path verification")
    c.add_argument(
        "--quick",
        action="store_true",
        help="a small case: the first 0.3 s, 16 evaluations, verification on the tuning path",
    )
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.add_argument("--quiet", action="store_true", help="no progress output")


def run(args: argparse.Namespace) -> int:
    """Run ``cablerobot optimize ...``; returns the exit code (1: no admissible candidate,
    a finding printed on stdout, as JSON with --json)."""
    if args.optimize_what == "controller":
        return run_controller(args)
    try:
        if args.optimize_what == "middle-path":
            summary = middle_path_report(
                args.out,
                args.robot,
                rotation=args.rotation,
                harmonics=args.harmonics,
                min_height=args.min_height,
                seed=args.seed,
                max_evaluations=args.max_evaluations,
                workers=args.workers,
                no_verify=args.no_verify,
                quiet=args.quiet,
                print_table=not (args.quiet or args.json),
            )
        else:
            summary = design_report(
                args.out,
                args.bounds,
                args.robot,
                rotation=args.rotation,
                middle=args.middle,
                middle_offset=tuple(args.middle_offset),
                min_height=args.min_height,
                seed=args.seed,
                max_evaluations=args.max_evaluations,
                workers=args.workers,
                no_verify=args.no_verify,
                quiet=args.quiet,
                print_table=not (args.quiet or args.json),
            )
    except Finding as finding:
        if args.json:
            print(json.dumps({"admissible": False, "finding": str(finding)}, indent=2))
        else:
            print(finding)
        return 1
    if args.json:
        print(json.dumps(jsonable(summary), indent=2, allow_nan=False))
    return 0
