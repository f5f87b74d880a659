"""The import structure of the package: privacy and layering, read from the source with ``ast``.

Rules (docs/CONVENTIONS.md, "Layering"):

- no module imports another module's private name (``from robolearn.x import _y`` or
  ``robolearn.x._y``); a private module (``throw/_engine.py``) may be imported by its own
  package only;
- core -> models/simulation -> algorithms -> report -> CLI: the core modules import none of
  the later layers, nothing outside ``robolearn/cli`` imports ``robolearn.cli``, and only
  report modules (``<strand>/report.py``, ``robolearn/report.py``, ``robolearn/reproduce.py``)
  import a report module;
- no import circle: the graph of every ``robolearn`` import (function-level ones included, and
  the package ``__init__`` an import runs) has no cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent / "robolearn"

#: Modules that depend on nothing above them (errors, files, validation, figures, data, maths).
CORE = ("errors", "io", "validate", "manifest", "progress", "figures", "assets", "mjcf", "urdf",
        "mjconstraints", "mjwarn", "numparse", "table", "dataset", "logs", "dmp", "mdp", "settings", "stats",
        "lazy")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {_module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def _package(module: str) -> str:
    """The package a module belongs to (itself for a package's ``__init__``)."""
    path = MODULES[module]
    return module if path.name == "__init__.py" else module.rpartition(".")[0]


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    base = _package(module).split(".")
    base = base[: len(base) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _source(module: str) -> str:
    return MODULES[module].read_text(encoding="utf-8")


def _imports(module: str, source: str) -> list[tuple[int, str, str | None]]:
    """``(line, imported module, imported name or None)`` for every robolearn import of a module."""
    tree = ast.parse(source)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name, None) for a in node.names if a.name.startswith("robolearn")]
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, node)
            if target.split(".")[0] == "robolearn":
                for a in node.names:
                    sub = f"{target}.{a.name}"
                    # ``from robolearn.throw import scoring`` imports a module, not a name
                    out.append((node.lineno, sub, None) if sub in MODULES else (node.lineno, target, a.name))
    return out


def _dotted(node: ast.AST) -> str | None:
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return None


def _is_private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def _private_module_owner(target: str) -> str | None:
    """The package a private module belongs to, for ``robolearn.throw._engine`` -> ``robolearn.throw``."""
    parts = target.split(".")
    for i, part in enumerate(parts):
        if _is_private(part):
            return ".".join(parts[:i])
    return None


