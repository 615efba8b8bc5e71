"""The package's face (python/cablerobot/__init__.py): what `dir(cablerobot)` and
`from cablerobot import *` give is exactly the documented API, `__all__` (issue 22, H24:
`annotations`, bound by `from __future__ import annotations`, was a public name)."""

from __future__ import annotations

import importlib

import cablerobot


def _public(names: list[str]) -> set[str]:
    return {name for name in names if not (name.startswith("__") and name.endswith("__"))}


def test_dir_is_the_api() -> None:
    assert "annotations" not in dir(cablerobot)
    assert _public(dir(cablerobot)) == _public(cablerobot.__all__)
    assert len(set(cablerobot.__all__)) == len(cablerobot.__all__)  # no name twice


def test_every_api_name_resolves_and_star_import_gives_only_the_api() -> None:
    for name in cablerobot.__all__:
        assert getattr(cablerobot, name) is not None, name
    namespace: dict[str, object] = {}
    exec("from cablerobot import *", namespace)  # noqa: S102 - the star import itself
    assert _public(list(namespace)) == _public(cablerobot.__all__)


def test_submodules_stay_importable_but_are_not_listed() -> None:
    studies = importlib.import_module("cablerobot.paper.studies")  # binds cablerobot.paper.studies
    assert cablerobot.paper.studies is studies
    assert "studies" not in dir(cablerobot) and "dlcc" not in dir(cablerobot)
    assert not any(name.startswith("_") and not name.startswith("__") for name in dir(cablerobot))
