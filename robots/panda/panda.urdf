<?xml version="1.0"?>
<!-- Franka Emika Panda from the published modified-DH table; written by robots/generate.py -->
<robot name="panda">
  <link name="panda_link0">
    <collision>
      <origin xyz="0.0 0.0 0.07" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.09" length="0.14"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.05 0.0 0.05" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.2 0.16 0.1"/></geometry>
    </collision>
  </link>
  <link name="panda_link1">
    <collision>
      <origin xyz="0.0 0.0 -0.1" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.06" length="0.2"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint1" type="revolute">
    <parent link="panda_link0"/>
    <child link="panda_link1"/>
    <origin xyz="0.0 0.0 0.333" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="10" velocity="1"/>
  </joint>
  <link name="panda_link2">
    <collision>
      <origin xyz="0.0 -0.08 0.0" rpy="1.570796327 0.0 0.0"/>
      <geometry><cylinder radius="0.06" length="0.16"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint2" type="revolute">
    <parent link="panda_link1"/>
    <child link="panda_link2"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-1.7628" upper="1.7628" effort="10" velocity="1"/>
  </joint>
  <link name="panda_link3">
    <collision>
      <origin xyz="0.0 0.0 -0.07" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.06" length="0.14"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0825 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint3" type="revolute">
    <parent link="panda_link2"/>
    <child link="panda_link3"/>
    <origin xyz="0.0 -0.316 0.0" rpy="1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="10" velocity="1"/>
  </joint>
  <link name="panda_link4">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.06"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.0825 0.19 0.0" rpy="1.570796327 0.0 0.0"/>
      <geometry><cylinder radius="0.055" length="0.22"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint4" type="revolute">
    <parent link="panda_link3"/>
    <child link="panda_link4"/>
    <origin xyz="0.0825 0.0 0.0" rpy="1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-3.0718" upper="-0.0698" effort="10" velocity="1"/>
  </joint>
  <link name="panda_link5">
    <collision>
      <origin xyz="0.0 0.0 -0.1" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.05" length="0.14"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint5" type="revolute">
    <parent link="panda_link4"/>
    <child link="panda_link5"/>
    <origin xyz="-0.0825 0.384 0.0" rpy="-1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="10" velocity="1"/>
  </joint>
  <link name="panda_link6">
    <collision>
      <origin xyz="0.044 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.14 0.09 0.09"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint6" type="revolute">
    <parent link="panda_link5"/>
    <child link="panda_link6"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.0175" upper="3.7525" effort="10" velocity="1"/>
  </joint>
  <link name="panda_link7">
    <collision>
      <origin xyz="0.0 0.0 0.055" rpy="0.0 0.0 0.0"/>
      <geometry><cylinder radius="0.045" length="0.07"/></geometry>
    </collision>
  </link>
  <joint name="panda_joint7" type="revolute">
    <parent link="panda_link6"/>
    <child link="panda_link7"/>
    <origin xyz="0.088 0.0 0.0" rpy="1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-2.8973" upper="2.8973" effort="10" velocity="1"/>
  </joint>
  <link name="panda_link8">
  </link>
  <joint name="panda_joint8" type="fixed">
    <parent link="panda_link7"/>
    <child link="panda_link8"/>
    <origin xyz="0.0 0.0 0.107" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="panda_hand">
    <collision>
      <origin xyz="0.0 0.0 0.033" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.06 0.2 0.066"/></geometry>
    </collision>
  </link>
  <joint name="panda_hand_joint" type="fixed">
    <parent link="panda_link8"/>
    <child link="panda_hand"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 -0.785398163"/>
  </joint>
  <link name="panda_hand_tcp">
  </link>
  <joint name="panda_hand_tcp_joint" type="fixed">
    <parent link="panda_hand"/>
    <child link="panda_hand_tcp"/>
    <origin xyz="0.0 0.0 0.1034" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="panda_camera">
  </link>
  <joint name="panda_camera_joint" type="fixed">
    <parent link="panda_hand"/>
    <child link="panda_camera"/>
    <origin xyz="0.05 0.0 0.04" rpy="0.0 -1.570796327 0.0"/>
  </joint>
  <link name="panda_leftfinger">
    <collision>
      <origin xyz="0.0 0.012 0.026" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.02 0.015 0.05"/></geometry>
    </collision>
  </link>
  <joint name="panda_finger_joint1" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_leftfinger"/>
    <origin xyz="0.0 0.0 0.0584" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1 0.0"/>
    <limit lower="0.0" upper="0.04" effort="10" velocity="1"/>
  </joint>
  <link name="panda_rightfinger">
    <collision>
      <origin xyz="0.0 -0.012 0.026" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.02 0.015 0.05"/></geometry>
    </collision>
  </link>
  <joint name="panda_finger_joint2" type="prismatic">
    <parent link="panda_hand"/>
    <child link="panda_rightfinger"/>
    <origin xyz="0.0 0.0 0.0584" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 -1 0.0"/>
    <limit lower="0.0" upper="0.04" effort="10" velocity="1"/>
  </joint>
</robot>
