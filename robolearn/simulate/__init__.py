"""Torque data sets from simulated tracking, for any MJCF chain of hinge/slide joints.

The robot follows random point-to-point movements: minimum-jerk segments
between random targets inside a workspace box. A PD controller with gravity
compensation tracks them, realised natively in MuJoCo so that the whole data
set is one :func:`mujoco.rollout` call with precomputed controls:

- one ``position`` actuator (gain ``kp``) and one ``velocity`` actuator (gain
  ``kd``) per joint, whose controls are the reference position and velocity,
  so the applied force is ``kp (q_ref - q) + kd (dq_ref - dq)``;
- ``gravcomp = 1`` on every body with ``actuatorgravcomp`` on every joint, so
  the gravity-compensation force is part of the actuator force.

The physics is the file's: its integrator (``--integrator`` replaces it) and its time
step where that divides the sample period ``1 / rate`` (else the largest step below it
that does); the controller acts on every physics step and a sample is taken every
``1 / rate``. Each sample records the state at its start, the force applied there
(``qfrc_actuator``, read by ``jointactuatorfrc`` sensors) and the acceleration it produced
(``qacc`` of ``mj_forward`` at that state: what inverse dynamics explains, whatever the
integrator then does with it, e.g. damping integrated implicitly). Noise-free samples
therefore satisfy the rigid-body inverse dynamics to solver precision.

The data are honest about what the rigid-body model can explain:

- the targets stay inside the joint ranges and position-servo ``ctrlrange`` (with
  :data:`RANGE_MARGIN`), the reference speed inside velocity-servo ``ctrlrange``, and
  movements are slowed down until their inverse dynamics fit the declared force
  limits, which also bound the controller (:func:`declared_limits`);
- contacts are disabled unless asked for; each state's constraint rows are read
  (:mod:`robolearn.mjconstraints`, skipped where no row can exist): samples in which a
  joint limit, a contact or an intermittent equality acts are dropped, or kept with
  their constraint force on request; an equality coupling acting in every sample is
  recorded as the constraint-force channel; samples in which a joint's dry friction is
  below its Coulomb level are dropped (while few) or kept with the friction's departure
  from ``Fc sign(dq)`` in that channel; the data set's ``metadata`` counts them, and
  records the noise levels (:func:`record`, :func:`simulate`);
- default gains are lowered where the closed loop would be too stiff for the
  integrator's explicit terms, and a run that still diverges is a
  :class:`~robolearn.errors.SimulationError`, never a file.

The package, one concept per module:

- :mod:`~robolearn.simulate.config` - :class:`SimulationConfig`, the options of a run;
- :mod:`~robolearn.simulate.noise` - :class:`Noise` on the recorded channels;
- :mod:`~robolearn.simulate.references` - minimum-jerk point-to-point references;
- :mod:`~robolearn.simulate.workspace` - the box the targets are drawn in;
- :mod:`~robolearn.simulate.rig` - the PD + gravity-compensation rig and the file's limits;
- :mod:`~robolearn.simulate.gains` - default gains, stable at the rate;
- :mod:`~robolearn.simulate.recording` - one rollout, classified samples, the data set;
- :mod:`~robolearn.simulate.tracking` - :func:`simulate`, all of it in one call.

The names below are loaded on first use (PEP 562), so ``import robolearn.simulate``
does not pay for MuJoCo or SciPy.
"""

from __future__ import annotations

from robolearn import lazy

__getattr__, __dir__, __all__ = lazy.exports(__name__, {
    "config": ("CONSTRAINT_MODES", "MIN_SEGMENT_SAMPLES", "SimulationConfig", "check_seed", "per_joint"),
    "noise": ("Noise",),
    "references": ("TORQUE_HEADROOM", "TORQUE_ROUNDS", "inverse_dynamics", "min_jerk",
                   "point_to_point_reference"),
    "workspace": ("RANGE_MARGIN", "WORKSPACE_NUMERIC", "check_workspace", "default_workspace"),
    "rig": ("INTEGRATORS", "declared_limits", "physics_step", "steps_per_sample", "build_rig", "rig_controls",
            "set_gains", "tracking_spec"),
    "gains": ("DAMPING_STEP", "STABLE_STEP", "default_gains"),
    "recording": ("CONSTRAINT_TOL", "Recording", "as_dataset", "constraint_forces", "record"),
    "tracking": ("simulate",),
})
