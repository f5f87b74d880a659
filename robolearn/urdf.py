"""URDF robots: mesh URIs, the URDF mass convention, and the ``example-robot-data`` collection.

MuJoCo's compiler reads URDF files itself (:func:`robolearn.mjcf.load_spec` passes them on);
this module prepares the parsed spec so that a robot package loads as it does in ROS:

- ``package://NAME/rest`` mesh URIs are resolved against the package ``NAME``: a folder of
  that name (or one whose ``package.xml`` names it) among the URDF file's ancestors, a
  folder ``NAME`` beside one of them, then each entry of ``ROS_PACKAGE_PATH``, then the
  ``example-robot-data`` install. ``file://`` URIs and relative paths are read against the
  URDF's folder. MuJoCo itself knows no ``package://``.
- A mesh that cannot be found, or whose format MuJoCo does not read (COLLADA ``.dae``), is
  dropped with the geoms that use it, and :func:`prepare_urdf` says so: a URDF link's mass
  and inertia are its ``<inertial>`` element, never its geometry (URDF specification;
  Pinocchio's parser reads them the same way), so a dropped mesh changes no joint torque,
  only contacts. To keep that true, the compiler's ``inertiafromgeom`` is switched off: a
  link without ``<inertial>`` is massless, as the URDF says, instead of MuJoCo's default of
  a mass computed from its collision meshes.

What MuJoCo's URDF import would change silently is refused or stated (:func:`check_urdf`
before parsing, :func:`prepare_urdf` after):

- refused, one line naming the element: a repeated link or joint name, a ``<mimic>``
  joint (MuJoCo would make it an independent joint; an MJCF ``<equality joint1= joint2=>``
  states the coupling), a limit with ``lower > upper``, negative ``damping`` or
  ``friction``, a ``floating`` or ``planar`` joint (MuJoCo's import does not model them:
  the body would lose its freedom);
- stated in a note: a ``<mujoco><compiler>`` extension that rewrites inertials
  (``boundmass``, ``boundinertia``, ``balanceinertia``, ``settotalmass``) is ignored, so
  that the model, and ``--truth``, hold the URDF's own ``<inertial>`` values; a body welded
  to the world whose inertia MuJoCo would refuse (it plays no part in any joint torque)
  has it dropped; a moving link without ``<inertial>`` (massless in the URDF) gets
  :data:`MASSLESS_MASS` kg, because MuJoCo refuses a massless moving body.

``erd:<name>`` names a URDF of the optional ``example-robot-data`` package
(``pip install 'robolearn[robots]'``): ``erd:panda``, ``erd:ur5`` (the file ``ur5_robot``),
``erd:double_pendulum``; a name shared by two packages takes its folder,
``erd:anymal_b_simple_description/anymal``. :func:`erd_models` lists them.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import mujoco

from robolearn.errors import ModelError

__all__ = [
    "ERD_DISTRIBUTION", "ERD_INSTALL", "ERD_PREFIX", "MESH_SUFFIXES", "URDF_SUFFIXES",
    "erd_models", "erd_path", "erd_root", "is_urdf", "package_dir", "prepare_urdf", "resolve_uri",
]

#: Prefix of a model name that refers to the ``example-robot-data`` package.
ERD_PREFIX = "erd:"
#: The pip distribution that ships those URDFs, and the optional extra that installs it.
ERD_DISTRIBUTION = "example-robot-data"
ERD_INSTALL = "pip install 'robolearn[robots]' (or pip install example-robot-data)"
#: Mesh formats MuJoCo's compiler reads.
MESH_SUFFIXES = (".stl", ".obj", ".msh")
URDF_SUFFIXES = (".urdf",)

_PACKAGE_URI = re.compile(r"^package://([^/]+)/(.*)$")
#: What a massless moving URDF link gets (MuJoCo refuses mass or inertia below 1e-15):
#: far below any measurable torque (1e-9 kg at 1 m and 10 m/s^2 is 1e-8 N m).
MASSLESS_MASS = 1e-9
MASSLESS_INERTIA = 1e-12
#: Largest URDF file read (a robot description is a few hundred kB).
URDF_MAX_BYTES = 64 * 2**20
_UNMODELLED = {"floating": "six", "planar": "three"}


def _number(path, elem: ET.Element, attr: str, what: str) -> float | None:
    text = elem.get(attr)
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        raise ModelError(f"{path}: {what}: {attr}={text!r} is not a number") from None


def check_urdf(path: str | Path) -> None:
    """Refuse what MuJoCo's URDF import would silently change (see the module docstring).

    Raises
    ------
    ModelError
        One line naming the file and the link or joint.
    """
    from robolearn.errors import DataFormatError
    from robolearn.io import read_regular

    try:
        raw = read_regular(path, URDF_MAX_BYTES)
    except DataFormatError as exc:
        raise ModelError(str(exc)) from None
    try:
        root = ET.fromstring(raw)
    except ET.ParseError:
        return  # MuJoCo's parser names the line
    if root.tag != "robot":
        return
    for element in ("link", "joint"):
        names = [e.get("name") for e in root.findall(element)]
        seen: set[str | None] = set()
        for name in names:
            if name in seen:
                raise ModelError(f"{path}: repeated {element} name {name!r} ({names.count(name)} "
                                 f"<{element}> elements); each {element} needs its own name")
            seen.add(name)
    for joint in root.findall("joint"):
        jname, kind = joint.get("name"), joint.get("type")
        what = f"joint {jname!r}"
        mimic = joint.find("mimic")
        if mimic is not None:
            raise ModelError(f"{path}: {what} <mimic>s joint {mimic.get('joint')!r}; MuJoCo's URDF "
                             "import would make it an independent joint, so the coupling is refused "
                             "rather than dropped (state it in an MJCF model as <equality><joint "
                             "joint1=... joint2=... polycoef=.../>)")
        if kind in _UNMODELLED:
            parent = joint.find("parent")
            child = joint.find("child")
            raise ModelError(
                f"{path}: {what} is {kind} (between {parent.get('link') if parent is not None else '?'!r} "
                f"and {child.get('link') if child is not None else '?'!r}): MuJoCo's URDF import does not "
                f"model its {_UNMODELLED[kind]} degrees of freedom (the body would lose them); use "
                "revolute, continuous, prismatic or fixed joints, or an MJCF model")
        limit = joint.find("limit")
        if limit is not None and kind in ("revolute", "prismatic"):
            lower = _number(path, limit, "lower", what)
            upper = _number(path, limit, "upper", what)
            if lower is not None and upper is not None and lower > upper:
                raise ModelError(f"{path}: {what}: limit lower={lower:g} > upper={upper:g} (MuJoCo "
                                 "would drop the limit); swap them")
        dynamics = joint.find("dynamics")
        if dynamics is not None:
            for attr in ("damping", "friction"):
                value = _number(path, dynamics, attr, what)
                if value is not None and not value >= 0:
                    raise ModelError(f"{path}: {what}: <dynamics {attr}={value:g}> must be >= 0 (a "
                                     f"negative {attr} feeds energy in)")


def is_urdf(path: str | Path) -> bool:
    """Whether ``path`` names a URDF file (by its suffix)."""
    return Path(path).suffix.lower() in URDF_SUFFIXES


# --- example-robot-data -----------------------------------------------------------------------


def erd_root() -> Path:
    """The ``share/example-robot-data`` folder of the installed package (its ``robots/`` inside).

    Raises
    ------
    ModelError
        When the optional package is not installed (the message says how to install it).
    """
    try:
        dist = metadata.distribution(ERD_DISTRIBUTION)
    except metadata.PackageNotFoundError:
        raise ModelError(f"erd: models need the optional package {ERD_DISTRIBUTION}: {ERD_INSTALL}") from None
    root = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data")))
    if not (root / "robots").is_dir():
        raise ModelError(f"{ERD_DISTRIBUTION} {dist.version} is installed but has no robots/ folder "
                         f"under {root}")
    return root


def _erd_files() -> list[Path]:
    return sorted((erd_root() / "robots").rglob("*.urdf"))


def erd_models() -> list[str]:
    """Names ``erd:`` accepts: each URDF's stem, ``<package folder>/<stem>`` where stems repeat."""
    files = _erd_files()
    stems = [p.stem for p in files]
    out = []
    for p in files:
        out.append(p.stem if stems.count(p.stem) == 1 else f"{p.relative_to(erd_root() / 'robots').parts[0]}/"
                   f"{p.stem}")
    return sorted(out)


