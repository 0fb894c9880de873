<?xml version="1.0"?>
<!--
  A KUKA youBot-class mobile manipulator (5-joint arm with a two-finger gripper), written
  for basepose from the published youBot arm kinematics (metres, radians):
    - arm link lengths: 33 mm shoulder offset, 155 mm and 135 mm links (KUKA youBot
      documentation); joint frame origins as in the youbot_description ROS package:
      arm_joint_1 at (0.024, 0, 0.096) above the arm base plate, arm_joint_2 at
      (0.033, 0, 0.019), arm_joint_3 0.155 above it, arm_joint_4 0.135 above that,
      arm_joint_5 0.130 above that (the 2 mm lateral offset of arm_joint_5 in that
      description is left out here);
    - joint angles in the youBot driver convention: zero at the mechanical stop, which is
      why each joint origin carries an angle offset (169, -65, 146, -102.5, 167.5 degrees)
      and joints 1 and 5 turn about -z;
    - joint limits of the youBot driver: [0.0100692, 5.84014], [0.0100692, 2.61799],
      [-5.02655, -0.015708], [0.0221239, 3.4292], [0.110619, 5.64159].
  Written from those published figures, not copied from a vendor file. The platform mount
  (arm base 0.143 m ahead of the platform centre), the palm offset and the wrist camera
  (camera_link: the hand-eye transform gripper_palm_link -> camera, optical axis +z) are
  illustrative. base_footprint lies on the floor under the platform centre.
  Shipped with basepose-core at crates/basepose-core/data/robots/youbot_arm.urdf.
-->
<robot name="youbot">
  <link name="base_footprint"/>
  <link name="base_link"/>
  <link name="wheel_fl_link"/>
  <link name="arm_link_0"/>
  <link name="arm_link_1"/>
  <link name="arm_link_2"/>
  <link name="arm_link_3"/>
  <link name="arm_link_4"/>
  <link name="arm_link_5"/>
  <link name="gripper_palm_link"/>
  <link name="gripper_finger_link_l"/>
  <link name="gripper_finger_link_r"/>
  <link name="gripper_tip_link"/>
  <link name="camera_link"/>

  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0.084" rpy="0 0 0"/>
  </joint>
  <!-- a wheel: a branch off the arm, ignored by arm chains -->
  <joint name="wheel_joint_fl" type="continuous">
    <parent link="base_link"/>
    <child link="wheel_fl_link"/>
    <origin xyz="0.228 0.158 -0.034" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
  </joint>
  <joint name="arm_mount_joint" type="fixed">
    <parent link="base_link"/>
    <child link="arm_link_0"/>
    <origin xyz="0.143 0 0.046" rpy="0 0 0"/>
  </joint>
  <joint name="arm_joint_1" type="revolute">
    <parent link="arm_link_0"/>
    <child link="arm_link_1"/>
    <origin xyz="0.024 0 0.096" rpy="0 0 2.949606435870417"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.0100692" upper="5.84014" effort="9.5" velocity="1.5707963"/>
  </joint>
  <joint name="arm_joint_2" type="revolute">
    <parent link="arm_link_1"/>
    <child link="arm_link_2"/>
    <origin xyz="0.033 0 0.019" rpy="0 -1.1344640137963142 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0100692" upper="2.61799" effort="9.5" velocity="1.5707963"/>
  </joint>
  <joint name="arm_joint_3" type="revolute">
    <parent link="arm_link_2"/>
    <child link="arm_link_3"/>
    <origin xyz="0 0 0.155" rpy="0 2.548180707911721 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-5.02655" upper="-0.015708" effort="6" velocity="1.5707963"/>
  </joint>
  <joint name="arm_joint_4" type="revolute">
    <parent link="arm_link_3"/>
    <child link="arm_link_4"/>
    <origin xyz="0 0 0.135" rpy="0 -1.7889624832941877 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0.0221239" upper="3.4292" effort="2" velocity="1.5707963"/>
  </joint>
  <joint name="arm_joint_5" type="revolute">
    <parent link="arm_link_4"/>
    <child link="arm_link_5"/>
    <origin xyz="0 0 0.130" rpy="0 0 2.9234264970905017"/>
    <axis xyz="0 0 -1"/>
    <limit lower="0.110619" upper="5.64159" effort="1" velocity="1.5707963"/>
  </joint>
  <joint name="gripper_palm_joint" type="fixed">
    <parent link="arm_link_5"/>
    <child link="gripper_palm_link"/>
    <origin xyz="0 0 0.0575" rpy="0 0 0"/>
  </joint>
  <!-- the fingers: branches below the palm, ignored by a chain that ends at the palm -->
  <joint name="gripper_finger_joint_l" type="prismatic">
    <parent link="gripper_palm_link"/>
    <child link="gripper_finger_link_l"/>
    <origin xyz="0 0.0082 0.0275" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.0115" effort="1" velocity="0.1"/>
  </joint>
  <joint name="gripper_finger_joint_r" type="prismatic">
    <parent link="gripper_palm_link"/>
    <child link="gripper_finger_link_r"/>
    <origin xyz="0 -0.0082 0.0275" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0" upper="0.0115" effort="1" velocity="0.1"/>
  </joint>
  <joint name="gripper_tip_joint" type="fixed">
    <parent link="gripper_palm_link"/>
    <child link="gripper_tip_link"/>
    <origin xyz="0 0 0.0725" rpy="0 0 0"/>
  </joint>
  <!-- hand-eye: gripper_palm_link -> camera, beside the fingers, looking along the palm z axis -->
  <joint name="camera_joint" type="fixed">
    <parent link="gripper_palm_link"/>
    <child link="camera_link"/>
    <origin xyz="0.045 0 0.01" rpy="0 -0.2 1.5707963267948966"/>
  </joint>
</robot>
