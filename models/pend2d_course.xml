<!--
  pend2d_course: the course's ball-throwing 2-link pendulum, reproduced exactly.

  The course simulated, per control step i (dt = 0.01 s):

    arm   qd[i+1] = qd[i] + u[i] dt,   q[i+1] = q[i] + qd[i+1] dt        (unit inertia,
          no gravity, no coupling between the joints)
    ball  sits on the end effector up to the release, then
          b[i+1] = b[i] + bd[i] dt,   bd[i+1] = bd[i] - (0, 10 dt)        (explicit Euler)

  How this model makes MuJoCo compute exactly that:

  * integrator="Euler" is semi-implicit Euler (velocity first, then position
    with the new velocity) - the arm update above. No joint damping, so no
    implicit damping term enters.
  * Hinges j1, j2 (about +y, the arm moves in the x-z plane) carry armature 1
    (kg m^2) and the links a mass and inertia of 1e-12 (MuJoCo rejects zero
    mass on a moving body), so the joint-space inertia is diag(1, 1) up to
    ~1e-12 and the Coriolis/centrifugal coupling is ~1e-12 as well.
  * The arm links have gravcomp="1": gravity (10 m/s^2, the course's value)
    acting on their 1e-12 kg is cancelled, the arm feels no gravity.
  * PD law u = Kp (qdes - q) + Kd (qddes - qd) (qddes: the DMP's desired
    velocity), Kp = 1400, Kd = 2 sqrt(1400),
    as a position actuator (ctrl = qdes) plus a velocity actuator
    (ctrl = desired velocity) per joint, evaluated inside mj_step.
  * Link lengths 1 m: with the hinge about +y, the tip of a link along +z
    rotated by angle a is (sin a, 0, cos a), i.e. the course's
    p(q) = sum_k (sin(q1+..+qk), cos(q1+..+qk)) in the (x, z) plane.
  * The ball is a separate tree: two slide joints bx, bz (world x and z),
    mass 1 kg, no armature, so its joint-space inertia is exactly 1 and gravity
    gives it exactly -10 m/s^2 in z. While it is held, its state is the end
    effector's (read from the arm); at the release robolearn.throw gives the
    ball body the end effector position and velocity and MuJoCo integrates the
    flight. The course's ball update is explicit Euler while MuJoCo's is
    semi-implicit; the two position sequences coincide when the MuJoCo velocity
    is the course velocity plus (0, 10 dt) (one gravity increment ahead), which
    robolearn.throw adds at the release and removes when reporting velocities.
  * Contacts are disabled: the course has no ground.
  * The target (2, 1) is a site for rendering only.
-->
<mujoco model="pend2d_course">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" gravity="0 0 -10" integrator="Euler">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>

  <default>
    <geom contype="0" conaffinity="0" mass="0"/>
    <joint armature="1" damping="0"/>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.92 0.92 0.92" rgb2="0.85 0.85 0.85"
             width="512" height="512"/>
    <material name="grid" texture="grid" texrepeat="8 8"/>
  </asset>

  <worldbody>
    <light pos="0 -6 4" dir="0 1 -0.6" directional="true" castshadow="false"/>
    <geom name="backdrop" type="plane" pos="0 1 0" zaxis="0 -1 0" size="5 5 0.1" material="grid"/>
    <site name="target" pos="2 0 1" size="0.1" rgba="0.9 0.1 0.1 1"/>
    <site name="shoulder_marker" pos="0 0 0" size="0.05" rgba="0.2 0.2 0.2 1"/>
    <body name="link1" pos="0 0 0" gravcomp="1">
      <joint name="j1" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0.5" mass="1e-12" diaginertia="1e-12 1e-12 1e-12"/>
      <geom type="capsule" fromto="0 0 0 0 0 1" size="0.04" rgba="0.2 0.4 0.8 1"/>
      <body name="link2" pos="0 0 1" gravcomp="1">
        <joint name="j2" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0.5" mass="1e-12" diaginertia="1e-12 1e-12 1e-12"/>
        <geom type="capsule" fromto="0 0 0 0 0 1" size="0.035" rgba="0.3 0.6 0.9 1"/>
        <site name="ee" pos="0 0 1" size="0.02"/>
      </body>
    </body>
    <body name="ball" pos="0 0 0">
      <joint name="bx" type="slide" axis="1 0 0" armature="0"/>
      <joint name="bz" type="slide" axis="0 0 1" armature="0"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1e-3 1e-3 1e-3"/>
      <geom type="sphere" size="0.08" rgba="0.95 0.6 0.1 1"/>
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
