"""What every estimator of every strand shares, below the strands that fit models.

- :mod:`~robolearn.estimation.base` - the data checks and the scikit-learn estimator base;
- :mod:`~robolearn.estimation.metrics` - nMSE and relative errors, the one definition;
- :mod:`~robolearn.estimation.registry` - the methods of
  :func:`robolearn.identification.identify`: each strand declares its own in its
  ``estimators`` module (or package), which the registry discovers.

It imports only the core (:mod:`robolearn.errors`, :mod:`robolearn.validate`), so that
``identification`` and ``spinbot`` both build on it without importing each other.
"""

__all__ = ["base", "metrics", "registry"]
