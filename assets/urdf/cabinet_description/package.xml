<?xml version="1.0"?>
<package format="3">
  <name>cabinet_description</name>
  <version>0.1.0</version>
  <description>A small open cabinet with two shelves and a drawer: the SPOTS example of a ROS-style URDF package (docs/scene-format.md, "URDF packages").</description>
  <maintainer email="spots@example.org">SPOTS</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
