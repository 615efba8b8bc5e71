"""The command line's layout (cablerobot.cli, docs/python-layout.md): one module per command,
imported only when that command runs; ``cablerobot --help`` lists every command without
importing any; the parser of one command is the same as in the whole parser."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import pytest
from cablerobot.cli import _main
from cablerobot.cli._common import COMMAND_HELP


def _subparsers(parser: argparse.ArgumentParser) -> argparse._SubParsersAction:
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))


def test_the_command_table_lists_every_command_once_with_its_help():
    full = _subparsers(_main.build_parser())
    assert list(full.choices) == list(_main.COMMANDS) == list(COMMAND_HELP)
    helps = {a.dest: a.help for a in full._choices_actions}
    assert helps == COMMAND_HELP  # each module's parser uses the table's line


def test_the_listing_is_the_full_parsers_help():
    listing = _main.build_parser(listing_only=True).format_help()
    assert listing == _main.build_parser().format_help()
    for name in _main.COMMANDS:
        assert name in listing


@pytest.mark.parametrize("command", sorted(_main.COMMANDS))
def test_a_commands_parser_is_the_same_alone(command):
    alone = _subparsers(_main.build_parser(command)).choices[command]
    whole = _subparsers(_main.build_parser()).choices[command]
    assert alone.format_help() == whole.format_help()


_PROBE = """
import json, sys
from cablerobot.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
print(json.dumps(sorted(m for m in sys.modules if m.startswith(("cablerobot", "matplotlib",
    "dask", "distributed", "pandas", "plotly", "scipy")))), file=sys.stderr)
"""


def _imported(*argv: str) -> list[str]:
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, *argv], capture_output=True, text=True, check=True
    )
    return json.loads(done.stderr.strip().splitlines()[-1])


@pytest.mark.system
def test_help_imports_no_command_module():
    modules = _imported("--help")
    commands = [m for m in modules if m.startswith("cablerobot.cli.") and m.count(".") == 2]
    assert commands == ["cablerobot.cli._common", "cablerobot.cli._main"]
    assert not any(m.split(".")[0] in ("matplotlib", "dask", "pandas", "scipy") for m in modules)


@pytest.mark.system
def test_a_command_imports_its_module_alone():
    modules = _imported("simulate", "--help")
    assert "cablerobot.cli.simulate" in modules
    others = {f"cablerobot.cli.{m}" for m in _main.COMMANDS.values()} - {"cablerobot.cli.simulate"}
    assert not others & set(modules)
    assert "matplotlib" not in modules and "dask" not in modules
