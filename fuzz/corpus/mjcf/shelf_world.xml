<!-- SPOTS test world: a shelf made of boxes and a mug made of convex mesh pieces.
     Exercises includes (parts/), a mesh directory (meshes/), default classes and degrees. -->
<mujoco model="spots shelf world">
  <compiler angle="degree" meshdir="meshes"/>
  <default>
    <geom friction="0.7"/>
    <default class="board">
      <geom type="box" rgba="0.6 0.45 0.3 1"/>
    </default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="2" rgba="1 1 1 0.3"/>
    </default>
    <default class="mug">
      <geom type="mesh" density="2000" rgba="0.9 0.9 0.85 1"/>
    </default>
  </default>
  <include file="parts/mug_assets.xml"/>
  <worldbody>
    <light pos="0 0 3"/>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <include file="parts/shelf.xml"/>
    <body name="mug" pos="0.7 0 0">
      <freejoint name="mug"/>
      <geom class="mug" mesh="mug_base"/>
      <geom class="mug" mesh="mug_wall_00"/>
      <geom class="mug" mesh="mug_wall_01"/>
      <geom class="mug" mesh="mug_wall_02"/>
      <geom class="mug" mesh="mug_wall_03"/>
      <geom class="mug" mesh="mug_wall_04"/>
      <geom class="mug" mesh="mug_wall_05"/>
      <geom class="mug" mesh="mug_wall_06"/>
      <geom class="mug" mesh="mug_wall_07"/>
      <geom class="mug" mesh="mug_wall_08"/>
      <geom class="mug" mesh="mug_wall_09"/>
      <geom class="mug" mesh="mug_wall_10"/>
      <geom class="mug" mesh="mug_wall_11"/>
      <geom class="mug" mesh="mug_handle"/>
    </body>
  </worldbody>
</mujoco>
