"""Loading MJCF (and URDF) models as editable specs, and the edits robolearn makes to them."""

from __future__ import annotations

import os
import re
import weakref
from pathlib import Path
from typing import TypeAlias

import mujoco

from robolearn.assets import model_path
from robolearn.errors import ArgumentTypeError, MissingModelError, ModelError, ParameterError
from robolearn.mjwarn import captured_warnings
from robolearn.urdf import ERD_PREFIX, check_urdf, erd_path, is_urdf, prepare_urdf

__all__ = [
    "ModelLike", "chain_joints", "check_model_values", "compile_spec", "drop_missing_meshes",
    "load_spec", "resolve_model_path", "spec_notes", "strip_free_bodies",
]

ModelLike: TypeAlias = str | Path | mujoco.MjSpec

_ONE_DOF = (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE)


def resolve_model_path(model: str | Path) -> Path:
    """A shipped model name (``"spinbot"``), ``erd:<robot>`` (a URDF of the optional
    example-robot-data package, :mod:`robolearn.urdf`) or a path to an MJCF or URDF file."""
    if isinstance(model, bool) or not isinstance(model, str | os.PathLike):
        raise ArgumentTypeError("model", "must be a model name, a path or a mujoco.MjSpec, got "
                                f"{type(model).__name__}")
    if not str(model).strip():
        raise ParameterError("model", "empty model name")
    if isinstance(model, str) and model.startswith(ERD_PREFIX):
        return erd_path(model)
    path = Path(model)
    if path.suffix.lower() == ".xml" or is_urdf(path) or path.exists() or len(path.parts) > 1:
        if path.is_file():
            return path
        if not path.exists() and path.parts[0] == "menagerie":  # a shipped third-party robot
            return model_path(str(model))
        raise MissingModelError(path, f"{'URDF' if is_urdf(path) else 'MJCF'} file not found")
    return model_path(str(model))


#: The file each spec was read from, so that compile errors can name it.
_SOURCES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
#: What load_spec changed in each spec (notes for the user).
_NOTES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _one_line(message: object) -> str:
    """MuJoCo's multi-line error text as one line (``Error:`` prefixes dropped)."""
    lines = [ln.strip() for ln in str(message).splitlines() if ln.strip()]
    text = "; ".join(lines)
    text = re.sub(r"^(XML )?Error:\s*", "", text)

    def element(m: re.Match) -> str:
        name = f"'{m.group(1)}'" if m.group(1) else f"#{m.group(2)} (unnamed)"
        return f"(element {name}" + (f", line {m.group(3)})" if m.group(3) else ")")

    return re.sub(r";\s*Element name '([^']*)', id (\d+)(?:, line (\d+))?", lambda m: " " + element(m), text)


def _parse_error(path: Path, exc: ValueError) -> ModelError:
    text = str(exc)
    xml = re.search(r"Error=XML_ERROR_(\w+).*?Line number=(\d+)(?::\s*XMLElement name=(\w+))?", text, re.S)
    if xml:
        kind, line, element = xml.group(1).lower().replace("_", " "), xml.group(2), xml.group(3)
        where = f" <{element}>" if element else ""
        return ModelError(f"{path}, line {line}: invalid XML ({kind}{where})")
    opening = re.search(r"Error opening file '([^']*)'.*?line (\d+)", text, re.S)
    if opening:
        return ModelError(f"{path}, line {opening.group(2)}: cannot open the included file "
                          f"{opening.group(1)!r}")
    line = re.search(r"line (\d+)", text)
    where = f", line {line.group(1)}" if line else ""
    return ModelError(f"{path}{where}: not a valid MJCF model: {_one_line(text)}")


def load_spec(model: ModelLike) -> mujoco.MjSpec:
    """A fresh :class:`mujoco.MjSpec` from a name, a path or a spec (copied).

    Mesh files the file names but that do not exist are handled as a published robot
    needs (:func:`drop_missing_meshes`): the geoms that use them are removed, with a note
    (:func:`spec_notes`), when no moving body takes its inertia from them.

    Raises
    ------
    ModelError
        One line naming the file (and line): invalid XML, a missing include,
        a NaN anywhere in the file, a moving body whose inertia would come from a
        missing mesh, other parse errors.
    """
    if isinstance(model, mujoco.MjSpec):
        spec = model.copy()
        for table in (_SOURCES, _NOTES):
            if model in table:
                table[spec] = table[model]
        return spec
    path = resolve_model_path(model)
    if is_urdf(path):  # what MuJoCo's import would change silently: refused first
        check_urdf(path)
    with captured_warnings() as messages:
        try:
            spec = mujoco.MjSpec.from_file(str(path))
        except ValueError as exc:  # MuJoCo reports parse errors as ValueError
            raise _parse_error(path, exc) from None
    if any("nan" in m.lower() for m in messages):
        raise ModelError(f"{path}: the file contains a NaN value; every number must be finite")
    step = float(spec.option.timestep)
    if not (step > 0 and step < float("inf")):  # even where a simulator sets its own
        raise ModelError(f"{path}: option timestep must be a positive finite number of seconds, "
                         f"got {step:g}")
    # package:// meshes and the URDF mass convention (unreadable meshes dropped, with notes)
    notes = list(prepare_urdf(spec, path)) if is_urdf(path) else []
    _SOURCES[spec] = str(path)
    notes += drop_missing_meshes(spec, path)
    if notes:
        _NOTES[spec] = tuple(notes)
    return spec


