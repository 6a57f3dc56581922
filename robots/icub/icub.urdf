<?xml version="1.0"?>
<!-- iCub from the iKin DH tables (version 1); written by robots/generate.py -->
<robot name="icub">
  <link name="base_link">
  </link>
  <link name="root_link">
    <collision>
      <origin xyz="0.0 0.0 -0.05" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.1 0.16 0.1"/></geometry>
    </collision>
  </link>
  <joint name="base_fixed_joint" type="fixed">
    <parent link="base_link"/>
    <child link="root_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 3.141592654"/>
  </joint>
  <link name="torso_pitch_link">
  </link>
  <joint name="torso_pitch" type="revolute">
    <parent link="root_link"/>
    <child link="torso_pitch_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="0.0 -1.570796327 1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.3839724354387525" upper="1.2217304763960306" effort="10" velocity="1"/>
  </joint>
  <link name="torso_roll_link">
  </link>
  <joint name="torso_roll" type="revolute">
    <parent link="torso_pitch_link"/>
    <child link="torso_roll_link"/>
    <origin xyz="0.032 0.0 0.0" rpy="1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.5235987755982988" upper="0.5235987755982988" effort="10" velocity="1"/>
  </joint>
  <link name="chest">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.05"/></geometry>
    </collision>
  </link>
  <joint name="torso_yaw" type="revolute">
    <parent link="torso_roll_link"/>
    <child link="chest"/>
    <origin xyz="0.0 0.0 -0.0055" rpy="1.570796327 0.0 -1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.8726646259971648" upper="0.8726646259971648" effort="10" velocity="1"/>
  </joint>
  <link name="r_shoulder_pitch_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.05387" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.10774" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="r_shoulder_pitch" type="revolute">
    <parent link="chest"/>
    <child link="r_shoulder_pitch_link"/>
    <origin xyz="0.006047229 0.022568567 -0.1433" rpy="-1.570796327 0.0 -1.832595715"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-1.6580627893946132" upper="0.17453292519943295" effort="10" velocity="1"/>
  </joint>
  <link name="r_shoulder_roll_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="r_shoulder_roll" type="revolute">
    <parent link="r_shoulder_pitch_link"/>
    <child link="r_shoulder_roll_link"/>
    <origin xyz="0.0 0.0 0.10774" rpy="-1.570796327 0.0 -1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="0.0" upper="2.792526803190927" effort="10" velocity="1"/>
  </joint>
  <link name="r_shoulder_yaw_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.001941143 0.007244444 0.07614" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.003882286 0.014488887 0.15228" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="r_shoulder_yaw" type="revolute">
    <parent link="r_shoulder_roll_link"/>
    <child link="r_shoulder_yaw_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.570796327 0.0 -1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.6457718232379019" upper="1.3962634015954636" effort="10" velocity="1"/>
  </joint>
  <link name="r_elbow_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0075 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.015 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="r_elbow" type="revolute">
    <parent link="r_shoulder_yaw_link"/>
    <child link="r_elbow_link"/>
    <origin xyz="0.003882286 0.014488887 0.15228" rpy="-1.570796327 0.0 -1.832595715"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="0.2617993877991494" upper="1.8500490071139892" effort="10" velocity="1"/>
  </joint>
  <link name="r_wrist_prosup_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.07065" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.1413" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="r_wrist_prosup" type="revolute">
    <parent link="r_elbow_link"/>
    <child link="r_wrist_prosup_link"/>
    <origin xyz="0.015 0.0 0.0" rpy="1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-1.0471975511965976" upper="1.0471975511965976" effort="10" velocity="1"/>
  </joint>
  <link name="r_wrist_pitch_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="r_wrist_pitch" type="revolute">
    <parent link="r_wrist_prosup_link"/>
    <child link="r_wrist_pitch_link"/>
    <origin xyz="0.0 0.0 0.1413" rpy="1.570796327 0.0 -1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-1.3962634015954636" upper="0.4363323129985824" effort="10" velocity="1"/>
  </joint>
  <link name="r_wrist_yaw_link">
  </link>
  <joint name="r_wrist_yaw" type="revolute">
    <parent link="r_wrist_pitch_link"/>
    <child link="r_wrist_yaw_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.570796327 0.0 1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.3490658503988659" upper="0.4363323129985824" effort="10" velocity="1"/>
  </joint>
  <link name="r_hand">
    <collision>
      <origin xyz="-0.03 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.08 0.03 0.06"/></geometry>
    </collision>
  </link>
  <joint name="r_hand_joint" type="fixed">
    <parent link="r_wrist_yaw_link"/>
    <child link="r_hand"/>
    <origin xyz="-0.0625 0.0 0.016" rpy="0.0 0.0 3.141592654"/>
  </joint>
  <link name="r_hand_fingers">
    <collision>
      <origin xyz="-0.02 0.0 -0.03" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.05 0.025 0.02"/></geometry>
    </collision>
  </link>
  <joint name="r_hand_finger" type="revolute">
    <parent link="r_hand"/>
    <child link="r_hand_fingers"/>
    <origin xyz="-0.03 0.0 -0.03" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1 0.0"/>
    <limit lower="0.0" upper="1.5707963267948966" effort="10" velocity="1"/>
  </joint>
  <link name="l_shoulder_pitch_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.05387" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.10774" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="l_shoulder_pitch" type="revolute">
    <parent link="chest"/>
    <child link="l_shoulder_pitch_link"/>
    <origin xyz="-0.006047229 0.022568567 -0.1433" rpy="1.570796327 0.0 1.832595715"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-1.6580627893946132" upper="0.17453292519943295" effort="10" velocity="1"/>
  </joint>
  <link name="l_shoulder_roll_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="l_shoulder_roll" type="revolute">
    <parent link="l_shoulder_pitch_link"/>
    <child link="l_shoulder_roll_link"/>
    <origin xyz="0.0 0.0 0.10774" rpy="1.570796327 0.0 1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="0.0" upper="2.792526803190927" effort="10" velocity="1"/>
  </joint>
  <link name="l_shoulder_yaw_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.001941143 0.007244444 0.07614" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.003882286 0.014488887 0.15228" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="l_shoulder_yaw" type="revolute">
    <parent link="l_shoulder_roll_link"/>
    <child link="l_shoulder_yaw_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="-1.570796327 0.0 -1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.6457718232379019" upper="1.3962634015954636" effort="10" velocity="1"/>
  </joint>
  <link name="l_elbow_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.0075 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
    <collision>
      <origin xyz="-0.015 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.035"/></geometry>
    </collision>
  </link>
  <joint name="l_elbow" type="revolute">
    <parent link="l_shoulder_yaw_link"/>
    <child link="l_elbow_link"/>
    <origin xyz="0.003882286 0.014488887 0.15228" rpy="-1.570796327 0.0 1.308996939"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="0.2617993877991494" upper="1.8500490071139892" effort="10" velocity="1"/>
  </joint>
  <link name="l_wrist_prosup_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.06865" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
    <collision>
      <origin xyz="0.0 0.0 0.1373" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="l_wrist_prosup" type="revolute">
    <parent link="l_elbow_link"/>
    <child link="l_wrist_prosup_link"/>
    <origin xyz="-0.015 0.0 0.0" rpy="1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-1.0471975511965976" upper="1.0471975511965976" effort="10" velocity="1"/>
  </joint>
  <link name="l_wrist_pitch_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="l_wrist_pitch" type="revolute">
    <parent link="l_wrist_prosup_link"/>
    <child link="l_wrist_pitch_link"/>
    <origin xyz="0.0 0.0 0.1373" rpy="1.570796327 0.0 -1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-1.3962634015954636" upper="0.4363323129985824" effort="10" velocity="1"/>
  </joint>
  <link name="l_wrist_yaw_link">
  </link>
  <joint name="l_wrist_yaw" type="revolute">
    <parent link="l_wrist_pitch_link"/>
    <child link="l_wrist_yaw_link"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.570796327 0.0 1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.3490658503988659" upper="0.4363323129985824" effort="10" velocity="1"/>
  </joint>
  <link name="l_hand">
    <collision>
      <origin xyz="-0.03 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.08 0.03 0.06"/></geometry>
    </collision>
  </link>
  <joint name="l_hand_joint" type="fixed">
    <parent link="l_wrist_yaw_link"/>
    <child link="l_hand"/>
    <origin xyz="0.0625 0.0 -0.016" rpy="0.0 0.0 0.0"/>
  </joint>
  <link name="l_hand_fingers">
    <collision>
      <origin xyz="-0.02 0.0 -0.03" rpy="0.0 0.0 0.0"/>
      <geometry><box size="0.05 0.025 0.02"/></geometry>
    </collision>
  </link>
  <joint name="l_hand_finger" type="revolute">
    <parent link="l_hand"/>
    <child link="l_hand_fingers"/>
    <origin xyz="-0.03 0.0 -0.03" rpy="0.0 0.0 0.0"/>
    <axis xyz="0.0 1 0.0"/>
    <limit lower="0.0" upper="1.5707963267948966" effort="10" velocity="1"/>
  </joint>
  <link name="neck_pitch_link">
  </link>
  <joint name="neck_pitch" type="revolute">
    <parent link="chest"/>
    <child link="neck_pitch_link"/>
    <origin xyz="0.0 -0.00231 -0.1933" rpy="-1.570796327 0.0 -1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.6981317007977318" upper="0.5235987755982988" effort="10" velocity="1"/>
  </joint>
  <link name="neck_roll_link">
  </link>
  <joint name="neck_roll" type="revolute">
    <parent link="neck_pitch_link"/>
    <child link="neck_roll_link"/>
    <origin xyz="0.0 0.033 0.0" rpy="1.570796327 0.0 1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.3490658503988659" upper="0.3490658503988659" effort="10" velocity="1"/>
  </joint>
  <link name="neck_yaw_link">
    <collision>
      <origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>
      <geometry><sphere radius="0.07"/></geometry>
    </collision>
  </link>
  <joint name="neck_yaw" type="revolute">
    <parent link="neck_roll_link"/>
    <child link="neck_yaw_link"/>
    <origin xyz="0.0 0.0 0.001" rpy="-1.570796327 0.0 -1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.7853981633974483" upper="0.7853981633974483" effort="10" velocity="1"/>
  </joint>
  <link name="eyes_tilt_link">
  </link>
  <joint name="eyes_tilt" type="revolute">
    <parent link="neck_yaw_link"/>
    <child link="eyes_tilt_link"/>
    <origin xyz="0.0 -0.054 0.0825" rpy="-1.570796327 0.0 1.570796327"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.6108652381980153" upper="0.2617993877991494" effort="10" velocity="1"/>
  </joint>
  <link name="eyes_version_link">
  </link>
  <joint name="eyes_version" type="revolute">
    <parent link="eyes_tilt_link"/>
    <child link="eyes_version_link"/>
    <origin xyz="0.0 0.0 0.034" rpy="-1.570796327 0.0 0.0"/>
    <axis xyz="0.0 0.0 1"/>
    <limit lower="-0.8726646259971648" upper="0.8726646259971648" effort="10" velocity="1"/>
  </joint>
  <link name="eye_camera">
  </link>
  <joint name="eye_camera_joint" type="fixed">
    <parent link="eyes_version_link"/>
    <child link="eye_camera"/>
    <origin xyz="0.0 0.0 0.0" rpy="1.570796327 0.0 -1.570796327"/>
  </joint>
</robot>
