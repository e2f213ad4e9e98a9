<mujoco model="mesh_round_can">
  <compiler angle="radian" meshdir="." />
  <default>
    <default class="object_collision">
      <geom type="mesh" group="3" density="0" />
    </default>
    <default class="object_visual">
      <geom type="mesh" group="2" contype="0" conaffinity="0" density="0" />
    </default>
  </default>
  <asset>
    <mesh name="object_visual" file="mesh.obj" />
    <mesh name="object_hull_000" file="hull_000.stl" />
  </asset>
  <worldbody>
    <body name="object">
      <freejoint name="object_free" />
      <inertial pos="0 0 0" mass="0.169112361" fullinertia="0.000186444876 0.000186444876 9.10358088e-05 -5.51453742e-23 -0 1.10290748e-22" />
      <geom class="object_visual" name="object_visual" mesh="object_visual" />
      <geom class="object_collision" name="object_hull_000" mesh="object_hull_000" />
    </body>
  </worldbody>
</mujoco>
