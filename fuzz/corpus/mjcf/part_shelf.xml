<!-- A three-tier shelf made of boxes, turned 30 degrees about z (the world file sets
     angle="degree"). Its boards use the "board" default class of ../shelf_world.xml. -->
<mujoco>
  <body name="shelf" pos="0 0 0" euler="0 0 30">
    <geom class="board" name="tier0" size="0.4 0.15 0.01" pos="0 0 0.01"/>
    <geom class="board" name="tier1" size="0.4 0.15 0.01" pos="0 0 0.36"/>
    <geom class="board" name="tier2" size="0.4 0.15 0.01" pos="0 0 0.71"/>
    <geom class="board" name="left" size="0.01 0.15 0.36" pos="-0.41 0 0.36"/>
    <geom class="board" name="right" size="0.01 0.15 0.36" pos="0.41 0 0.36"/>
    <geom class="board" name="back" size="0.42 0.01 0.36" pos="0 0.16 0.36"/>
    <!-- A label card floating over the bottom tier: visual only, it must not block placement. -->
    <geom class="visual" name="label" type="box" size="0.3 0.1 0.04" pos="0 0 0.12"/>
  </body>
</mujoco>
