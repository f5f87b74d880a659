"""``hybrid``: a rigid-body fit plus a per-joint Gaussian-process residual."""

from robolearn.estimation.registry import Method, register

__all__ = []

register(Method("hybrid", "robolearn.identification.hybrid:HybridGP", order=40,
                help="hybrid (rigid body + GP residual)"))
