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
submodule; where it is (a function named like its module), the package attribute stays
the function even after the import system binds the loaded submodule to the package.
"""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Callable, Mapping, Sequence


def exports(package: str, names: Mapping[str, Sequence[str]]) -> tuple[Callable, Callable, list[str]]:
    """The ``__getattr__``, ``__dir__`` and ``__all__`` of ``package`` for ``names``.

    ``names`` maps each submodule (relative to ``package``) to the public names it
    defines; a loaded name is bound on the package, so each is looked up once.
    """
    where = {name: sub for sub, subnames in names.items() for name in subnames}
    module = sys.modules[package]
    shadowed = frozenset(n for n, sub in where.items() if n == sub)
    if shadowed:

        class Package(type(module)):
            def __setattr__(self, name: str, value) -> None:
                if (name in shadowed and isinstance(value, types.ModuleType)
                        and value.__name__ == f"{package}.{name}" and hasattr(value, name)):
                    value = getattr(value, name)
                super().__setattr__(name, value)

        module.__class__ = Package

    def __getattr__(name: str):
        if name in where:
            value = getattr(importlib.import_module(f"{package}.{where[name]}"), name)
            setattr(sys.modules[package], name, value)
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(set(vars(sys.modules[package])) | set(where))

    return __getattr__, __dir__, sorted(where)
