<?xml version="1.0"?>
<!--
  A UR5-class 6-joint arm on a mobile base, written for basepose from the published
  Denavit-Hartenberg parameters of the Universal Robots UR5 (classic DH, metres, radians):
    d1 = 0.089159, a2 = -0.425, a3 = -0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823,
    alpha = [pi/2, 0, 0, pi/2, -pi/2, 0], all joints revolute about their DH z axis.
  Each joint origin is the fixed part Tz(d) Tx(a) Rx(alpha) of the previous DH row,
  written as xyz = (a, 0, d), rpy = (alpha, 0, 0); so link "wrist_3_link" is DH frame 5
  after the sixth rotation and "tool0" is DH frame 6 (the flange). This is NOT the
  ur_description URDF of Universal Robots (its link frames differ); it has the same
  kinematics. Joint limits: +-2 pi, elbow +-pi (as in ur_description).
  The mount on the mobile base (base_footprint, on the floor) and the wrist camera
  (camera_link, the hand-eye transform tool0 -> camera, optical axis +z) are illustrative.
  Shipped with basepose-core at crates/basepose-core/data/robots/ur5.urdf.
-->
<robot name="ur5_mobile">
  <link name="base_footprint"/>
  <link name="lidar_link"/>
  <link name="wheel_left_link"/>
  <link name="base_link"/>
  <link name="shoulder_link"/>
  <link name="upper_arm_link"/>
  <link name="forearm_link"/>
  <link name="wrist_1_link"/>
  <link name="wrist_2_link"/>
  <link name="wrist_3_link"/>
  <link name="tool0"/>
  <link name="camera_link"/>

  <!-- branches off the arm: ignored by a base_footprint -> tool0 chain -->
  <joint name="lidar_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="lidar_link"/>
    <origin xyz="0.35 0 0.25" rpy="0 0 0"/>
  </joint>
  <joint name="wheel_left_joint" type="continuous">
    <parent link="base_footprint"/>
    <child link="wheel_left_link"/>
    <origin xyz="0 0.25 0.1" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <joint name="arm_mount_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0.2 0 0.45" rpy="0 0 0"/>
  </joint>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0.089159" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="150" velocity="3.15"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.425 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150" velocity="3.15"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.39225 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 0 0.10915" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0 0.09465" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="28" velocity="3.2"/>
  </joint>
  <joint name="tool0_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="tool0"/>
    <origin xyz="0 0 0.0823" rpy="0 0 0"/>
  </joint>
  <!-- hand-eye: tool0 -> camera (optical axis +z, looking along the tool axis, tilted in) -->
  <joint name="camera_joint" type="fixed">
    <parent link="tool0"/>
    <child link="camera_link"/>
    <origin xyz="0 -0.08 0.03" rpy="-0.15 0 0"/>
  </joint>
</robot>
