<!-- Free-form piece: a 240 x 100 mm slab whose top is a wave, z = 60 + 15 sin(2 pi x / 160 mm)
     mm (mesh `wave_slab` in assets.xml). Its front top edge is a curved 3D task edge. MuJoCo
     collides meshes as their convex hull, so this piece does not collide (contype 0); it is
     rendered and ray-cast as the exact triangles. Frame: bottom centre, z up. -->
<mujoco>
  <geom name="wp_body" type="mesh" mesh="wave_slab" contype="0" conaffinity="0" material="workpiece"/>
</mujoco>
