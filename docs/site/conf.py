"""Sphinx configuration of robolearn's API site (``make docs``; warnings are errors).

Built as ``sphinx-build -W -c docs/site docs build/site``: the source folder is ``docs/``,
so the pages ``docs/*.md`` (through MyST) are read where they are, next to the package's
numpy-style docstrings. One reference page per module is written at build time into
``docs/site/_api/`` (git-ignored), each an ``automodule`` of the module's ``__all__``.
"""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

import robolearn  # noqa: E402

project = "robolearn"
author = "robolearn maintainers"
version = release = robolearn.__version__
copyright = "robolearn maintainers"

extensions = ["sphinx.ext.autodoc", "sphinx.ext.mathjax", "numpydoc", "myst_parser"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
# the source folder is docs/ (the pages where they are), this folder holds the site's own files
root_doc = "site/index"
exclude_patterns = ["data", "gallery"]
html_theme = "alabaster"
html_static_path: list[str] = []

autodoc_member_order = "bysource"
autodoc_typehints = "none"  # numpydoc's Parameters sections say the types
autodoc_inherit_docstrings = False  # a base class's docstring (Gymnasium, scikit-learn) is not ours
autodoc_default_options = {"members": True, "show-inheritance": True}
numpydoc_show_class_members = False  # one entry per member (autodoc), no summary tables
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
myst_heading_anchors = 3

#: Modules that have no page: the command-line entry point runs the CLI on import.
SKIP = {"robolearn.__main__"}


def modules() -> list[str]:
    """Every module of the package, dotted, in a stable order."""
    out = []
    for path in sorted((ROOT / "robolearn").rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        name = ".".join(parts)
        if name not in SKIP and not any(p.startswith("_") and p != "__init__" for p in parts[1:]):
            out.append(name)
    return out


def _members(name: str) -> str:
    """A package's page documents the names it defines itself; what it re-exports from its
    submodules (``lazy.exports``) is documented on the submodule's page, once."""
    if not (ROOT / Path(*name.split("."))).is_dir():
        return ""
    module = importlib.import_module(name)
    own = [n for n in getattr(module, "__all__", [])
           if getattr(getattr(module, n, None), "__module__", None) == name]
    return f"   :members: {', '.join(own)}\n" if own else "   :no-members:\n"


def write_api_pages(app) -> None:
    """``_api/<module>.rst`` for every module and ``_api/index.rst`` listing them."""
    del app
    out = HERE / "_api"
    out.mkdir(exist_ok=True)
    names = modules()
    for name in names:
        text = f"{name}\n{'=' * len(name)}\n\n.. automodule:: {name}\n" + _members(name)
        page = out / f"{name}.rst"
        if not page.is_file() or page.read_text() != text:  # unchanged pages are not rebuilt
            page.write_text(text)
    index = ("API reference\n=============\n\nOne page per module; each documents the "
             "module's ``__all__``.\n\n.. toctree::\n   :maxdepth: 1\n\n"
             + "".join(f"   {name}\n" for name in names))
    (out / "index.rst").write_text(index)
    for stale in set(out.glob("robolearn*.rst")) - {out / f"{n}.rst" for n in names}:
        stale.unlink()


def skip_member(app, what, name, obj, skip, options):
    """Leave out scikit-learn's generated metadata-routing methods (``set_fit_request`` ...)."""
    del app, what, obj, options
    return True if name.startswith("set_") and name.endswith("_request") else skip


def setup(app):
    app.connect("builder-inited", write_api_pages)
    app.connect("autodoc-skip-member", skip_member)
