<mujoco model="paper_nonlinear_vessel">
  <!-- Model-scale surface vessel, the paper's vessel 2 (nonlinear damping).

       Planar: slide x, slide y (world axes) and yaw hinge at the centre of mass, so
       qpos = (x, y, theta) and qvel is the world-frame velocity. The hull ellipsoid is
       also the shape MuJoCo's fluid model uses (plant mujoco-fluid). The inertial below
       is nominal: the scene compiler replaces it by the scene's m11 (mass, kg) and m33
       (yaw inertia, kg m^2), and the code reads both back from the compiled model. -->
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="vessel">
      <joint damping="0" armature="0" frictionloss="0"/>
      <site group="4" size="0.01"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
      <default class="hull">
        <geom type="ellipsoid" contype="0" conaffinity="0" group="3" fluidshape="ellipsoid"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="paint" rgba="1 1 1 1" specular="0.15" shininess="0.2"/>
    <material name="deck" rgba="0.92 0.92 0.9 1" specular="0.1"/>
    <material name="trim" rgba="0.15 0.15 0.18 1"/>
  </asset>

  <worldbody>
    <body name="vessel" childclass="vessel">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1.317" diaginertia="0.926 0.926 0.926"/>
      <!-- 0.50 m long, 0.13 m beam: displaced volume of the ellipsoid ~ 2.4 l -->
      <geom name="hull" class="hull" size="0.25 0.065 0.035"/>
      <geom name="hull_visual" class="visual" type="ellipsoid" material="paint" size="0.25 0.065 0.035" rgba="0.8 0.2 0.2 1"/>
      <geom name="deckhouse" class="visual" type="box" size="0.07 0.035 0.02" pos="-0.04 0 0.04" material="deck"/>
      <geom name="bow" class="visual" type="sphere" size="0.012" pos="0.215 0 0.032" material="trim"/>
      <site name="thrust" pos="-0.25 0 0"/>
    </body>
  </worldbody>

  <actuator>
    <!-- surge force along the body x axis through the stern (N), yaw moment (N m) -->
    <motor name="surge" site="thrust" gear="1 0 0 0 0 0"/>
    <motor name="yaw" joint="yaw"/>
  </actuator>
</mujoco>
