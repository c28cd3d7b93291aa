<!-- A UR5e-like arm for the SPOTS articulated-world test (arm_world.xml): a fixed base on the
     table, then shoulder (hinge z), upper arm (hinge y), forearm (hinge y), wrist (hinge x), a
     camera on a ball joint, and two gripper fingers on slide joints coupled by an equality
     constraint and driven through a tendon. At qpos0 the upper arm and forearm lie
     horizontal along +x, boxes with flat tops. Visual meshes: arm_meshes/ (not committed). -->
<mujoco>
  <default>
    <joint damping="2" armature="0.05"/>
    <position kp="500" ctrlrange="-3.1415 3.1415"/>
  </default>
  <asset>
    <mesh name="shoulder_visual" file="shoulder_visual.obj"/>
    <mesh name="upperarm_visual" file="upperarm_visual.obj"/>
    <mesh name="forearm_visual" file="forearm_visual.obj"/>
  </asset>
  <worldbody>
    <body name="base" pos="0 0 0.8">
      <geom type="cylinder" size="0.07 0.03" pos="0 0 0.03"/>
      <body name="shoulder_link" pos="0 0 0.1">
        <joint name="shoulder_pan_joint" axis="0 0 1"/>
        <geom type="capsule" size="0.05 0.04"/>
        <geom class="visual" mesh="shoulder_visual"/>
        <body name="upper_arm_link" pos="0 0 0.1">
          <joint name="shoulder_lift_joint" axis="0 1 0"/>
          <geom name="upper_arm_box" type="box" size="0.2 0.06 0.04" pos="0.2 0 0"/>
          <geom class="visual" mesh="upperarm_visual"/>
          <body name="forearm_link" pos="0.4 0 0">
            <joint name="elbow_joint" axis="0 1 0" range="-3.1415 3.1415"/>
            <geom type="box" size="0.15 0.04 0.03" pos="0.15 0 0"/>
            <geom class="visual" mesh="forearm_visual"/>
            <body name="wrist_link" pos="0.3 0 0">
              <joint name="wrist_joint" axis="1 0 0"/>
              <geom type="cylinder" size="0.035 0.03" euler="0 1.5707963267948966 0"/>
              <body name="camera" pos="0 0 0.05">
                <joint name="camera_ball" type="ball"/>
                <geom type="box" size="0.01 0.04 0.015" mass="0.07"/>
              </body>
              <body name="finger_left" pos="0.05 0.02 0">
                <joint name="finger_left_joint" type="slide" axis="0 1 0" range="0 0.03"/>
                <geom type="box" size="0.02 0.005 0.01" pos="0.02 0 0"/>
              </body>
              <body name="finger_right" pos="0.05 -0.02 0">
                <joint name="finger_right_joint" type="slide" axis="0 -1 0" range="0 0.03"/>
                <geom type="box" size="0.02 0.005 0.01" pos="0.02 0 0"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="grip">
      <joint joint="finger_left_joint" coef="0.5"/>
      <joint joint="finger_right_joint" coef="0.5"/>
    </fixed>
  </tendon>
  <equality>
    <joint joint1="finger_left_joint" joint2="finger_right_joint"/>
  </equality>
  <actuator>
    <position name="shoulder_pan" joint="shoulder_pan_joint"/>
    <position name="shoulder_lift" joint="shoulder_lift_joint"/>
    <position name="elbow" joint="elbow_joint"/>
    <position name="wrist" joint="wrist_joint"/>
    <position name="gripper" tendon="grip" kp="50" ctrlrange="0 0.03"/>
  </actuator>
  <sensor>
    <jointpos name="elbow_angle" joint="elbow_joint"/>
    <actuatorfrc name="gripper_force" actuator="gripper"/>
  </sensor>
</mujoco>
