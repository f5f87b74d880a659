"""``physical``: physically consistent least squares (a semidefinite program)."""

from robolearn.estimation.registry import Method, register

__all__ = []

register(Method("physical", "robolearn.identification.physical:PhysicalLS", order=30,
                help="physical (physically consistent SDP)", options=("solver",)))
