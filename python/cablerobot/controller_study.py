"""Deprecated alias of :mod:`cablerobot.paper.controller_comparison` for one release (CHANGELOG.md)."""

from cablerobot._deprecated import alias

__getattr__, __dir__ = alias(__name__, "cablerobot.paper.controller_comparison")
