"""A spatial 3R URDF arm shared by the URDF, log and payload tests."""

from __future__ import annotations

_LINK = """  <link name="{name}">
    <inertial><origin xyz="{com}" rpy="0.1 -0.2 0.3"/><mass value="{mass}"/>
      <inertia ixx="{ixx}" ixy="0.001" ixz="-0.002" iyy="{iyy}" iyz="0.0015" izz="{izz}"/></inertial>
    {geometry}
  </link>
"""
_JOINT = """  <joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>
    <limit lower="-2.5" upper="2.5" effort="100" velocity="5"/><dynamics damping="{damping}"/></joint>
"""


def arm_urdf(geometry: str = "") -> str:
    """A spatial 3R arm with full (non-diagonal) inertias, tilted joint frames and an unaligned
    axis, optionally with the same ``<collision>`` geometry on every link."""
    links = [("base", "0 0 0.05", 2.0, 0.02, 0.03, 0.025),
             ("upper", "0.02 0.01 0.15", 1.5, 0.04, 0.05, 0.03),
             ("fore", "0.1 -0.01 0.02", 1.0, 0.02, 0.03, 0.035),
             ("hand", "0.0 0.03 0.04", 0.5, 0.01, 0.012, 0.011)]
    joints = [("j1", "base", "upper", "0 0 0.1", "0 0 0", "0 0 1", 0.1),
              ("j2", "upper", "fore", "0 0.05 0.3", "0.2 0 0", "0 1 0", 0.2),
              ("j3", "fore", "hand", "0.25 0 0", "0 0.3 -0.1", "0.6 0 0.8", 0.0)]
    body = "".join(_LINK.format(name=n, com=c, mass=m, ixx=a, iyy=b, izz=z, geometry=geometry)
                   for n, c, m, a, b, z in links)
    body += "".join(_JOINT.format(name=n, parent=p, child=c, xyz=x, rpy=r, axis=a, damping=d)
                    for n, p, c, x, r, a, d in joints)
    return f'<?xml version="1.0"?>\n<robot name="arm3">\n{body}</robot>\n'
