"""The course sheet's least squares on the Spinbot: :class:`SheetLS` and its constants.

The estimator lives with the others in :mod:`robolearn.identification.estimators`
(``ESTIMATORS["sheet"]``); this module names the sheet's part of it.
"""

from robolearn.identification.estimators import G_NOMINAL, G_TOLERANCE, THETA_NAMES, Z95, SheetLS

__all__ = ["G_NOMINAL", "G_TOLERANCE", "THETA_NAMES", "Z95", "SheetLS"]
