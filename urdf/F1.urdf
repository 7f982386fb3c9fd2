<?xml version="1.0" encoding="utf-8"?>
<robot name="F1">
  <material name="trunk">
    <color rgba="0.62 0.62 0.66 1" />
  </material>
  <material name="r">
    <color rgba="0.85 0.27 0.2 1" />
  </material>
  <material name="l">
    <color rgba="0.2 0.42 0.85 1" />
  </material>
  <material name="skin">
    <color rgba="0.93 0.78 0.66 1" />
  </material>
  <link name="ground" />
  <link name="pelvis_x_link" />
  <link name="pelvis_z_link" />
  <joint name="pelvis_x" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0" />
    <parent link="ground" />
    <child link="pelvis_x_link" />
    <axis xyz="1 0 0" />
    <limit lower="-1000" upper="1000" effort="0" velocity="20" />
  </joint>
  <joint name="pelvis_z" type="prismatic">
    <origin xyz="0 0 0" rpy="0 0 0" />
    <parent link="pelvis_x_link" />
    <child link="pelvis_z_link" />
    <axis xyz="0 0 1" />
    <limit lower="0" upper="3" effort="0" velocity="20" />
  </joint>
  <link name="hat">
    <inertial>
      <origin xyz="0 0 0.3014816" rpy="0 0 0" />
      <mass value="43.731" />
      <inertia ixx="2.495316958" ixy="0" ixz="0" iyy="2.495316958" iyz="0" izz="0.2495316958" />
    </inertial>
    <visual name="trunk">
      <origin xyz="0 0 0.2408" rpy="0 0 0" />
      <geometry>
        <box size="0.1892 0.2924 0.4816" />
      </geometry>
      <material name="trunk" />
    </visual>
    <visual name="head">
      <origin xyz="0 0 0.6106" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.10664" />
      </geometry>
      <material name="skin" />
    </visual>
  </link>
  <joint name="trunk" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0" />
    <parent link="pelvis_z_link" />
    <child link="hat" />
    <axis xyz="0 1 0" />
    <limit lower="-1.570796327" upper="1.570796327" effort="0" velocity="20" />
  </joint>
  <link name="pelvis" />
  <joint name="pelvis_fixed" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0" />
    <parent link="hat" />
    <child link="pelvis" />
  </joint>
  <link name="left_leg_mount" />
  <joint name="trunk_to_left_leg" type="fixed">
    <origin xyz="0 0 0" rpy="0 0 0" />
    <parent link="hat" />
    <child link="left_leg_mount" />
  </joint>
  <link name="r_thigh">
    <inertial>
      <origin xyz="0 0 -0.1824662" rpy="0 0 0" />
      <mass value="6.45" />
      <inertia ixx="0.1194961249" ixy="0" ixz="0" iyy="0.1194961249" iyz="0" izz="0.01194961249" />
    </inertial>
    <visual name="r_thigh">
      <origin xyz="0 -0.086 -0.2107" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.05848" length="0.4214" />
      </geometry>
      <material name="r" />
    </visual>
  </link>
  <joint name="r_hip" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0" />
    <parent link="hat" />
    <child link="r_thigh" />
    <axis xyz="0 -1 0" />
    <limit lower="-0.5235987756" upper="2.094395102" effort="1500" velocity="20" />
  </joint>
  <link name="r_shank">
    <inertial>
      <origin xyz="0 0 -0.18321096" rpy="0 0 0" />
      <mass value="2.99925" />
      <inertia ixx="0.04897265635" ixy="0" ixz="0" iyy="0.04897265635" iyz="0" izz="0.004897265635" />
    </inertial>
    <visual name="r_shank">
      <origin xyz="0 -0.086 -0.21156" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.043" length="0.42312" />
      </geometry>
      <material name="r" />
    </visual>
  </link>
  <joint name="r_knee" type="revolute">
    <origin xyz="0 0 -0.4214" rpy="0 0 0" />
    <parent link="r_thigh" />
    <child link="r_shank" />
    <axis xyz="0 1 0" />
    <limit lower="-0.1745329252" upper="2.443460953" effort="1500" velocity="20" />
  </joint>
  <link name="r_foot">
    <inertial>
      <origin xyz="0.073444 0 -0.03354" rpy="0 0 0" />
      <mass value="0.93525" />
      <inertia ixx="0.001442311299" ixy="0" ixz="0" iyy="0.01442311299" iyz="0" izz="0.01442311299" />
    </inertial>
    <visual name="r_foot">
      <origin xyz="0.049536 -0.086 -0.03354" rpy="0 0 0" />
      <geometry>
        <box size="0.213624 0.086 0.06708" />
      </geometry>
      <material name="r" />
    </visual>
  </link>
  <joint name="r_ankle" type="revolute">
    <origin xyz="0 0 -0.42312" rpy="0 0 0" />
    <parent link="r_shank" />
    <child link="r_foot" />
    <axis xyz="0 1 0" />
    <limit lower="-0.6981317008" upper="0.872664626" effort="1500" velocity="20" />
  </joint>
  <link name="r_heel" />
  <joint name="r_heel_fixed" type="fixed">
    <origin xyz="-0.057276 0 -0.06708" rpy="0 0 0" />
    <parent link="r_foot" />
    <child link="r_heel" />
  </joint>
  <link name="r_toe" />
  <joint name="r_toe_fixed" type="fixed">
    <origin xyz="0.156348 0 -0.06708" rpy="0 0 0" />
    <parent link="r_foot" />
    <child link="r_toe" />
  </joint>
  <link name="l_thigh">
    <inertial>
      <origin xyz="0 0 -0.1824662" rpy="0 0 0" />
      <mass value="6.45" />
      <inertia ixx="0.1194961249" ixy="0" ixz="0" iyy="0.1194961249" iyz="0" izz="0.01194961249" />
    </inertial>
    <visual name="l_thigh">
      <origin xyz="0 0.086 -0.2107" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.05848" length="0.4214" />
      </geometry>
      <material name="l" />
    </visual>
  </link>
  <joint name="l_hip" type="revolute">
    <origin xyz="0 0 0" rpy="0 0 0" />
    <parent link="left_leg_mount" />
    <child link="l_thigh" />
    <axis xyz="0 -1 0" />
    <limit lower="-0.5235987756" upper="2.094395102" effort="1500" velocity="20" />
  </joint>
  <link name="l_shank">
    <inertial>
      <origin xyz="0 0 -0.18321096" rpy="0 0 0" />
      <mass value="2.99925" />
      <inertia ixx="0.04897265635" ixy="0" ixz="0" iyy="0.04897265635" iyz="0" izz="0.004897265635" />
    </inertial>
    <visual name="l_shank">
      <origin xyz="0 0.086 -0.21156" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.043" length="0.42312" />
      </geometry>
      <material name="l" />
    </visual>
  </link>
  <joint name="l_knee" type="revolute">
    <origin xyz="0 0 -0.4214" rpy="0 0 0" />
    <parent link="l_thigh" />
    <child link="l_shank" />
    <axis xyz="0 1 0" />
    <limit lower="-0.1745329252" upper="2.443460953" effort="1500" velocity="20" />
  </joint>
  <link name="l_foot">
    <inertial>
      <origin xyz="0.073444 0 -0.03354" rpy="0 0 0" />
      <mass value="0.93525" />
      <inertia ixx="0.001442311299" ixy="0" ixz="0" iyy="0.01442311299" iyz="0" izz="0.01442311299" />
    </inertial>
    <visual name="l_foot">
      <origin xyz="0.049536 0.086 -0.03354" rpy="0 0 0" />
      <geometry>
        <box size="0.213624 0.086 0.06708" />
      </geometry>
      <material name="l" />
    </visual>
  </link>
  <joint name="l_ankle" type="revolute">
    <origin xyz="0 0 -0.42312" rpy="0 0 0" />
    <parent link="l_shank" />
    <child link="l_foot" />
    <axis xyz="0 1 0" />
    <limit lower="-0.6981317008" upper="0.872664626" effort="1500" velocity="20" />
  </joint>
  <link name="l_heel" />
  <joint name="l_heel_fixed" type="fixed">
    <origin xyz="-0.057276 0 -0.06708" rpy="0 0 0" />
    <parent link="l_foot" />
    <child link="l_heel" />
  </joint>
  <link name="l_toe" />
  <joint name="l_toe_fixed" type="fixed">
    <origin xyz="0.156348 0 -0.06708" rpy="0 0 0" />
    <parent link="l_foot" />
    <child link="l_toe" />
  </joint>
</robot>
