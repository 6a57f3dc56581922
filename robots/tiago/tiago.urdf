<?xml version="1.0"?>
<!-- PAL Robotics TIAGo (approximate layout from the datasheet and tiago_description); written by robots/generate.py -->
<robot name="tiago">
  <link name="base_footprint">
  </link>
  <link name="base_link">
    <collision>
      <origin xyz="0.0 0.0 0.04" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.27" length="0.276"/></geometry>
    </collision>
  </link>
  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0.0 0.0 0.0985" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="torso_fixed_link">
    <collision>
      <origin xyz="0.0 0.0 0.3" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.22 0.26 0.6"/></geometry>
    </collision>
  </link>
  <joint name="torso_fixed_joint" type="fixed">
    <parent link="base_link"/>
    <child link="torso_fixed_link"/>
    <origin xyz="-0.062 0.0 0.193" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="torso_lift_link">
    <collision>
      <origin xyz="-0.01 0.0 -0.1" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.26 0.3 0.25"/></geometry>
    </collision>
  </link>
  <joint name="torso_lift_joint" type="prismatic">
    <parent link="torso_fixed_link"/>
    <child link="torso_lift_link"/>
    <origin xyz="0.0 0.0 0.597" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="0.0" upper="0.35" effort="10" velocity="1"/>
  </joint>
  <link name="head_1_link">
  </link>
  <joint name="head_1_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="head_1_link"/>
    <origin xyz="0.182 0.0 0.0" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-1.309" upper="1.309" effort="10" velocity="1"/>
  </joint>
  <link name="head_2_link">
    <collision>
      <origin xyz="0.03 0.0 0.09" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.16 0.24 0.16"/></geometry>
    </collision>
  </link>
  <joint name="head_2_joint" type="revolute">
    <parent link="head_1_link"/>
    <child link="head_2_link"/>
    <origin xyz="0.005 0.0 0.098" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1 0.0"/>
    <limit lower="-0.785" upper="1.047" effort="10" velocity="1"/>
  </joint>
  <link name="xtion_link">
  </link>
  <joint name="xtion_joint" type="fixed">
    <parent link="head_2_link"/>
    <child link="xtion_link"/>
    <origin xyz="0.11 0.0 0.102" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="arm_1_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0625 0.00975 -0.0155" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.125 0.0195 -0.031" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="arm_1_joint" type="revolute">
    <parent link="torso_lift_link"/>
    <child link="arm_1_link"/>
    <origin xyz="0.155 0.014 -0.151" rpy="0.0 0.0 -1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="0.0698" upper="2.7227" effort="10" velocity="1"/>
  </joint>
  <link name="arm_2_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.04475 0.0 -0.00075" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0895 0.0 -0.0015" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="arm_2_joint" type="revolute">
    <parent link="arm_1_link"/>
    <child link="arm_2_link"/>
    <origin xyz="0.125 0.0195 -0.031" rpy="-1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-1.5" upper="1.0472" effort="10" velocity="1"/>
  </joint>
  <link name="arm_3_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.01 -0.0135 -0.111" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.02 -0.027 -0.222" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="arm_3_joint" type="revolute">
    <parent link="arm_2_link"/>
    <child link="arm_3_link"/>
    <origin xyz="0.0895 0.0 -0.0015" rpy="-1.570796327 0.0 1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-3.534" upper="1.5708" effort="10" velocity="1"/>
  </joint>
  <link name="arm_4_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.081 0.01 0.0135" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.162 0.02 0.027" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="arm_4_joint" type="revolute">
    <parent link="arm_3_link"/>
    <child link="arm_4_link"/>
    <origin xyz="-0.02 -0.027 -0.222" rpy="-1.570796327 -1.570796327 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.3927" upper="2.3562" effort="10" velocity="1"/>
  </joint>
  <link name="arm_5_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.075" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.15" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="arm_5_joint" type="revolute">
    <parent link="arm_4_link"/>
    <child link="arm_5_link"/>
    <origin xyz="-0.162 0.02 0.027" rpy="0.0 -1.570796327 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="10" velocity="1"/>
  </joint>
  <link name="arm_6_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="arm_6_joint" type="revolute">
    <parent link="arm_5_link"/>
    <child link="arm_6_link"/>
    <origin xyz="0.0 0.0 0.15" rpy="-1.570796327 -1.570796327 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-1.4137" upper="1.4137" effort="10" velocity="1"/>
  </joint>
  <link name="arm_7_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.023" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.046" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.045"/></geometry>
    </collision>
  </link>
  <joint name="arm_7_joint" type="revolute">
    <parent link="arm_6_link"/>
    <child link="arm_7_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.570796327 0.0 1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-2.0944" upper="2.0944" effort="10" velocity="1"/>
  </joint>
  <link name="arm_tool_link">
    <collision>
      <origin xyz="0.0 0.0 0.05" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
    </collision>
  </link>
  <joint name="arm_tool_joint" type="fixed">
    <parent link="arm_7_link"/>
    <child link="arm_tool_link"/>
    <origin xyz="0.0 0.0 0.046" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="gripper_link">
    <collision>
      <origin xyz="0.0 0.0 0.04" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.06 0.12 0.08"/></geometry>
    </collision>
  </link>
  <joint name="gripper_joint" type="fixed">
    <parent link="arm_tool_link"/>
    <child link="gripper_link"/>
    <origin xyz="0.0 0.0 0.1" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="gripper_left_finger_link">
    <collision>
      <origin xyz="0.0 0.008 0.05" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.02 0.012 0.08"/></geometry>
    </collision>
  </link>
  <joint name="gripper_left_finger_joint" type="prismatic">
    <parent link="gripper_link"/>
    <child link="gripper_left_finger_link"/>
    <origin xyz="0.0 0.0 0.06" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1 0.0"/>
    <limit lower="0.0" upper="0.045" effort="10" velocity="1"/>
  </joint>
  <link name="gripper_right_finger_link">
    <collision>
      <origin xyz="0.0 -0.008 0.05" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.02 0.012 0.08"/></geometry>
    </collision>
  </link>
  <joint name="gripper_right_finger_joint" type="prismatic">
    <parent link="gripper_link"/>
    <child link="gripper_right_finger_link"/>
    <origin xyz="0.0 0.0 0.06" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1 0.0"/>
    <limit lower="0.0" upper="0.045" effort="10" velocity="1"/>
  </joint>
  <link name="gripper_grasping_frame">
  </link>
  <joint name="gripper_grasping_frame_joint" type="fixed">
    <parent link="gripper_link"/>
    <child link="gripper_grasping_frame"/>
    <origin xyz="0.0 0.0 0.14" rpy="0.0 0.0 0.0"/>
  </joint>
</robot>
