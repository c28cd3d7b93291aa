<?xml version="1.0"?>
<robot name="meshy">
  <link name="a">
    <visual><geometry><box size="1 1 1"/></geometry></visual>
    <collision><geometry><mesh filename="package://meshy/meshes/cube.obj" scale="0.5 0.5 2"/></geometry></collision>
    <collision><origin xyz="0 0 0.1"/><geometry><mesh filename="cube.stl" scale="0.1 0.1 0.1"/></geometry></collision>
    <inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>
  </link>
</robot>
