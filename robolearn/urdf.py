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

    Returns
    -------
    list of str
        One note per dropped mesh, naming its URI and why.
    """
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    notes, dropped = [], set()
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