def erd_path(name: str) -> Path:
    """The URDF file of ``erd:<name>`` (the ``erd:`` prefix optional).

    ``name`` is a file stem (``panda``), a stem without its ``_robot`` suffix (``ur5``), or
    ``<package folder>/<stem>`` (``ur_description/ur5_robot``).
    """
    name = name[len(ERD_PREFIX):] if name.startswith(ERD_PREFIX) else name
    name = name.removesuffix(".urdf")
    files = _erd_files()
    folder, _, stem = name.rpartition("/")
    robots = erd_root() / "robots"
    for candidate in (stem, f"{stem}_robot"):
        hits = [p for p in files if p.stem == candidate
                and (not folder or p.relative_to(robots).parts[0] == folder)]
        if len(hits) == 1:
            return hits[0]
        if len(hits) > 1:
            options = ", ".join(f"{ERD_PREFIX}{p.relative_to(robots).parts[0]}/{p.stem}" for p in hits)
            raise ModelError(f"{ERD_PREFIX}{name} is ambiguous: {options}")
    raise ModelError(f"no URDF {ERD_PREFIX}{name} in {ERD_DISTRIBUTION} (available: "
                     f"{', '.join(ERD_PREFIX + m for m in erd_models())})")


# --- package:// URIs ----------------------------------------------------------------------------


