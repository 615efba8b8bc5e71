"""The package's face (python/cablerobot/__init__.py): what `dir(cablerobot)` and
`from cablerobot import *` give is exactly the documented API, `__all__` (issue 22, H24:
`annotations`, bound by `from __future__ import annotations`, was a public name)."""

from __future__ import annotations

import importlib
import subprocess
import sys

import cablerobot
import pytest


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


@pytest.mark.parametrize(
    ("old", "new", "name"),
    [
        ("cablerobot.studies", "cablerobot.paper.studies", "run_paper"),
        ("cablerobot.figures", "cablerobot.paper.figures", "save_figure"),
        ("cablerobot.controller_study", "cablerobot.paper.controller_comparison", "VARIANTS"),
    ],
)
def test_a_moved_modules_old_path_warns_and_forwards(old: str, new: str, name: str) -> None:
    sys.modules.pop(old, None)  # a fresh import, which warns
    with pytest.warns(DeprecationWarning, match=new):
        module = importlib.import_module(old)
    assert getattr(module, name) is getattr(importlib.import_module(new), name)
    assert name in dir(module)


def test_the_optimize_modules_old_names_warn_and_forward() -> None:
    from cablerobot.optimize.search import optimize_middle_path as new

    with pytest.warns(DeprecationWarning, match="cablerobot.optimize.search.optimize_middle_path"):
        from cablerobot.optimize import optimize_middle_path
    assert optimize_middle_path is new
    with pytest.raises(AttributeError, match="no_such_name"):
        importlib.import_module("cablerobot.optimize").no_such_name  # noqa: B018


@pytest.mark.system
def test_import_cablerobot_loads_no_library_module() -> None:
    # the face is lazy (PEP 562): a fresh interpreter imports neither numpy nor the C++ core
    code = "import sys, cablerobot; print(sorted(m for m in sys.modules if m.startswith(('numpy', 'cablerobot.'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
