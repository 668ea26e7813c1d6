<!-- Cylinder of 150 mm diameter, 100 mm high (thesis §8.1 case study: a circular edge of about
     150 mm diameter; the height is an ESTIMATE). Frame: bottom centre, z up. -->
<mujoco>
  <geom name="wp_body" type="cylinder" size="0.075 0.05" pos="0 0 0.05" material="workpiece"/>
</mujoco>