def _package_name(folder: Path) -> str | None:
    manifest = folder / "package.xml"
    if not manifest.is_file():
        return None
    try:
        name = ET.parse(manifest).getroot().findtext("name")
    except (ET.ParseError, OSError):
        return None
    return name.strip() if name else None


def package_dir(package: str, urdf: str | Path) -> Path | None:
    """The folder of ROS package ``package`` as seen from the URDF file ``urdf`` (or None).

    Search order: the URDF's ancestors (a folder named ``package`` or whose ``package.xml``
    names it), a folder ``package`` beside one of the ancestors, each ``ROS_PACKAGE_PATH``
    entry (the folder itself or its child ``package``), the ``example-robot-data`` install.
    """
    here = Path(urdf).resolve().parent
    for folder in (here, *here.parents):
        if folder.name == package or _package_name(folder) == package:
            return folder
        if (folder / package).is_dir():
            return folder / package
    for entry in filter(None, os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep)):
        root = Path(entry)
        if root.name == package and root.is_dir():
            return root
        if (root / package).is_dir():
            return root / package
    if package == ERD_DISTRIBUTION:
        try:
            return erd_root()
        except ModelError:
            return None
    return None


def resolve_uri(uri: str, urdf: str | Path) -> Path | None:
    """The file a URDF mesh ``filename`` refers to, or None when it cannot be found."""
    match = _PACKAGE_URI.match(uri)
    if match:
        root = package_dir(match.group(1), urdf)
        path = None if root is None else root / match.group(2)
    elif uri.startswith("file://"):
        path = Path(uri[len("file://"):])
    else:
        path = Path(uri)
        if not path.is_absolute():
            path = Path(urdf).resolve().parent / path
    return path if path is not None and path.is_file() else None