def spec_notes(spec: mujoco.MjSpec) -> tuple[str, ...]:
    """What :func:`load_spec` changed in ``spec`` (e.g. geoms of missing meshes removed)."""
    return _NOTES.get(spec, ())


def _mesh_path(spec: mujoco.MjSpec, path: Path, file: str) -> Path:
    """Where MuJoCo looks for a mesh file: ``meshdir`` (else the model's folder) + ``file``."""
    target = Path(file)
    if target.is_absolute():
        return target
    meshdir = Path(spec.meshdir or "")
    base = meshdir if meshdir.is_absolute() else path.parent / meshdir
    return base / target


def _moves(body: mujoco.MjsBody) -> bool:
    """Whether ``body`` or one of its ancestors has a joint (a welded-to-world body does not move)."""
    while body is not None and body.name != "world":
        if len(body.joints):
            return True
        body = body.parent
    return False


def drop_missing_meshes(spec: mujoco.MjSpec, path: Path) -> list[str]:
    """Remove, in place, the mesh assets whose files are missing and the geoms that use them.

    Published robot files (MuJoCo Menagerie) name visual and collision meshes that are
    not always at hand; identification needs the inertias, which such files declare
    per body with ``<inertial>``. Returns one note per change (empty when every mesh
    file exists).

    Raises
    ------
    ModelError
        Naming the first moving body whose inertia would come from a missing mesh
        (no explicit ``<inertial>`` under ``inertiafromgeom="auto"``, or any body
        under ``inertiafromgeom="true"``).
    """
    missing = {}
    for mesh in spec.meshes:
        if mesh.file and not _mesh_path(spec, path, mesh.file).is_file():
            missing[mesh.name] = mesh
    if not missing:
        return []
    mode = spec.compiler.inertiafromgeom
    lo, hi = (int(v) for v in spec.compiler.inertiagrouprange)
    doomed = []
    for body in spec.bodies:
        for geom in body.geoms:
            if geom.meshname not in missing:
                continue
            doomed.append(geom)
            from_geom = (mode == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE
                         or (mode == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_AUTO
                             and not body.explicitinertial))
            if from_geom and lo <= geom.group <= hi and body.name != "world" and _moves(body):
                file = _mesh_path(spec, path, missing[geom.meshname].file)
                raise ModelError(
                    f"{path}: body {body.name or '<unnamed>'!r} takes its inertia from the mesh "
                    f"{geom.meshname!r}, whose file {file} is missing; add the mesh file or give "
                    "the body an explicit <inertial>"
                )
    for geom in doomed:
        spec.delete(geom)
    for mesh in missing.values():
        spec.delete(mesh)
    first = _mesh_path(spec, path, next(iter(missing.values())).file)
    return [f"{len(missing)} mesh file(s) missing (e.g. {first}): their {len(doomed)} geom(s) are "
            "ignored; every moving body declares its inertia, so the dynamics are the file's "
            "(contacts of those geoms are lost)"]


def compile_spec(spec: mujoco.MjSpec, what: str | None = None) -> mujoco.MjModel:
    """Compile ``spec``, turning MuJoCo's compiler errors into one-line :class:`ModelError`.

    The message names ``what``, else the file the spec was read from, else the
    model's name.
    """
    label = what if what not in (None, "model") else _SOURCES.get(spec, what or spec.modelname or "model")
    with captured_warnings() as messages:
        try:
            model = spec.compile()
        except ValueError as exc:
            raise ModelError(f"{label}: MuJoCo cannot compile it: {_one_line(exc)}") from None
    if any("nan" in m.lower() for m in messages):
        raise ModelError(f"{label}: the model contains a NaN value; every number must be finite")
    check_model_values(model, label)
    return model


