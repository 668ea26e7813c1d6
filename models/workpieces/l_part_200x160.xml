<!-- L-shaped part: an L of 200 x 160 mm outside, both arms 70 mm wide, 60 mm high (extruded).
     Its inner corner is a concave turn of the top outline: the tool follows the top edge into
     the corner and out along the other arm. All sizes are this project's choice. Frame: the
     centre of the L's bounding box at the bottom, z up. MuJoCo collides a mesh as its convex
     hull, which would fill the L's inside corner: the part does not collide (contype 0); it is
     rendered and ray-cast as the exact triangles. -->
<mujoco>
  <asset>
    <!-- outline (counter-clockwise from above, mm): (-100,-80) (100,-80) (100,-10) (-30,-10)
         (-30,80) (-100,80); vertices 0-5 on top (z 60 mm), 6-11 the same at the bottom -->
    <mesh name="l_part_200x160"
          vertex="-0.1 -0.08 0.06   0.1 -0.08 0.06   0.1 -0.01 0.06
                  -0.03 -0.01 0.06   -0.03 0.08 0.06   -0.1 0.08 0.06
                  -0.1 -0.08 0   0.1 -0.08 0   0.1 -0.01 0
                  -0.03 -0.01 0   -0.03 0.08 0   -0.1 0.08 0"
          face="0 1 2  0 2 3  0 3 4  0 4 5
                6 8 7  6 9 8  6 10 9  6 11 10
                6 7 1  6 1 0   7 8 2  7 2 1   8 9 3  8 3 2
                9 10 4  9 4 3   10 11 5  10 5 4   11 6 0  11 0 5"/>
  </asset>
  <custom>
    <!-- task:NAME, per vertex: x y z (m) and the surface normal the tool works against -->
    <text name="task:top_front_edge"
          data="-0.1 -0.08 0.06  0 0 1   0.1 -0.08 0.06  0 0 1"/>
    <text name="task:inner_corner"
          data="0.1 -0.01 0.06  0 0 1   -0.03 -0.01 0.06  0 0 1   -0.03 0.08 0.06  0 0 1"/>
    <text name="task:top_outline"
          data="-0.1 -0.08 0.06  0 0 1   0.1 -0.08 0.06  0 0 1   0.1 -0.01 0.06  0 0 1
                -0.03 -0.01 0.06  0 0 1   -0.03 0.08 0.06  0 0 1   -0.1 0.08 0.06  0 0 1
                -0.1 -0.08 0.06  0 0 1"/>
  </custom>
  <worldbody>
    <geom name="wp_body" type="mesh" mesh="l_part_200x160" contype="0" conaffinity="0"
          material="workpiece"/>
  </worldbody>
</mujoco>
