"""The package's import graph, read from the source with ``ast`` (issue 23, "What must show"):
no import cycle, no module importing from the face of a package it is inside (``from
cablerobot import load_robot`` in a module of cablerobot), and imports inside functions only
for the optional or heavy third-party libraries of an explicit list (and in the deprecated
aliases)."""

from __future__ import annotations

import ast
import pathlib
import sys
from dataclasses import dataclass, field
from typing import Dict, Iterator, List, Optional, Set, Tuple

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[2] / "python" / "cablerobot"

# Libraries a module may import inside a function (loaded only by what uses them: plotting,
# distributed execution, environments, optimisers, file formats, progress bars).
LAZY_ALLOWED = {
    "matplotlib",
    "mpl_toolkits",
    "plotly",
    "dask",
    "distributed",
    "gymnasium",
    "scipy",
    "cma",
    "tomli_w",
    "pandas",
    "SALib",
    "tqdm",
    "toppra",
    "PIL",
}
# The deprecated aliases of moved modules (CHANGELOG.md): they import their target lazily.
SHIMS = {"cablerobot.studies", "cablerobot.figures", "cablerobot.controller_study"}


@dataclass
class Module:
    name: str
    path: pathlib.Path
    is_package: bool
    top: List[Tuple[int, str, Optional[str]]] = field(default_factory=list)  # line, module, name
    nested: List[Tuple[int, str]] = field(default_factory=list)  # line, imported module