def strip_free_bodies(spec: mujoco.MjSpec) -> list[str]:
    """Delete bodies that carry a free joint (e.g. a thrown ball), in place.

    Identification and tracking concern the actuated chain fixed to the world; a free
    body would add six unactuated DoFs. Equality constraints that name a deleted body
    are deleted too. Returns the names of the removed bodies.

    Raises
    ------
    ModelError
        When a hinge or slide joint sits under a free body (a floating base), naming the
        joints: removing the body would silently drop them.
    """
    removed = []
    for body in list(spec.bodies):
        if any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in body.joints):
            removed.append(body.name)
    if removed:
        outside = {id(j) for j in _outside(spec, removed)}
        inside = [j for j in spec.joints if j.type != mujoco.mjtJoint.mjJNT_FREE and id(j) not in outside]
        if inside:
            label = _SOURCES.get(spec, spec.modelname or "the model")
            names = ", ".join(j.name or "<unnamed>" for j in inside)
            every = not any(j.type != mujoco.mjtJoint.mjJNT_FREE for j in spec.joints if id(j) in outside)
            what = (f"every hinge/slide joint ({names}) sits" if every
                    else f"hinge/slide joint(s) {names} sit")
            raise ModelError(
                f"{label}: {what} under a body with a free joint ({', '.join(removed)}); robolearn "
                "needs a chain fixed to the world (a floating base is not identified): weld that "
                "body to the world or remove those joints"
            )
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
    label = _SOURCES.get(spec, spec.modelname or "the model")
    if bad:
        raise ModelError(
            f"{label}: only hinge and slide joints are supported here; found other joints: {', '.join(bad)}"
        )
    if not joints:
        raise ModelError(f"{label}: no hinge or slide joints (outside bodies with a free joint)")
    return joints


def _outside(spec: mujoco.MjSpec, removed: list[str]) -> list[mujoco.MjsJoint]:
    """Joints of ``spec`` not in the subtree of any body named in ``removed``."""
    out = []

    def walk(body, inside: bool) -> None:
        inside = inside or body.name in removed
        if not inside:
            out.extend(body.joints)
        for child in body.bodies:
            walk(child, inside)

    walk(spec.worldbody, False)
    return out


#: Compiled fields that carry the model's physics, checked by :func:`check_model_values`
#: (object type for the name in the message, or None for a global option).
_CHECKED_FIELDS = (
    ("body_mass", mujoco.mjtObj.mjOBJ_BODY), ("body_inertia", mujoco.mjtObj.mjOBJ_BODY),
    ("body_pos", mujoco.mjtObj.mjOBJ_BODY), ("body_ipos", mujoco.mjtObj.mjOBJ_BODY),
    ("body_quat", mujoco.mjtObj.mjOBJ_BODY), ("body_iquat", mujoco.mjtObj.mjOBJ_BODY),
    ("jnt_pos", mujoco.mjtObj.mjOBJ_JOINT), ("jnt_axis", mujoco.mjtObj.mjOBJ_JOINT),
    ("jnt_range", mujoco.mjtObj.mjOBJ_JOINT), ("jnt_stiffness", mujoco.mjtObj.mjOBJ_JOINT),
    ("dof_damping", None), ("dof_frictionloss", None), ("dof_armature", None),
    ("geom_size", mujoco.mjtObj.mjOBJ_GEOM), ("geom_pos", mujoco.mjtObj.mjOBJ_GEOM),
    ("actuator_gear", mujoco.mjtObj.mjOBJ_ACTUATOR),
    ("actuator_ctrlrange", mujoco.mjtObj.mjOBJ_ACTUATOR),
    ("actuator_forcerange", mujoco.mjtObj.mjOBJ_ACTUATOR),
)


def check_model_values(model: mujoco.MjModel, label: str = "model") -> None:
    """Refuse a compiled model with a non-finite or absurd number, or a non-positive timestep.

    The magnitude bound is the data readers' (:data:`robolearn.dataset.MAX_ABS`): a mass of
    1e300 or ``inf`` would simulate to torques no reader accepts. Raises
    :class:`ModelError` naming the field and the element.
    """
    import numpy as np

    from robolearn.dataset import MAX_ABS

    step = float(model.opt.timestep)
    if not (np.isfinite(step) and step > 0):
        raise ModelError(f"{label}: option timestep must be a positive finite number of seconds, "
                         f"got {step:g}")
    gravity = np.asarray(model.opt.gravity, float)
    if not np.all(np.isfinite(gravity) & (np.abs(gravity) <= MAX_ABS)):
        raise ModelError(f"{label}: option gravity {gravity.tolist()} is non-finite or beyond "
                         f"{MAX_ABS:g}")
    for field, objtype in _CHECKED_FIELDS:
        values = np.asarray(getattr(model, field), float)
        if values.size == 0:
            continue
        rows = values.reshape(values.shape[0], -1)
        bad = ~np.isfinite(rows) | (np.abs(np.nan_to_num(rows, nan=0.0)) > MAX_ABS)
        if field in ("jnt_range", "actuator_ctrlrange", "actuator_forcerange"):
            bad &= ~np.isinf(rows)  # an unbounded range is written as inf by some exporters
        if bad.any():
            i, j = (int(k) for k in np.argwhere(bad)[0])
            name = mujoco.mj_id2name(model, objtype, i) if objtype is not None else None
            what = f"'{name}'" if name else f"#{i}"
            value = float(rows[i, j])
            why = "non-finite" if not np.isfinite(value) else f"beyond {MAX_ABS:g} (absurd magnitude)"
            raise ModelError(f"{label}: {field} of {what} is {value:g}: {why}")
