"""The estimation methods, by name: :class:`Method`, :func:`register` and :data:`ESTIMATORS`.

A strand declares its methods in its own ``estimators`` module, or in an ``estimators``
package with one file per method (``robolearn/identification/estimators/ols.py``); the
registry imports those on first use, so a new estimator is one file and nothing that
fits or reports names it. A declaration is light: the estimator class is named by its
``module:Class`` path and imported only when a fit needs it (``robolearn --help`` lists the
methods without importing Pinocchio).
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from robolearn.errors import ParameterError

#: The module (or package) name in which a strand declares its methods.
DECLARATIONS = "estimators"


@dataclass(frozen=True)
class Method:
    """One estimation method.

    Parameters
    ----------
    name
        The method name (``identify(..., method=name)``, ``robolearn identify --method``).
    estimator
        ``"module:Class"`` of the estimator (scikit-learn protocol, ``fit(X, U)``).
    help
        Words for ``--help``.
    order
        Position among the methods (ascending; the default method first).
    rigid_body
        A fit on the joint-torque regressor: it takes a column set (``columns``) and a
        ``seed``, and its result has base parameters, a truth comparison and a diagnosis.
        Otherwise the estimator is built with no argument and reports ``to_dict()``.
    options
        Further :func:`~robolearn.identification.identify` options it takes (``"solver"``).
    n_joints
        The joint count its data must have (checked by the loader), or None.
    misfit
        ``"module:function"`` that names the cause of a misfit on a training set the method
        knows (``function(data) -> str | None``, e.g. the course's own recording), or None.
    """

    name: str
    estimator: str
    help: str = ""
    order: int = 100
    rigid_body: bool = True
    options: tuple[str, ...] = field(default=())
    n_joints: int | None = None
    misfit: str | None = None

    def misfit_cause(self, data) -> str | None:
        """The method's own words for a misfit on ``data`` (its ``misfit`` hook), or None."""
        if self.misfit is None:
            return None
        module, _, name = self.misfit.partition(":")
        return getattr(importlib.import_module(module), name)(data)

    def load(self) -> type:
        """The estimator class (imported now)."""
        module, _, name = self.estimator.partition(":")
        return getattr(importlib.import_module(module), name)

    def build(self, robot, **options):
        """An unfitted estimator on ``robot``: ``columns``, ``seed`` and this method's
        ``options`` for a rigid-body fit; none otherwise."""
        cls = self.load()
        if not self.rigid_body:
            return cls()
        allowed = {"columns", "seed", *self.options}
        return cls(robot, **{k: v for k, v in options.items() if k in allowed})

    def check_model(self, robot, label: str) -> None:
        """Refuse a model the method cannot fit (its class's ``check_model``), a ModelError."""
        check = getattr(self.load(), "check_model", None)
        if check is not None:
            check(robot, label)


class Registry(Mapping):
    """Method name -> estimator class, in the methods' order (a read-only mapping, as the
    classic ``ESTIMATORS`` dict); :meth:`method` gives the whole declaration."""

    def __init__(self) -> None:
        self._methods: dict[str, Method] = {}
        self._discovered = False

    def add(self, method: Method) -> Method:
        if not isinstance(method, Method):
            raise ParameterError("method", f"must be a Method, got {method!r}")
        old = self._methods.get(method.name)
        if old is not None and old != method:
            raise ParameterError("method", f"two estimators named {method.name!r}: {old.estimator} "
                                           f"and {method.estimator}")
        self._methods[method.name] = method
        return method

    def _discover(self) -> None:
        if self._discovered:
            return
        self._discovered = True
        import robolearn

        # by file, so that a strand without declarations is not even imported
        for info in pkgutil.iter_modules(robolearn.__path__):
            folder = Path(getattr(info.module_finder, "path", "")) / info.name
            if info.ispkg and ((folder / f"{DECLARATIONS}.py").is_file()
                               or (folder / DECLARATIONS / "__init__.py").is_file()):
                importlib.import_module(f"robolearn.{info.name}.{DECLARATIONS}")

    def methods(self) -> list[Method]:
        self._discover()
        return sorted(self._methods.values(), key=lambda m: (m.order, m.name))

    def names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.methods())

    def method(self, name: str) -> Method:
        """The declaration of ``name``; an unknown one is a ParameterError naming ``method``."""
        self._discover()
        if name not in self._methods:
            raise ParameterError("method", f"unknown {name!r} (choose from {', '.join(self.names())})")
        return self._methods[name]

    def __getitem__(self, name: str) -> type:
        self._discover()
        if name not in self._methods:
            raise KeyError(name)
        return self._methods[name].load()

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.methods())

    def __repr__(self) -> str:
        return f"Registry({', '.join(self.names())})"


#: Every registered method: name -> estimator class (see :class:`Registry`).
ESTIMATORS = Registry()


def register(method: Method) -> Method:
    """Declare ``method`` (from a strand's ``estimators`` module); returns it."""
    return ESTIMATORS.add(method)


__all__ = ["DECLARATIONS", "ESTIMATORS", "Method", "Registry", "register"]
