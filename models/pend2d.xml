<!--
  pend2d: the ball-throwing 2-link pendulum with real rigid-body physics
  (robolearn.throw profile "physical").

  Arm (planar, in the x-z plane, hinges about +y, shoulder at the origin):
    link1, link2   1 m long, 1 kg solid cylinders of radius 0.02 m, centre of
                   mass at mid-length; inertia about the centre
                   I_perp = m (3 r^2 + L^2) / 12 = 0.0834333 kg m^2 (x and y),
                   I_axis = m r^2 / 2 = 0.0002 kg m^2 (z, along the rod).
                   No armature, damping or friction: the arm's standard
                   parameters reduce to the usual 6 base parameters of a
                   planar 2R arm under gravity.
    q = 0          arm straight up; the throw starts at q = (-pi, 0), hanging down.
    gravity        9.81 m/s^2 along -z, on arm and ball.
    gravcomp       link bodies gravcomp="1" with joint actuatorgravcomp="true":
                   MuJoCo adds the exact gravity torque of the links to the
                   actuator forces (qfrc_actuator), so it counts as torque and
                   obeys the joints' actuator force range (torque limits, off
                   by default; robolearn.throw sets jnt_actfrcrange when asked).
                   The ball is not compensated: the arm carries its weight.
    actuators      PD per joint as a position actuator (kp = 1400 N m/rad,
                   ctrl = desired angle) plus a velocity actuator
                   (kv = 2 sqrt(1400) N m s/rad, ctrl = desired velocity).
  Ball: a sphere of radius 0.05 m and 0.1 kg (default class "ball", the one
    definition of its geometry and mass), centre at link2's tip (0 0 1 in
    link2's frame, the site "ee").
    Held (t < release time, 0.5 s): the ball is rigidly part of link 2, the
      exact rigid-body model of a rigid grasp. robolearn.throw.hold builds that
      model from this file: the free ball body below is replaced by a body of
      the same class fixed in link2 at the tip (a body without a joint: its mass
      and inertia join link 2 in the kinematic tree; no equality constraint).
    Released: from the release time on, the ball is the free body below
      (freejoint), started from link2's tip pose and its linear and angular
      velocity at that instant (robolearn.throw.hold.flight_states), and MuJoCo
      integrates the flight. Until 2026-12 a soft weld equality held the ball
      (solref 0.004 s), which let it lag behind the tip in fast throws;
      robolearn.throw.reference.weld_model rebuilds that model for comparisons
      (docs/throw.md gives the measured difference).
  Ground: plane at z = -2.5 (below the hanging ball), contacts off by default
    (conaffinity 0); ThrowEnv(..., ground=True) enables ball-ground contact.
    The held ball cannot reach it (the tip is at most 2 m from the shoulder).
  Integration: implicitfast, timestep 0.002 s, 5 physics steps per 0.01 s
    control step (controls held).
  Target (2, 1): a site for rendering.
-->
<mujoco model="pend2d">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="implicitfast"/>

  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>

  <default>
    <geom contype="0" conaffinity="0"/>
    <default class="ball">
      <geom type="sphere" size="0.05" mass="0.1" rgba="0.95 0.6 0.1 1" contype="1" conaffinity="1"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.92 0.92 0.92" rgb2="0.85 0.85 0.85"
             width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>

  <worldbody>
    <light pos="0 -6 4" dir="0 1 -0.6" directional="true" castshadow="false"/>
    <geom name="backdrop" type="plane" pos="0 1 0" zaxis="0 -1 0" size="5 5 0.1" material="grid"
          mass="0"/>
    <geom name="ground" type="plane" pos="0 0 -2.5" size="5 5 0.1" rgba="0.6 0.7 0.6 1"
          mass="0"/>
    <site name="target" pos="2 0 1" size="0.1" rgba="0.9 0.1 0.1 1"/>
    <site name="shoulder_marker" pos="0 0 0" size="0.05" rgba="0.2 0.2 0.2 1"/>
    <body name="link1" pos="0 0 0" gravcomp="1">
      <joint name="j1" type="hinge" axis="0 1 0" actuatorgravcomp="true"/>
      <inertial pos="0 0 0.5" mass="1" diaginertia="0.0834333333 0.0834333333 0.0002"/>
      <geom type="capsule" fromto="0 0 0 0 0 1" size="0.04" rgba="0.2 0.4 0.8 1" mass="0"/>
      <body name="link2" pos="0 0 1" gravcomp="1">
        <joint name="j2" type="hinge" axis="0 1 0" actuatorgravcomp="true"/>
        <inertial pos="0 0 0.5" mass="1" diaginertia="0.0834333333 0.0834333333 0.0002"/>
        <geom type="capsule" fromto="0 0 0 0 0 1" size="0.035" rgba="0.3 0.6 0.9 1" mass="0"/>
        <site name="ee" pos="0 0 1" size="0.02"/>
      </body>
    </body>
    <body name="ball" pos="0 0 2">
      <freejoint name="ball"/>
      <geom name="ball" class="ball"/>
    </body>
  </worldbody>

  <actuator>
    <position name="p1" joint="j1" kp="1400"/>
    <position name="p2" joint="j2" kp="1400"/>
    <velocity name="v1" joint="j1" kv="74.83314773547883"/>
    <velocity name="v2" joint="j2" kv="74.83314773547883"/>
  </actuator>

  <sensor>
    <jointactuatorfrc name="u1" joint="j1"/>
    <jointactuatorfrc name="u2" joint="j2"/>
  </sensor>
</mujoco>
