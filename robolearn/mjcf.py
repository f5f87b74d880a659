"""Loading MJCF models as editable specs, and the edits robolearn makes to them."""

from __future__ import annotations

from pathlib import Path

import mujoco

from robolearn.assets import model_path
from robolearn.errors import ModelError

ModelLike = str | Path | mujoco.MjSpec

_ONE_DOF = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)


def resolve_model_path(model: str | Path) -> Path:
    """A shipped model name (``"spinbot"``) or a path to an MJCF file."""
    path = Path(model)
    if path.suffix.lower() == ".xml" or path.exists() or len(path.parts) > 1:
        if path.is_file():
            return path
        if not path.exists() and path.parts[0] == "menagerie":  # a shipped third-party robot
            return model_path(str(model))
        raise ModelError(f"{path}: MJCF file not found")
    return model_path(str(model))


def load_spec(model: ModelLike) -> mujoco.MjSpec:
    """A fresh :class:`mujoco.MjSpec` from a name, a path or a spec (copied)."""
    if isinstance(model, mujoco.MjSpec):
        return model.copy()
    path = resolve_model_path(model)
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:  # MuJoCo reports parse errors as ValueError
        raise ModelError(f"{path}: cannot parse MJCF ({exc})") from None


def compile_spec(spec: mujoco.MjSpec, what: str = "model") -> mujoco.MjModel:
    """Compile ``spec``, turning MuJoCo's compiler errors into :class:`ModelError`."""
    try:
        return spec.compile()
    except ValueError as exc:
        raise ModelError(f"{what}: MuJoCo cannot compile it ({exc})") from None


def strip_free_bodies(spec: mujoco.MjSpec) -> list[str]:
    """Delete bodies that carry a free joint (e.g. a thrown ball), in place.

    Identification and tracking concern the actuated chain; a free body would
    add six unactuated DoFs. Equality constraints that name a deleted body are
    deleted too. Returns the names of the removed bodies.
    """
    removed = []
    for body in list(spec.bodies):
        if any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in body.joints):
            removed.append(body.name)
    for eq in list(spec.equalities):
        if eq.name1 in removed or eq.name2 in removed:
            spec.delete(eq)
    for name in removed:
        body = spec.body(name)
        if body is not None:
            spec.delete(body)
    return removed


def chain_joints(spec: mujoco.MjSpec) -> list[mujoco.MjsJoint]:
    """The 1-DoF joints of ``spec`` in model order; other joint types are an error."""
    joints = list(spec.joints)
    bad = [j.name or "<unnamed>" for j in joints if j.type not in _ONE_DOF]
    if bad:
        raise ModelError(
            f"only hinge and slide joints are supported here; found other joints: {', '.join(bad)}"
        )
    if not joints:
        raise ModelError("the model has no joints")
    return joints
