"""The search-method registry: every module of :mod:`robolearn.policy_search.methods`.

A method registers itself with :func:`register` in its own file; :func:`methods`
imports every module of the ``methods`` package once (so a new method is one new
file) and returns them ordered by their ``rank``. The run configuration, the CLI, the
plots' labels and :func:`~robolearn.policy_search.optimizers.make_method` all read
this registry; none of them names a method.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from dataclasses import fields
from typing import TypeVar

from robolearn.errors import ParameterError
from robolearn.policy_search.method import MethodConfig, SearchMethod

__all__ = ["method_class", "methods", "register"]

_REGISTRY: dict[str, type[SearchMethod]] = {}
_LOADED = False
M = TypeVar("M", bound=type[SearchMethod])


def register(cls: M) -> M:
    """Class decorator: add a :class:`SearchMethod` under its ``name``.

    The class's ``Config.method`` is set to the name, and the constructor's signature
    gets the configuration's fields as keyword arguments with their defaults (what
    ``help()`` and :func:`inspect.signature` show), so no default is written twice.
    """
    name = cls.name
    if not isinstance(name, str) or not name or name in _REGISTRY:
        raise ValueError(f"search method name {name!r} is empty or taken")
    cls.Config.method = name
    init = cls.__init__

    def __init__(self, *args, **kwargs) -> None:
        init(self, *args, **kwargs)

    base = inspect.signature(SearchMethod.__init__).parameters
    params = [p for n, p in base.items() if n not in ("seed", "hyper")]
    params += [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default)
               for f in fields(cls.Config)]
    params.append(base["seed"].replace(kind=inspect.Parameter.KEYWORD_ONLY))
    __init__.__signature__ = inspect.Signature(params)  # type: ignore[attr-defined]
    __init__.__doc__ = init.__doc__
    __init__.__qualname__ = f"{cls.__qualname__}.__init__"
    cls.__init__ = __init__  # type: ignore[method-assign]
    _REGISTRY[name] = cls
    return cls


def methods() -> dict[str, type[SearchMethod]]:
    """Name -> class of every registered search method, in ``rank`` order."""
    global _LOADED
    if not _LOADED:
        from robolearn.policy_search import methods as package

        for info in pkgutil.iter_modules(package.__path__):
            if not info.name.startswith("_"):
                importlib.import_module(f"{package.__name__}.{info.name}")
        _LOADED = True
    return dict(sorted(_REGISTRY.items(), key=lambda kv: (kv[1].rank, kv[0])))


def method_class(name: str) -> type[SearchMethod]:
    """The class registered as ``name``; an unknown name raises :class:`ParameterError`."""
    table = methods()
    if not isinstance(name, str) or name not in table:
        raise ParameterError("method", f"unknown method {name!r}; choose one of "
                             f"{', '.join(table)}")
    return table[name]


def configs() -> dict[str, type[MethodConfig]]:
    """Name -> configuration class of every method (in :func:`methods` order)."""
    return {name: cls.Config for name, cls in methods().items()}
