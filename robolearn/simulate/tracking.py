"""Torque data sets from simulated tracking: :func:`simulate`, the whole run in one call."""

from __future__ import annotations

import mujoco
import numpy as np

from robolearn import validate
from robolearn.dataset import TorqueDataset
from robolearn.errors import ParameterError, SimulationError
from robolearn.mjcf import ModelLike, compile_spec
from robolearn.simulate.config import FRICTION_DROP_MAX, SimulationConfig, per_joint
from robolearn.simulate.gains import default_gains
from robolearn.simulate.recording import FULL, as_dataset, record
from robolearn.simulate.references import inverse_dynamics, point_to_point_reference
from robolearn.simulate.rig import INTEGRATOR_NAMES, build_rig, set_gains, steps_per_sample
from robolearn.simulate.workspace import check_workspace, default_workspace

__all__ = ["simulate"]


def simulate(model: ModelLike, config: SimulationConfig) -> TorqueDataset:
    """Generate a torque data set by tracking random point-to-point movements.

    Parameters
    ----------
    model
        Shipped model name (``"spinbot"``), MJCF path, or :class:`mujoco.MjSpec`.
    config
        The run's options (:class:`~robolearn.simulate.SimulationConfig`: samples,
        rate, seed, workspace, gains, noise, friction, derivative estimation,
        integrator, contacts and constraints).

    Returns
    -------
    TorqueDataset
        With ``rate`` set, the model's joint names and units, and ``metadata``
        (see :class:`robolearn.dataset.TorqueDataset`).

    Raises
    ------
    ParameterError
        On invalid arguments.
    SimulationError
        If the physics diverges (MuJoCo warnings, non-finite values, states far
        beyond the reference) or every sample is constrained.
    """
    c = validate.instance("config", config, SimulationConfig)
    n_samples, seed, noise, constraints = c.samples, c.seed, c.noise, c.constraints
    rate, integrator, viscous, coulomb, contact = c.rate, c.integrator, c.viscous, c.coulomb, c.contact
    rng = np.random.default_rng(seed)
    spec, declared = build_rig(
        model, rate=rate, integrator=integrator, viscous=viscous, coulomb=coulomb, gravity=c.gravity,
        contact=contact,
    )
    mj_model = compile_spec(spec, _model_label(model))
    # the model is compiled here: the steps below take it unchecked (``__wrapped__``, see
    # config.takes_model); their other arguments come from the checked config
    n = mj_model.njnt
    _check_memory(mj_model, int(n_samples))
    position = declared["position"]
    ws = default_workspace.__wrapped__(mj_model, position) if c.workspace is None else c.workspace
    ws = check_workspace.__wrapped__(mj_model, ws, position)
    steps = steps_per_sample.__wrapped__(mj_model, rate)  # the controller acts on every physics step
    q_ref, dq_ref, _ = point_to_point_reference(
        n_samples * steps, rate * steps, ws, rng, c.segment_duration,
        max_velocity=np.abs(declared["velocity"]).min(axis=1),
        max_torque=np.abs(declared["torque"]).min(axis=1),
        torque=lambda q, dq, ddq: inverse_dynamics.__wrapped__(mj_model, q, dq, ddq),
    )
    kp, kd = c.kp, c.kd
    if kp is None or kd is None:
        probe = q_ref[np.linspace(0, len(q_ref) - 1, min(n_samples, 16)).astype(int)]
        kp0, kd0 = default_gains.__wrapped__(mj_model, q_ref[0], configurations=probe)
        kp = kp0 if kp is None else kp
        kd = kd0 if kd is None else kd
    set_gains.__wrapped__(mj_model, per_joint("kp", kp, n, strict=True), per_joint("kd", kd, n))

    rec = record.__wrapped__(mj_model, q_ref, dq_ref, rate=rate)
    q, dq, ddq, u = noise.apply(rec.q, rec.dq, rec.ddq, rec.u, rng)
    if c.estimate_derivatives:
        from scipy.signal import savgol_filter  # ~0.7 s to import: only when asked for

        dt = 1.0 / rate
        dq = savgol_filter(q, c.savgol_window, c.savgol_order, deriv=1, delta=dt, axis=0)
        ddq = savgol_filter(q, c.savgol_window, c.savgol_order, deriv=2, delta=dt, axis=0)
    share = float(rec.sticking.mean())
    drop_friction = c.friction == "drop" or (c.friction == "auto" and share <= FRICTION_DROP_MAX)
    keep = np.ones(n_samples, bool)
    if constraints == "drop":
        keep &= ~rec.constrained
    if drop_friction:
        keep &= ~rec.sticking
    # what the rigid-body model explains is u + constraint_force: the coupling always,
    # the kept constraints and the kept friction's departure from -Fc sign(dq) on request
    force = rec.coupling.copy()
    if constraints == "keep":
        force += rec.constraint
    fc = mj_model.dof_frictionloss[:n]
    if not drop_friction:  # zero, bit for bit, wherever the friction is -Fc sign(dq) exactly
        force += np.where(fc > 0, rec.friction + fc * np.sign(rec.dq), 0.0)
    channel = bool(np.any(force[keep] != 0))
    meta = {
        "source": "simulation",
        "model": _model_label(model),
        "integrator": INTEGRATOR_NAMES.get(int(mj_model.opt.integrator), str(mj_model.opt.integrator)),
        "timestep": float(mj_model.opt.timestep),
        "physics_steps_per_sample": steps,
        "seed": seed if isinstance(seed, int) else None,
        "contact": "enabled" if contact else "disabled",
        "constraints": "dropped" if constraints == "drop" else "kept",
        "simulated_samples": int(n_samples),
        "constraint_samples": int(rec.constrained.sum()),
        "dropped_samples": int((~keep).sum()),
        "constraint_contaminated": bool(constraints == "keep" and rec.constrained.any()),
        "coupling": ("equality constraints act in every sample: their force is the constraint_force "
                     "channel" if rec.coupled else None),
        "friction": ("dropped" if drop_friction else
                     "kept" if c.friction == "keep" else
                     f"kept: {share:.0%} of the samples have a joint whose dry friction is below its "
                     f"Coulomb level (more than {FRICTION_DROP_MAX:.0%} would be dropped)"),
        "friction_samples": int(rec.sticking.sum()),
        "friction_samples_kept": 0 if drop_friction else int(rec.sticking.sum()),
        "friction_channel": (not drop_friction) and bool(rec.sticking.any()),
        "constraint_channel": channel,
        "torque_saturated_samples": int(rec.saturated.sum()),
        "viscous_added": per_joint("viscous", viscous, n).tolist(),
        "coulomb_added": per_joint("coulomb", coulomb, n).tolist(),
        "noise": {"q": noise.q, "dq": noise.dq, "ddq": noise.ddq, "u": noise.u},
        "derivatives": ({"estimated": True, "window": int(c.savgol_window), "order": int(c.savgol_order),
                         "rate": float(rate)} if c.estimate_derivatives else {"estimated": False}),
    }
    if keep.sum() < 2:
        raise SimulationError(
            f"{_model_label(model)}: {int((~keep).sum())} of {n_samples} samples have an active "
            "joint-limit, equality or contact constraint, or dry friction below its Coulomb level, "
            "leaving fewer than 2; the torques of those samples are not rigid-body dynamics (remove "
            "the constraint from the model, or keep them with constraints='keep' / "
            "--keep-constrained, friction='keep' / --sticking keep)"
        )
    ds = as_dataset.__wrapped__(mj_model, q[keep], dq[keep], ddq[keep], u[keep], metadata=meta, rate=rate)
    return ds.replace(constraint_force=force[keep]) if channel else ds


def _check_memory(model: mujoco.MjModel, n_samples: int) -> None:
    """Refuse, before allocating, a run whose arrays would not fit in this machine's memory."""
    state = mujoco.mj_stateSize(model, FULL)
    # states, pre-step states and two one-step rollouts, controls, sensors, 8 channel arrays
    per_sample = 8 * (4 * state + 2 * model.nu + model.nsensordata + 8 * model.njnt)
    need = per_sample * n_samples
    total = validate.physical_memory()
    if total is not None and need > 0.8 * total:
        raise ParameterError(
            "samples", f"{n_samples} samples need about {need / 2**30:.1f} GiB, more than 80% of this "
            f"machine's {total / 2**30:.1f} GiB; simulate fewer (or in several runs with other seeds)"
        )


def _model_label(model: ModelLike) -> str:
    if isinstance(model, mujoco.MjSpec):
        return model.modelname or "<spec>"
    return str(model)


