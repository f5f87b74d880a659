"""Package names loaded on first use (PEP 562), so that importing a strand stays light.

A strand's ``__init__`` names, per submodule, the public names it defines, and binds
the two module hooks and the ``__all__`` this returns::

    __getattr__, __dir__, __all__ = lazy.exports(__name__, {
        "tracking": ("simulate",),
        "noise": ("Noise",),
    })

``import robolearn.<strand>`` then runs no submodule (no MuJoCo, SciPy, scikit-learn,
cvxpy or Matplotlib); ``robolearn.<strand>.name`` or ``from robolearn.<strand> import
name`` imports the one submodule it needs. A name must not be also the name of a
submodule: the import system binds a loaded submodule to its package, replacing the
name, so :func:`exports` refuses it (name the function apart from its module).
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping, Sequence

__all__ = ["exports"]


def exports(package: str, names: Mapping[str, Sequence[str]]) -> tuple[Callable, Callable, list[str]]:
    """The ``__getattr__``, ``__dir__`` and ``__all__`` of ``package`` for ``names``.

    ``names`` maps each submodule (relative to ``package``) to the public names it
    defines; a loaded name is bound on the package, so each is looked up once.
    """
    where = {name: sub for sub, subnames in names.items() for name in subnames}
    # a package attribute named like a submodule would become the submodule once the import
    # system binds it (``from pkg import f`` then returns a module): name the function apart
    shadowed = sorted(set(where) & set(names))
    if shadowed:
        raise ValueError(f"{package}: public names {shadowed} are also submodule names")

    def __getattr__(name: str):
        if name in where:
            value = getattr(importlib.import_module(f"{package}.{where[name]}"), name)
            setattr(sys.modules[package], name, value)
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(where))

    return __getattr__, __dir__, sorted(where)
