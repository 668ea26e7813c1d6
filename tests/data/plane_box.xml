<!-- Test scene for headless depth rendering: a floor plane at z = 0, a 0.2 x 0.2 x 0.1 m box
     whose top face is at z = 0.1, a camera looking straight down from 1 m and one tilted. -->
<mujoco model="plane_box">
  <compiler angle="radian"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <map znear="0.01" zfar="5"/>
  </visual>
  <statistic extent="2" center="0 0 0"/>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="5 5 0.1"/>
    <geom name="box" type="box" pos="0.25 0 0.05" size="0.1 0.1 0.05"/>
    <!-- MuJoCo cameras look along their -z axis with +y up. -->
    <camera name="down" pos="0 0 1" xyaxes="1 0 0 0 1 0" fovy="45"/>
    <!-- Tilted 30 degrees about the world x axis, 1.2 m up, looking down and forward (+y). -->
    <camera name="tilted" pos="0 -0.3 1.2" xyaxes="1 0 0 0 0.866025403784 0.5" fovy="45"/>
  </worldbody>
</mujoco>
