"""Default PD gains: critically damped at a bandwidth, lowered until the integration is stable."""

from __future__ import annotations

import mujoco
import numpy as np

from robolearn import validate
from robolearn.errors import ParameterError
from robolearn.simulate.config import takes_model

__all__ = ["DAMPING_STEP", "STABLE_STEP", "default_gains", "implicit_terms"]

#: Largest ``dt * lambda`` of the closed loop's modes the default gains allow
#: (lambda: generalised eigenvalues of the gains against the mass matrix). Explicit
#: Euler and RK4 are stable well beyond it for a critically damped mode.
STABLE_STEP = 1.0


def _mass_matrix(model: mujoco.MjModel, data: mujoco.MjData, q: np.ndarray) -> np.ndarray:
    data.qpos[:] = q
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return full


def implicit_terms(model: mujoco.MjModel) -> tuple[bool, bool]:
    """Whether the model's integrator takes (joint damping, actuator velocity gains) implicitly.

    MuJoCo's ``Euler`` integrates joint damping implicitly (unless ``eulerdamp`` is
    disabled); ``implicit`` and ``implicitfast`` also the actuators' velocity terms.
    RK4 takes neither.
    """
    integ = int(model.opt.integrator)
    implicit = integ in (int(mujoco.mjtIntegrator.mjINT_IMPLICIT),
                         int(mujoco.mjtIntegrator.mjINT_IMPLICITFAST))
    euler_damp = (integ == int(mujoco.mjtIntegrator.mjINT_EULER)
                  and not model.opt.disableflags & int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP))
    return implicit or euler_damp, implicit


def _stiffest_step(model, kp, kd, masses, *, damping: bool = False) -> float:
    """Largest ``dt * lambda`` of the closed loop's explicitly integrated modes over ``masses``.

    With ``damping`` the joints' own damping is added to ``kd`` and only the damping
    modes count. Terms the integrator takes implicitly (:func:`implicit_terms`) are
    left out: they cannot make it unstable.
    """
    from scipy.linalg import eigh

    dt = model.opt.timestep
    joint_implicit, actuator_implicit = implicit_terms(model)
    kd = np.zeros_like(np.asarray(kd, float)) if actuator_implicit else np.asarray(kd, float)
    extra = np.asarray(model.dof_damping, float) if damping and not joint_implicit else 0.0
    worst = 0.0
    for m in masses:
        c = kd + extra
        if np.any(c):
            worst = max(worst, dt * eigh(np.diag(c), m, eigvals_only=True)[-1])
        if not damping:
            lam_p = eigh(np.diag(kp), m, eigvals_only=True)[-1]
            worst = max(worst, dt * np.sqrt(max(lam_p, 0.0)))
    return worst


#: Largest ``dt * lambda`` of the joints' own damping that explicit integration
#: (RK4, or Euler with explicit damping) takes: RK4's real stability bound is 2.79.
DAMPING_STEP = 2.5


@takes_model
def default_gains(
    model: mujoco.MjModel, q0: np.ndarray, bandwidth_hz: float = 4.0,
    configurations: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Critically damped per-joint gains for a closed-loop bandwidth, stable at the model's rate.

    Each joint's inertia is ``M_jj + armature_j`` at ``q0`` (floored at 1e-6). If
    a closed-loop mode at ``q0`` or at ``configurations`` (array (k, n), e.g.
    samples of the reference) would then have ``dt * lambda > STABLE_STEP``
    (lambda: generalised eigenvalues of the gains plus the joints' damping
    against the mass matrix), as light distal links of a long chain or a low
    sample rate cause, the inertia becomes the joint's *apparent* inertia
    ``1 / (M^-1)_jj`` (what it feels with the others free) and the bandwidth is
    lowered until every mode satisfies the bound: explicit integration would
    otherwise explode.

    Raises
    ------
    ParameterError
        ``rate``: when the file's joint damping alone is too stiff for explicit
        integration (RK4) at this time step (the message gives the rate that works);
        never under an integrator that takes damping implicitly.
    """
    q0 = validate.array("q0", q0, shape=(model.nq,))
    bandwidth_hz = validate.positive("bandwidth_hz", bandwidth_hz)
    if configurations is not None:
        configurations = validate.array("configurations", configurations, shape=(None, model.nq))
    data = mujoco.MjData(model)
    qs = [q0] + ([] if configurations is None else list(configurations))
    masses = [_mass_matrix(model, data, q) for q in qs]
    full = masses[0]
    zero = np.zeros(model.nv)
    own = _stiffest_step(model, zero, zero, masses, damping=True)
    rate = 1.0 / model.opt.timestep
    if own > DAMPING_STEP:
        raise ParameterError(
            "rate", f"the model's joint damping is too stiff for explicit integration at {rate:g} Hz "
            f"(dt * damping / inertia = {own:.3g}); use a rate >= {rate * own / DAMPING_STEP:.0f} Hz, "
            "or an integrator that takes damping implicitly (Euler, implicitfast)"
        )
    def stable(kp, kd) -> bool:
        return (_stiffest_step(model, kp, kd, masses) <= STABLE_STEP
                and _stiffest_step(model, kp, kd, masses, damping=True) <= DAMPING_STEP)

    omega = 2 * np.pi * bandwidth_hz
    inertia = np.maximum(np.diag(full) + model.dof_armature, 1e-6)
    kp, kd = inertia * omega**2, 2.0 * inertia * omega
    if stable(kp, kd):
        return kp, kd
    # The lightest each joint ever feels along the reference: with these gains every mode
    # of dt * M^-1 Kd stays below n * 2 omega dt wherever the mass matrix was probed.
    apparent = np.min([1.0 / np.diag(np.linalg.inv(m)) for m in masses], axis=0)
    inertia = np.maximum(apparent, 1e-6)
    kp, kd = inertia * omega**2, 2.0 * inertia * omega
    if stable(kp, kd):
        return kp, kd
    lo, hi = 0.0, 1.0
    for _ in range(40):  # bisection on the bandwidth scale
        mid = 0.5 * (lo + hi)
        if stable(kp * mid**2, kd * mid):
            lo = mid
        else:
            hi = mid
    return kp * lo**2, kd * lo

