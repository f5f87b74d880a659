"""The identification strand's estimation methods, one declaration file each.

Each module here calls :func:`robolearn.estimation.registry.register` once; this package
imports them all, so a new estimator is one new file (its class may live in it too).
"""

from __future__ import annotations

import importlib
import pkgutil

__all__ = []

for _info in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_info.name}")
del _info
