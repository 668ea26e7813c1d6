<!-- Wedge: a 200 x 120 mm block whose top slopes along x, from 40 mm high at x = -100 mm to
     100 mm at x = +100 mm (16.7 deg: a 3:10 slope). Its front top edge is a sloped straight task
     edge between the sloped top and the vertical front; the tool's normal there is the sloped
     face's. All sizes are this project's choice. Frame: bottom centre, z up. MuJoCo collides a
     mesh as its convex hull; the wedge is convex, but like every mesh workpiece it does not
     collide (contype 0): the pen and the tool move on it without pushing it. -->
<mujoco>
  <asset>
    <!-- vertices: bottom 0-3, top 4-7 (front-left, front-right, back-right, back-left) -->
    <mesh name="wedge_200x120"
          vertex="-0.1 -0.06 0   0.1 -0.06 0   0.1 0.06 0   -0.1 0.06 0
                  -0.1 -0.06 0.04   0.1 -0.06 0.1   0.1 0.06 0.1   -0.1 0.06 0.04"
          face="0 3 2  0 2 1   4 5 6  4 6 7   0 1 5  0 5 4   3 7 6  3 6 2
                0 4 7  0 7 3   1 2 6  1 6 5"/>
  </asset>
  <custom>
    <!-- task:NAME, per vertex: x y z (m) and the surface normal the tool works against -->
    <text name="task:top_front_edge"
          data="-0.1 -0.06 0.04  -0.287348 0 0.957826
                 0.1 -0.06 0.1   -0.287348 0 0.957826"/>
    <text name="task:top_corner"
          data="-0.1 -0.06 0.04  -0.287348 0 0.957826
                 0.1 -0.06 0.1   -0.287348 0 0.957826
                 0.1  0.06 0.1   -0.287348 0 0.957826"/>
  </custom>
  <worldbody>
    <geom name="wp_body" type="mesh" mesh="wedge_200x120" contype="0" conaffinity="0"
          material="workpiece"/>
  </worldbody>
</mujoco>
