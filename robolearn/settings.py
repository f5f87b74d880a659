"""A strand's quick and full setting, in one place: how much its report part computes.

Each strand states both settings side by side in one :class:`Settings` (sample counts,
trials, iterations, episodes), and its code reads the chosen one with
:meth:`Settings.pick` instead of writing ``1000 if quick else 5000`` where the number
is used. ``robolearn reproduce --quick`` picks the quick setting of every strand.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from robolearn import validate
from robolearn.errors import ParameterError

__all__ = ["Settings"]


@dataclass(frozen=True)
class Settings:
    """The quick and the full setting of one strand: two mappings with the same keys.

    Examples
    --------
    >>> SETTINGS = Settings(quick={"samples": 1000}, full={"samples": 5000})
    >>> SETTINGS.pick(quick=True)["samples"]
    1000
    """

    quick: Mapping[str, Any]
    full: Mapping[str, Any]

    def __post_init__(self) -> None:
        if set(self.quick) != set(self.full):
            only = sorted(set(self.quick) ^ set(self.full))
            raise ParameterError("settings", f"the quick and the full setting differ in their keys: {only}")
        # read-only views: a caller's change to a picked setting cannot reach the next run
        object.__setattr__(self, "quick", MappingProxyType(dict(self.quick)))
        object.__setattr__(self, "full", MappingProxyType(dict(self.full)))

    def pick(self, quick: bool) -> dict[str, Any]:
        """A fresh dict of the quick (``quick=True``) or the full setting."""
        quick = validate.flag("quick", quick)
        return dict(self.quick if quick else self.full)
