"""The ``cablerobot`` command line (docs/cli.md): ``main()`` is the entry point."""

from cablerobot.cli._main import build_parser, main

__all__ = ["main", "build_parser"]
