"""Sphinx configuration of the documentation site (built by ``bash scripts/docs.sh`` into
build/docs, warnings as errors, nitpicky cross-references).

The user guide is the Markdown pages of this folder (MyST), the API reference is generated
from the docstrings of the public modules (autosummary, ``api.rst``), and the gallery is the
scripts of examples/gallery, run at every build (sphinx-gallery).
"""

from __future__ import annotations

import sys
from pathlib import Path

import cablerobot

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs"))

project = "cablerobot"
author = "the cablerobot authors"
copyright = "the cablerobot authors"
version = release = cablerobot.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = [
    "_build",
    "uncertainty/*/report.md",  # generated study reports, shown as figures in the pages
    "gallery/*.md5",
    "gallery/*.py",
    "gallery/*.ipynb",
    "gallery/*.zip",
]

# MyST: heading anchors for the pages' #links; the pages' ```python blocks are not run.
myst_heading_anchors = 4
myst_enable_extensions = ["dollarmath"]

# API reference: one page per public module and object; the docstrings are NumPy style.
autosummary_generate = True
autosummary_imported_members = False
# Each object is documented once, in the module that defines it ("ignore-module-all": the
# packages cablerobot, cablerobot.study and cablerobot.viz re-export; api.rst lists the main
# re-exports with links, and _resolve_reexport below lets `cablerobot.simulate` etc. resolve).
autodoc_default_options = {"members": True, "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the NumPy sections carry the types and units
autodoc_class_signature = "separated"
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_param = False
napoleon_use_rtype = False
# "Attributes" like "Parameters": a field list whose informal types ("ndarray (N, m)") are text
napoleon_custom_sections = [("Attributes", "params_style")]
napoleon_preprocess_types = False

# Nitpicky: every cross-reference must resolve. Third-party and informal types named in the
# docstrings' type fields are not documented here (no intersphinx: the build is offline).
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(np|numpy|npt|pd|pandas|plt|matplotlib|plotly|dask|scipy|distributed)(\..*)?"),
    (r"py:.*", r"(cablerobot\.)?_core(\..*)?"),
    (r"py:class", r"pybind11_builtins\..*"),  # the base of the bound C++ classes
    (
        r"py:.*",
        r"(str|int|float|bool|bytes|dict|list|tuple|set|None|object|callable|Callable|Any|Path|os\.PathLike|optional|array_like|sequence|mapping)",
    ),
]

# The gallery: every script runs at each build, its figures are shown.
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples" / "gallery"),
    "gallery_dirs": "gallery",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "matplotlib_animations": False,
    "reset_modules": ("matplotlib",),
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
}

html_theme = "pydata_sphinx_theme"
html_title = "cablerobot"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
}
html_static_path: list[str] = []
html_show_sourcelink = False


_CORE_CLASSES: set[str] = set()  # full names of the bound C++ classes, as documented


def _public_home_of_core_objects() -> None:
    """The bound C++ classes and exceptions (``cablerobot._core``, private) are documented in
    the public module that exports them: cablerobot.errors for the exceptions, else the first
    module (cablerobot.care for the CARE's value classes). Only this build's process sees it."""
    import importlib
    import pkgutil

    from cablerobot import _core

    modules = ["cablerobot.errors"] + sorted(
        f"cablerobot.{m.name}"
        for m in pkgutil.walk_packages(cablerobot.__path__)
        if not any(part.startswith("_") for part in m.name.split("."))
    )
    for name in modules:
        module = importlib.import_module(name)
        for attr in dir(module):
            obj = getattr(module, attr)
            if not attr.startswith("_") and getattr(obj, "__module__", None) == "cablerobot._core":
                if getattr(_core, attr, None) is obj:
                    obj.__module__ = name
                    _CORE_CLASSES.add(f"{name}.{attr}")


_public_home_of_core_objects()


def _write_reexports() -> None:
    """docs/api/reexports.inc: the names `import cablerobot` gives, linked to their modules."""
    lines = [".. autosummary::", ""]
    for name in cablerobot.__all__:
        obj = getattr(cablerobot, name)
        home = getattr(obj, "__module__", "")
        if name.startswith("_") or not home.startswith("cablerobot."):
            continue
        lines.append(f"   ~{home}.{name}")
    out = ROOT / "docs" / "api" / "reexports.inc"
    out.parent.mkdir(exist_ok=True)
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")


_write_reexports()


def _resolve_reexport(app, env, node, contnode):  # type: ignore[no-untyped-def]
    """`cablerobot.NAME` (and `cablerobot.NAME.member`) for a name the package re-exports
    resolves to the object's documentation in its module."""
    if node.get("refdomain") != "py":
        return None
    target = str(node.get("reftarget", ""))
    if not target.startswith("cablerobot.") and node.get("py:module") in (None, "cablerobot"):
        target = f"cablerobot.{target}"  # a short name outside a module (the re-export table)
    if not target.startswith("cablerobot."):
        return None
    first, _, rest = target[len("cablerobot.") :].partition(".")
    if first not in cablerobot.__all__:
        return None
    home = getattr(getattr(cablerobot, first), "__module__", "")
    if not home.startswith("cablerobot."):
        return None
    new = f"{home}.{first}" + (f".{rest}" if rest else "")
    domain = env.get_domain("py")
    return domain.resolve_xref(
        env, node["refdoc"], app.builder, node["reftype"], new, node, contnode
    )


def _plain_text_of_core_fields(app, what, name, obj, options, lines):  # type: ignore[no-untyped-def]
    """The field descriptions of the bound C++ classes come from the C++ headers as plain text:
    ``|x|`` there is an absolute value (not a reST substitution) and ``a > b: text`` is not
    napoleon's ``type: description`` of an attribute. Runs before napoleon."""
    if name.rsplit(".", 1)[0] not in _CORE_CLASSES:
        return
    lines[:] = [line.replace("|", "\\|") for line in lines]
    if what in ("attribute", "property") and lines and ": " in lines[0]:
        lines[0] = lines[0].replace(": ", " -- ", 1)


def setup(app):  # type: ignore[no-untyped-def]
    app.connect("missing-reference", _resolve_reexport)
    app.connect("autodoc-process-docstring", _plain_text_of_core_fields, priority=400)