def prepare_urdf(spec: mujoco.MjSpec, urdf: str | Path) -> list[str]:
    """Make a spec parsed from ``urdf`` compile as the URDF means it (in place).

    Resolves every mesh file (see the module docstring), drops the meshes that cannot be
    found or read and the geoms that use them, and switches ``inertiafromgeom`` off.

    Also ignores a ``<mujoco><compiler>`` extension that rewrites inertials, drops the
    unusable inertia of a body welded to the world and gives massless moving links
    :data:`MASSLESS_MASS` (see the module docstring), each with a note.

    Returns
    -------
    list of str
        One note per change, naming what and why.
    """
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    notes = _keep_urdf_inertials(spec, urdf)
    dropped = set()
    for mesh in list(spec.meshes):
        path = resolve_uri(mesh.file, urdf)
        if path is None:
            why = "not found"
        elif path.suffix.lower() not in MESH_SUFFIXES:
            why = f"a {path.suffix or 'suffix-less'} file, which MuJoCo does not read"
        else:
            mesh.file = str(path)
            continue
        notes.append(f"{urdf}: mesh {mesh.file!r} {why}; dropped with its geoms (URDF masses come "
                     "from <inertial>, so the dynamics do not change; contacts with it do)")
        dropped.add(mesh.name)
        spec.delete(mesh)
    if dropped:
        for geom in list(spec.geoms):
            if geom.type == mujoco.mjtGeom.mjGEOM_MESH and geom.meshname in dropped:
                spec.delete(geom)
    return notes


def _moves(body: mujoco.MjsBody) -> bool:
    while body is not None and body.name != "world":
        if len(body.joints):
            return True
        body = body.parent
    return False


def _usable_inertia(body: mujoco.MjsBody) -> bool:
    """Whether MuJoCo's compiler accepts ``body``'s explicit inertia (positive, A + B >= C)."""
    import numpy as np

    full = np.asarray(body.fullinertia, float)
    if np.all(np.isfinite(full)):
        ixx, iyy, izz, ixy, ixz, iyz = full
        moments = np.linalg.eigvalsh(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
    else:
        moments = np.sort(np.asarray(body.inertia, float))
    scale = max(float(np.max(np.abs(moments))), 1e-300)
    return bool(body.mass > 0 and moments[0] > 0
                and moments[0] + moments[1] >= moments[2] - 1e-9 * scale)


def _fused_mass(body: mujoco.MjsBody, fuse: bool) -> float:
    """``body``'s mass plus (when static bodies are fused) that of its welded children."""
    own = float(body.mass) if body.explicitinertial else 0.0
    if not fuse:
        return own
    return own + sum(_fused_mass(c, fuse) for c in body.bodies if not len(c.joints))


def _keep_urdf_inertials(spec: mujoco.MjSpec, urdf: str | Path) -> list[str]:
    import math

    notes = []
    c = spec.compiler
    rewrites = [f"{k}={v:g}" for k, v, off in (("boundmass", c.boundmass, 0.0),
                                              ("boundinertia", c.boundinertia, 0.0),
                                              ("settotalmass", c.settotalmass, -1.0)) if v != off]
    if c.balanceinertia:
        rewrites.append("balanceinertia=true")
    if rewrites:
        c.boundmass, c.boundinertia, c.settotalmass, c.balanceinertia = 0.0, 0.0, -1.0, False
        notes.append(f"{urdf}: its <mujoco><compiler {' '.join(rewrites)}/> would rewrite the links' "
                     "<inertial> values; ignored, so the model (and --truth) hold the URDF's own")
    for body in spec.bodies:
        if body.name == "world" or _moves(body) or not body.explicitinertial or _usable_inertia(body):
            continue
        body.explicitinertial = False
        body.mass = 0.0
        body.fullinertia = [math.nan] * 6
        body.inertia = [0.0, 0.0, 0.0]
        notes.append(f"{urdf}: link {body.name!r} is welded to the world and its <inertial> is not a "
                     "physical one (MuJoCo refuses it); ignored, as it plays no part in any joint torque")
    massless = []
    for body in spec.bodies:
        if body.name == "world" or not len(body.joints):
            continue
        if _fused_mass(body, bool(c.fusestatic)) <= 0:
            body.explicitinertial = True
            body.mass = MASSLESS_MASS
            body.fullinertia = [math.nan] * 6
            body.inertia = [MASSLESS_INERTIA] * 3
            massless.append(body.name)
    if massless:
        notes.append(f"{urdf}: link(s) {', '.join(map(repr, massless))} have no <inertial> (massless in the "
                     f"URDF); MuJoCo refuses a massless moving body, so each gets {MASSLESS_MASS:g} kg "
                     f"and {MASSLESS_INERTIA:g} kg m^2, which no joint torque can tell from zero")
    return notes
