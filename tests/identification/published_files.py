"""The published robot files of ``tests/identification/published`` and stand-ins for their meshes."""

from __future__ import annotations

import shutil
import struct
from pathlib import Path

import mujoco

PUBLISHED = Path(__file__).resolve().parent / "published"
XARM7 = PUBLISHED / "ufactory_xarm7" / "xarm7_nohand.xml"
PANDA = PUBLISHED / "franka_emika_panda" / "panda.xml"
UR5E = PUBLISHED / "universal_robots_ur5e" / "ur5e.xml"
IIWA14 = PUBLISHED / "kuka_iiwa_14" / "iiwa14.xml"
ALL = (XARM7, PANDA, UR5E, IIWA14)

#: A tetrahedron, 5 cm on a side: the smallest closed mesh MuJoCo accepts.
_VERTICES = ((0.0, 0.0, 0.0), (0.05, 0.0, 0.0), (0.0, 0.05, 0.0), (0.0, 0.0, 0.05))
_FACES = ((0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3))


def stand_in_stl() -> bytes:
    """A valid binary STL of the tetrahedron."""
    out = bytearray(b"robolearn stand-in mesh".ljust(80, b" ")) + struct.pack("<I", len(_FACES))
    for face in _FACES:
        out += struct.pack("<3f", 0.0, 0.0, 0.0)  # MuJoCo recomputes normals
        for v in face:
            out += struct.pack("<3f", *_VERTICES[v])
        out += struct.pack("<H", 0)
    return bytes(out)


def stand_in_obj() -> str:
    """The tetrahedron as a Wavefront OBJ."""
    return "".join(f"v {x} {y} {z}\n" for x, y, z in _VERTICES) + "".join(
        f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in _FACES)


def with_stand_in_meshes(xml: Path, folder: Path) -> Path:
    """A copy of ``xml`` in ``folder`` with a stand-in file under each mesh's own file name."""
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / xml.name
    shutil.copyfile(xml, target)
    spec = mujoco.MjSpec.from_file(str(xml))
    for mesh in spec.meshes:
        path = folder / (spec.meshdir or "") / mesh.file
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix.lower() == ".stl":
            path.write_bytes(stand_in_stl())
        else:
            path.write_text(stand_in_obj())
    return target