def _name(path: pathlib.Path, root: pathlib.Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _resolve(module: Module, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.name.split(".")
    if not module.is_package:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _statements(body: List[ast.stmt]) -> Iterator[ast.stmt]:
    """The module-level statements, into if/try/with blocks (not TYPE_CHECKING ones)."""
    for node in body:
        if isinstance(node, ast.If):
            if _is_type_checking(node):
                continue
            yield from _statements(node.body)
            yield from _statements(node.orelse)
        elif isinstance(node, ast.Try):
            for block in (node.body, node.orelse, node.finalbody):
                yield from _statements(block)
            for handler in node.handlers:
                yield from _statements(handler.body)
        elif isinstance(node, ast.With):
            yield from _statements(node.body)
        else:
            yield node


def read_package(root: pathlib.Path = PACKAGE) -> Dict[str, Module]:
    """Every module of the package at `root` with its module-level imports and the modules
    it imports inside functions or classes."""
    modules: Dict[str, Module] = {}
    for path in sorted(root.rglob("*.py")):
        name = _name(path, root)
        modules[name] = Module(name, path, path.name == "__init__.py")
    for stub in sorted(root.rglob("*.pyi")):  # an extension module (its stub): no imports
        if not stub.with_suffix(".py").exists():
            extension = Module(_name(stub, root), stub, False)
            modules[extension.name] = extension
    for module in modules.values():
        if module.path.suffix == ".pyi":
            continue
        tree = ast.parse(module.path.read_text(encoding="utf-8"), str(module.path))
        top_ids: Set[int] = set()
        for node in _statements(tree.body):
            if isinstance(node, ast.Import):
                top_ids.add(id(node))
                module.top += [(node.lineno, a.name, None) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                top_ids.add(id(node))
                target = _resolve(module, node)
                module.top += [(node.lineno, target, a.name) for a in node.names]
        type_checking: Set[int] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and _is_type_checking(node):
                type_checking.update(id(n) for n in ast.walk(node))
        for node in ast.walk(tree):
            if id(node) in top_ids or id(node) in type_checking:
                continue
            if isinstance(node, ast.Import):
                module.nested += [(node.lineno, a.name) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                module.nested.append((node.lineno, _resolve(module, node)))
    return modules


def import_edges(modules: Dict[str, Module]) -> Dict[str, Set[str]]:
    """Module -> the package modules importing it runs at import time (a ``from P import
    m`` of a submodule m imports P.m; importing P.m runs P's ``__init__`` first)."""
    edges: Dict[str, Set[str]] = {name: set() for name in modules}
    for module in modules.values():
        for _, target, name in module.top:
            if name is not None and f"{target}.{name}" in modules:
                target = f"{target}.{name}"
            parts = target.split(".")
            for k in range(1, len(parts) + 1):
                prefix = ".".join(parts[:k])
                if prefix in modules and prefix != module.name:
                    # the module's own ancestors are already importing when it runs
                    if not module.name.startswith(prefix + "."):
                        edges[module.name].add(prefix)
    return edges


def cycles(edges: Dict[str, Set[str]]) -> List[List[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: Dict[str, int] = {}
    low: Dict[str, int] = {}
    stack: List[str] = []
    on_stack: Set[str] = set()
    found: List[List[str]] = []
    counter = [0]
    sys.setrecursionlimit(max(10000, sys.getrecursionlimit()))

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return found


def face_imports(modules: Dict[str, Module]) -> List[str]:
    """``from P import X`` (or ``import P`` then P.X) in a module inside package P where X
    is not a module: the module takes a library name from the package's face."""
    bad = []
    for module in modules.values():
        for line, target, name in module.top:
            inside = module.name.startswith(target + ".") and modules.get(target, None)
            if not inside or not modules[target].is_package:
                continue
            if name is None:  # `import cablerobot` in one of its modules
                bad.append(f"{module.name}:{line}: import {target}")
            elif f"{target}.{name}" not in modules:
                bad.append(f"{module.name}:{line}: from {target} import {name}")
    return bad


def nested_imports(modules: Dict[str, Module]) -> List[str]:
    """Imports inside functions or classes of anything but the libraries of LAZY_ALLOWED."""
    bad = []
    for module in modules.values():
        if module.name in SHIMS:
            continue
        for line, target in module.nested:
            if target.split(".")[0] not in LAZY_ALLOWED:
                bad.append(f"{module.name}:{line}: import {target} inside a function")
    return bad


def test_the_package_is_read():
    modules = read_package()
    # the reader sees the package's layers (a wrong root would find nothing and pass)
    for name in ("cablerobot", "cablerobot.model", "cablerobot.cli", "cablerobot.paper.studies"):
        assert name in modules
    assert any(m.top for m in modules.values())


def test_no_import_cycle():
    found = cycles(import_edges(read_package()))
    assert not found, "import cycles: " + "; ".join(" <-> ".join(c) for c in found)


def test_no_module_imports_from_the_face_of_its_package():
    bad = face_imports(read_package())
    assert not bad, "\n".join(bad)


def test_imports_inside_functions_only_for_optional_libraries():
    bad = nested_imports(read_package())
    assert not bad, f"{len(bad)} imports inside functions:\n" + "\n".join(bad)


# The checks themselves, on small packages written here: each must fail when its rule is broken.
def _package(tmp_path: pathlib.Path, files: Dict[str, str]) -> Dict[str, Module]:
    root = tmp_path / "pkg"
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return read_package(root)


def test_a_cycle_is_found(tmp_path):
    modules = _package(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": "from pkg.b import f\n",
            "b.py": "import pkg.c\n",
            "c.py": "from pkg import a\n",
            "d.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import pkg.a\n",
        },
    )
    assert cycles(import_edges(modules)) == [["pkg.a", "pkg.b", "pkg.c"]]
    # a cycle through a package's __init__ (importing pkg.sub.x runs pkg.sub first)
    modules = _package(
        tmp_path / "two",
        {
            "__init__.py": "",
            "sub/__init__.py": "from pkg.sub.x import g\n",
            "sub/x.py": "import pkg.y\n",
            "y.py": "from pkg.sub.z import h\n",
            "sub/z.py": "",
        },
    )
    assert cycles(import_edges(modules)) == [["pkg.sub", "pkg.sub.x", "pkg.y"]]


def test_a_face_import_and_a_nested_import_are_found(tmp_path):
    modules = _package(
        tmp_path,
        {
            "__init__.py": "from pkg.a import f\n",
            "a.py": "def f():\n    import matplotlib\n    from pkg import b\n",
            "b.py": "from pkg import f\nfrom . import a\n",
        },
    )
    assert face_imports(modules) == ["pkg.b:1: from pkg import f"]
    assert nested_imports(modules) == ["pkg.a:3: import pkg inside a function"]


@pytest.mark.parametrize("name", sorted(SHIMS))
def test_the_shims_exist(name):
    assert name in read_package()
