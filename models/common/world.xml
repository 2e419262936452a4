<mujoco model="formation_world">
  <!-- The world every scene is compiled into: water, light and a top-down camera
       that follows the formation's centre of mass (trackcom on the world body). -->
  <option gravity="0 0 0" integrator="RK4">
    <flag autoreset="disable"/>
  </option>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="90" elevation="-90"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
    <quality shadowsize="0"/>
  </visual>

  <asset>
    <!-- 0.5 m checker squares: a visible length scale under the moving formation -->
    <texture name="water" type="2d" builtin="checker" rgb1="0.20 0.42 0.62" rgb2="0.17 0.37 0.56"
             width="256" height="256"/>
    <material name="water" texture="water" texrepeat="1 1" texuniform="true" reflectance="0"/>
  </asset>

  <worldbody>
    <light name="sun" directional="true" pos="0 0 20" dir="0 0 -1" diffuse="0.45 0.45 0.45" specular="0 0 0" castshadow="false"/>
    <geom name="water" type="plane" size="0 0 0.05" material="water" contype="0" conaffinity="0" group="1"/>
    <camera name="top" mode="trackcom" pos="0 0 12" xyaxes="1 0 0 0 1 0" fovy="45"/>
  </worldbody>
</mujoco>
