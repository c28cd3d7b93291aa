<?xml version="1.0"?>
<robot name="stand">
  <link name="base">
    <collision><origin xyz="0 0 0.01"/><geometry><box size="0.2 0.2 0.02"/></geometry></collision>
  </link>
  <link name="post">
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.01" length="0.2"/></geometry></collision>
  </link>
  <link name="knob">
    <collision><origin xyz="0 0 0" rpy="0.1 0.2 0.3"/><geometry><sphere radius="0.02"/></geometry></collision>
    <collision><geometry><capsule radius="0.01" length="0.05"/></geometry></collision>
  </link>
  <joint name="fix" type="fixed">
    <parent link="base"/><child link="post"/><origin xyz="0.05 0 0.02" rpy="0 0 0"/>
  </joint>
  <joint name="turn" type="revolute">
    <parent link="post"/><child link="knob"/><origin xyz="0 0 0.2" rpy="0 0 1.57"/>
    <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
  </joint>
</robot>
