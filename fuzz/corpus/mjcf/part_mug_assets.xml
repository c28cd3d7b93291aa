<!-- The mug's convex pieces (see ../make_assets.py). Included by ../shelf_world.xml; the
     files resolve against its compiler meshdir. -->
<mujoco>
  <asset>
    <mesh name="mug_base" file="mug_base.obj"/>
    <mesh name="mug_wall_00" file="mug_wall_00.obj"/>
    <mesh name="mug_wall_01" file="mug_wall_01.obj"/>
    <mesh name="mug_wall_02" file="mug_wall_02.obj"/>
    <mesh name="mug_wall_03" file="mug_wall_03.obj"/>
    <mesh name="mug_wall_04" file="mug_wall_04.obj"/>
    <mesh name="mug_wall_05" file="mug_wall_05.obj"/>
    <mesh name="mug_wall_06" file="mug_wall_06.obj"/>
    <mesh name="mug_wall_07" file="mug_wall_07.obj"/>
    <mesh name="mug_wall_08" file="mug_wall_08.obj"/>
    <mesh name="mug_wall_09" file="mug_wall_09.obj"/>
    <mesh name="mug_wall_10" file="mug_wall_10.obj"/>
    <mesh name="mug_wall_11" file="mug_wall_11.obj"/>
    <mesh name="mug_handle" file="mug_handle.obj"/>
  </asset>
</mujoco>
