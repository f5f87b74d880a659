"""Column-term friction as a passive force in MuJoCo: :func:`applied`.

MuJoCo's own joint friction is viscous (``damping``) and dry (``frictionloss``, a soft
constraint). A smooth Coulomb form or a Stribeck term
(:class:`robolearn.columns.PassiveFriction`) has no MuJoCo field, so it enters through
MuJoCo's passive-force callback: every evaluation of the dynamics (the rollout's steps and the
recording's accelerations alike) subtracts ``force(dq)`` from ``qfrc_passive``. The recorded
actuator force then equals inverse dynamics plus exactly that force, which the regressor with
the same terms reproduces.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

import mujoco
import numpy as np

from robolearn.columns import PassiveFriction
from robolearn.errors import SimulationError

__all__ = ["applied"]

_LOCK = threading.Lock()  # MuJoCo's callback is process-wide: one passive-friction run at a time


@contextmanager
def applied(friction: PassiveFriction | None, n: int) -> Iterator[None]:
    """Within the block, every MuJoCo dynamics evaluation adds ``-friction.force(dq)`` on the
    first ``n`` degrees of freedom (the chain's joints). Nothing when ``friction`` is empty."""
    if not friction:
        yield
        return
    coefficients = friction.coefficients(n)  # checked before the callback is installed
    zero = np.zeros(n)
    failure: list[BaseException] = []

    def passive(model, data) -> None:
        try:
            dq = np.asarray(data.qvel[:n])
            force = zero
            for term, values in coefficients:
                force = force + values * term.feature(dq, zero)
            data.qfrc_passive[:n] -= force
        except BaseException as exc:  # never let an exception cross MuJoCo's C frames
            failure.append(exc)

    with _LOCK:
        previous = mujoco.get_mjcb_passive()
        mujoco.set_mjcb_passive(passive)
        try:
            yield
        finally:
            mujoco.set_mjcb_passive(previous)
    if failure:
        raise SimulationError(f"the passive friction failed: {failure[0]!r}")
