"""``ols``: ordinary least squares on the base regressor (the default method)."""

from robolearn.estimation.registry import Method, register

__all__ = []

register(Method("ols", "robolearn.identification.least_squares:OLS", order=10,
                help="ols (default)"))