def _inside(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def test_the_package_has_modules():
    assert {"robolearn.validate", "robolearn.throw._engine", "robolearn.cli"} <= set(MODULES)


def private_violations(module: str, source: str) -> list[str]:
    """Imports of another module's private names or of another package's private module."""
    bad = []
    where = MODULES[module].relative_to(ROOT.parent)
    for line, target, name in _imports(module, source):
        owner = _private_module_owner(target)
        if owner is not None and not _inside(module, owner):
            bad.append(f"{where}:{line} imports the private module {target}")
        if name is not None and _is_private(name) and target != module:
            bad.append(f"{where}:{line} imports {target}.{name}")
    # attribute use: robolearn.x._y, or an imported module's alias followed by ._y
    tree = ast.parse(source)
    aliases = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            target = _resolve(module, node)
            for a in node.names:
                if f"{target}.{a.name}" in MODULES:
                    aliases[a.asname or a.name] = f"{target}.{a.name}"
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("robolearn"):
                    # ``import robolearn.x`` binds ``robolearn``; ``import robolearn.x as y`` binds y
                    aliases[a.asname] = a.name if a.asname else None
                    if not a.asname:
                        aliases["robolearn"] = "robolearn"
    aliases.pop(None, None)
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _is_private(node.attr):
            base = _dotted(node.value)
            if base is None:
                continue
            head, _, rest = base.partition(".")
            if head not in aliases:
                continue
            target = f"{aliases[head]}.{rest}" if rest else aliases[head]
            if target in MODULES and target != module:
                bad.append(f"{where}:{node.lineno} uses {target}.{node.attr}")
    return bad


def test_no_module_imports_another_modules_private_name():
    bad = [b for module in MODULES for b in private_violations(module, _source(module))]
    assert not bad, "\n".join(bad)


def test_the_privacy_check_finds_each_kind_of_violation():
    m = "robolearn.exploration.compare"
    assert private_violations(m, "from robolearn.mdp import _check_policy\n")
    assert private_violations(m, "from robolearn.throw._engine import RolloutEngine\n")
    assert private_violations(m, "from ..throw import _engine\n")
    assert private_violations(m, "import robolearn.mdp\nrobolearn.mdp._check_policy(1)\n")
    assert private_violations(m, "from robolearn import mdp\nmdp._check_policy(1)\n")
    assert private_violations(m, "import robolearn.mdp as M\nM._x\n")
    # a package's own private module, public names and dunders are fine
    assert not private_violations("robolearn.throw.env", "from robolearn.throw._engine import Engine\n")
    assert not private_violations(m, "from robolearn import __version__, mdp\nmdp.solve\n")


def _layer_violations(module: str, forbidden, source: str | None = None) -> list[str]:
    src = _source(module) if source is None else source
    return [f"{MODULES[module].relative_to(ROOT.parent)}:{line} imports {target}"
            for line, target, _ in _imports(module, src) if forbidden(target)]


def _is_report(module: str) -> bool:
    return module.rpartition(".")[2] in ("report", "reproduce") and module != "robolearn.cli.reproduce"


def _not_core(target: str) -> bool:
    return target != "robolearn" and not any(_inside(target, f"robolearn.{c}") for c in CORE)


@pytest.mark.parametrize("core", CORE)
def test_core_imports_only_core(core):
    bad = _layer_violations(f"robolearn.{core}", _not_core)
    assert not bad, "\n".join(bad)


def test_the_layer_checks_find_violations():
    assert _layer_violations("robolearn.dmp", _not_core, "from robolearn.throw import ThrowEnv\n")
    assert _layer_violations("robolearn.mdp", _not_core, "def f():\n    import robolearn.gridworld\n")
    assert not _layer_violations("robolearn.mdp", _not_core, "from robolearn import validate, __version__\n")
    assert _is_report("robolearn.gridworld.report") and _is_report("robolearn.reproduce")
    assert not _is_report("robolearn.cli.reproduce") and not _is_report("robolearn.gridworld.solver")


#: The models and simulation layer, and what it must not import (the algorithms and above).
SIMULATION = ("robolearn.simulate", "robolearn.throw", "robolearn.spinbot.model",
              "robolearn.spinbot.simulate")
ABOVE_SIMULATION = ("robolearn.identification", "robolearn.gridworld", "robolearn.policy_search",
                    "robolearn.exploration", "robolearn.spinbot.sheet", "robolearn.spinbot.evaluate",
                    "robolearn.report", "robolearn.reproduce", "robolearn.cli")


@pytest.mark.parametrize("module", [m for m in MODULES if any(_inside(m, s) for s in SIMULATION)])
def test_simulation_imports_no_algorithm(module):
    bad = _layer_violations(module, lambda t: t == "robolearn.spinbot" or any(
        _inside(t, a) for a in ABOVE_SIMULATION) or t.endswith(".report"))
    assert not bad, "\n".join(bad)


def test_only_the_cli_imports_the_cli():
    bad = []
    for module in MODULES:
        if not _inside(module, "robolearn.cli") and module != "robolearn.__main__":
            bad += _layer_violations(module, lambda t: _inside(t, "robolearn.cli"))
    assert not bad, "\n".join(bad)


def test_only_report_modules_import_report_modules():
    bad = []
    for module in MODULES:
        if _inside(module, "robolearn.cli") or _is_report(module):
            continue
        bad += _layer_violations(module, lambda t: t in MODULES and _is_report(t))
    assert not bad, "\n".join(bad)


def import_graph(sources: dict[str, str] | None = None) -> dict[str, set[str]]:
    """Module -> the ``robolearn`` modules it imports, anywhere in its source.

    Importing ``robolearn.a.b`` also runs the package ``robolearn.a`` (its ``__init__``),
    unless the importer is inside that package already (then it is being imported). A
    name import ``from robolearn.a.b import f`` is an edge to ``robolearn.a.b``.
    ``sources`` replaces the source of some modules (to show the check at work).
    """
    sources = sources or {}
    graph: dict[str, set[str]] = {m: set() for m in MODULES}
    for module in MODULES:
        for _, target, _ in _imports(module, sources.get(module) or _source(module)):
            while target and target not in MODULES:
                target = target.rpartition(".")[0]
            if not target or target == module:
                continue
            graph[module].add(target)
            parts = target.split(".")
            graph[module] |= {p for p in (".".join(parts[:i]) for i in range(1, len(parts)))
                              if p in MODULES and not _inside(module, p)}
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[set[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    comp = set()
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.add(w)
                        if w == node:
                            break
                    if len(comp) > 1:
                        out.append(comp)
            elif child not in index:
                index[child] = low[child] = len(index)
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph[child]))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return out


def test_no_import_cycle():
    assert import_cycles(import_graph()) == []


def test_the_cycle_check_finds_cycles():
    direct = {"robolearn.identification.base": "from robolearn.spinbot.sheet import SheetLS\n"}
    assert {"robolearn.identification.base", "robolearn.spinbot.sheet"} in import_cycles(
        import_graph(direct))
    # an eager package __init__ closes a circle: identify imports spinbot.sheet, which runs
    # robolearn/spinbot/__init__.py first
    eager = {"robolearn.spinbot": "from robolearn.identification.pipeline import identify\n"}
    assert {"robolearn.spinbot", "robolearn.identification.pipeline"} in import_cycles(import_graph(eager))
    # a function-level import counts as much as a top-level one
    lazy = {"robolearn.identification.metrics": "def f():\n    from robolearn.identification import base\n"}
    assert {"robolearn.identification.metrics", "robolearn.identification.base"} in import_cycles(
        import_graph(lazy))
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert import_cycles(g) == [{"a", "b", "c"}] and import_cycles({"a": {"b"}, "b": set()}) == []
