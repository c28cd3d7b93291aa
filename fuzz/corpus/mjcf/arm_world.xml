<!-- SPOTS test world: an articulated MJCF world, built like the authors' kitchen and bookshelf
     scenes (joonhyung-lee/spots, asset/scene_kitchen_dish_rack_*.xml): a UR5e-like arm
     (included from parts/arm.xml: hinge, ball and slide joints, actuators, a tendon, an
     equality constraint, a sensor) on a fixed table, a fixed dish rack, a cabinet with a
     drawer (slide joint), a loose plate (free joint) and two keyframes.

     The arm's visual-only meshes (arm_meshes/*.obj) are NOT in the repository, as some of the
     authors' meshes are missing from theirs: the tests copy this file and parts/arm.xml into
     a temporary directory and write placeholder meshes there (see docs/mujoco.md). -->
<mujoco model="spots arm world">
  <compiler angle="radian" meshdir="arm_meshes" autolimits="true"/>
  <default>
    <geom friction="0.8"/>
    <default class="visual">
      <geom type="mesh" contype="0" conaffinity="0" group="2"/>
    </default>
  </default>
  <include file="parts/arm.xml"/>
  <worldbody>
    <light pos="0 0 3"/>
    <geom name="floor" type="plane" size="3 3 0.1"/>
    <body name="table" pos="0.5 0 0">
      <geom name="table_top" type="box" size="0.8 0.6 0.02" pos="0 0 0.78"/>
      <geom type="box" size="0.03 0.03 0.38" pos="0.75 0.55 0.38"/>
      <geom type="box" size="0.03 0.03 0.38" pos="-0.75 0.55 0.38"/>
      <geom type="box" size="0.03 0.03 0.38" pos="0.75 -0.55 0.38"/>
      <geom type="box" size="0.03 0.03 0.38" pos="-0.75 -0.55 0.38"/>
    </body>
    <body name="rack" pos="0.9 0.35 0.8">
      <geom type="box" size="0.15 0.1 0.01" pos="0 0 0.01"/>
      <geom type="box" size="0.005 0.1 0.06" pos="-0.1 0 0.08"/>
      <geom type="box" size="0.005 0.1 0.06" pos="-0.05 0 0.08"/>
      <geom type="box" size="0.005 0.1 0.06" pos="0 0 0.08"/>
      <geom type="box" size="0.005 0.1 0.06" pos="0.05 0 0.08"/>
      <geom type="box" size="0.005 0.1 0.06" pos="0.1 0 0.08"/>
    </body>
    <body name="cabinet" pos="-0.8 0.9 0">
      <geom type="box" size="0.25 0.2 0.01" pos="0 0 0.51"/>
      <geom type="box" size="0.01 0.2 0.25" pos="-0.24 0 0.25"/>
      <geom type="box" size="0.01 0.2 0.25" pos="0.24 0 0.25"/>
      <body name="drawer" pos="0 0 0.3">
        <joint name="drawer_slide" type="slide" axis="0 -1 0" range="0 0.3" damping="5"/>
        <geom name="drawer_bottom" type="box" size="0.22 0.18 0.01"/>
        <geom type="box" size="0.22 0.01 0.06" pos="0 -0.19 0.05"/>
      </body>
    </body>
    <body name="plate" pos="0.6 -0.35 0.82">
      <freejoint name="plate"/>
      <geom type="cylinder" size="0.09 0.01" density="800"/>
    </body>
  </worldbody>
  <keyframe>
    <!-- The arm turned a quarter turn about z (pointing along +y) and lowered, the drawer
         pulled out 0.2 m, the plate moved 0.2 m along -x. -->
    <key name="turned"
         qpos="1.5707963267948966 0.3 0 0 1 0 0 0 0.01 0.01 0.2 0.4 -0.35 0.82 1 0 0 0"/>
  </keyframe>
</mujoco>
