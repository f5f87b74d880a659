"""``wls``: weighted least squares with per-joint noise variances, iterated."""

from robolearn.estimation.registry import Method, register

__all__ = []

register(Method("wls", "robolearn.identification.least_squares:WLS", order=20,
                help="wls (per-joint noise weights)"))
