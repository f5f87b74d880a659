<!--
  Spinbot: the 3-DoF robot of the course's model-learning exercise.

  q1  prismatic, along world z  (m)    lifts everything
  q2  revolute, about z          (rad)  spins the arm
  q3  prismatic, radial          (m)    along the rotated arm's x axis

  Point mass m1 sits at joint 2 (origin of the carriage), point mass m2 at
  the end effector E, a distance q3 from the spin axis. With g along -z the
  inverse dynamics are the sheet's closed form

    u1 = (m1 + m2) (ddq1 + g)
    u2 = m2 (2 dq3 dq2 q3 + q3^2 ddq2)
    u3 = m2 (ddq3 - q3 dq2^2)

  MuJoCo rejects moving bodies whose mass or inertia are below mjMINVAL, so
  the turntable gets mass EPS and every body diagonal inertia EPS, EPS = 1e-12
  (kg, kg m^2). The deviation from the closed form is then bounded by
  |du1| <= EPS |ddq1 + g|, |du2| <= 3 EPS |ddq2| and |du3| = 0: below 1e-10
  for the accelerations the data sets contain.

  The joint ranges are generous (+-10 m; q2 unlimited) and the generated
  data stay inside a much smaller workspace box, so no limit constraint ever
  enters the dynamics. The first joint sits on a direct child of worldbody
  so that pinocchio.buildModelFromMJCF reads the same chain.

  Masses and g are defaults; robolearn.spinbot.model.spinbot_spec(m1=..., m2=..., g=...)
  builds variants without editing this file.
-->
<mujoco model="spinbot">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81" integrator="RK4"/>

  <worldbody>
    <body name="carriage" pos="0 0 0">
      <joint name="q1" type="slide" axis="0 0 1" range="-10 10"/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="1e-12 1e-12 1e-12"/>
      <geom type="sphere" size="0.04" contype="0" conaffinity="0" rgba="0.8 0.3 0.2 1" mass="0"/>
      <body name="turntable" pos="0 0 0">
        <joint name="q2" type="hinge" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="1e-12" diaginertia="1e-12 1e-12 1e-12"/>
        <body name="arm" pos="0 0 0">
          <joint name="q3" type="slide" axis="1 0 0" range="-10 10"/>
          <inertial pos="0 0 0" mass="1.5" diaginertia="1e-12 1e-12 1e-12"/>
          <geom type="capsule" fromto="-0.6 0 0 0 0 0" size="0.01" contype="0" conaffinity="0" rgba="0.5 0.5 0.5 1" mass="0"/>
          <site name="E" pos="0 0 0" size="0.03" rgba="0.2 0.4 0.8 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Target box of generated movements (q1 low high, q2 low high, q3 low high), read by
       robolearn.simulate.default_workspace; q3 stays clear of the spin axis. -->
  <custom>
    <numeric name="workspace" data="0 0.25  -1 1  0.3 0.8"/>
  </custom>

  <actuator>
    <motor name="u1" joint="q1"/>
    <motor name="u2" joint="q2"/>
    <motor name="u3" joint="q3"/>
  </actuator>
</mujoco>
