<?xml version="1.0" encoding="utf-8"?>
<robot name="M4">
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
      <origin xyz="0 0 0.3102456" rpy="0 0 0" />
      <mass value="58.8504" />
      <inertia ixx="3.556111482" ixy="0" ixz="0" iyy="3.556111482" iyz="0" izz="0.3556111482" />
    </inertial>
    <visual name="trunk">
      <origin xyz="0 0 0.2478" rpy="0 0 0" />
      <geometry>
        <box size="0.1947 0.3009 0.4956" />
      </geometry>
      <material name="trunk" />
    </visual>
    <visual name="head">
      <origin xyz="0 0 0.62835" rpy="0 0 0" />
      <geometry>
        <sphere radius="0.10974" />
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
      <origin xyz="0 0 -0.18777045" rpy="0 0 0" />
      <mass value="8.68" />
      <inertia ixx="0.1702956173" ixy="0" ixz="0" iyy="0.1702956173" iyz="0" izz="0.01702956173" />
    </inertial>
    <visual name="r_thigh">
      <origin xyz="0 -0.0885 -0.216825" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.06018" length="0.43365" />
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
      <origin xyz="0 0 -0.18853686" rpy="0 0 0" />
      <mass value="4.0362" />
      <inertia ixx="0.06979162509" ixy="0" ixz="0" iyy="0.06979162509" iyz="0" izz="0.006979162509" />
    </inertial>
    <visual name="r_shank">
      <origin xyz="0 -0.0885 -0.21771" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.04425" length="0.43542" />
      </geometry>
      <material name="r" />
    </visual>
  </link>
  <joint name="r_knee" type="revolute">
    <origin xyz="0 0 -0.43365" rpy="0 0 0" />
    <parent link="r_thigh" />
    <child link="r_shank" />
    <axis xyz="0 1 0" />
    <limit lower="-0.1745329252" upper="2.443460953" effort="1500" velocity="20" />
  </joint>
  <link name="r_foot">
    <inertial>
      <origin xyz="0.075579 0 -0.034515" rpy="0 0 0" />
      <mass value="1.2586" />
      <inertia ixx="0.002055458228" ixy="0" ixz="0" iyy="0.02055458228" iyz="0" izz="0.02055458228" />
    </inertial>
    <visual name="r_foot">
      <origin xyz="0.050976 -0.0885 -0.034515" rpy="0 0 0" />
      <geometry>
        <box size="0.219834 0.0885 0.06903" />
      </geometry>
      <material name="r" />
    </visual>
  </link>
  <joint name="r_ankle" type="revolute">
    <origin xyz="0 0 -0.43542" rpy="0 0 0" />
    <parent link="r_shank" />
    <child link="r_foot" />
    <axis xyz="0 1 0" />
    <limit lower="-0.6981317008" upper="0.872664626" effort="1500" velocity="20" />
  </joint>
  <link name="r_heel" />
  <joint name="r_heel_fixed" type="fixed">
    <origin xyz="-0.058941 0 -0.06903" rpy="0 0 0" />
    <parent link="r_foot" />
    <child link="r_heel" />
  </joint>
  <link name="r_toe" />
  <joint name="r_toe_fixed" type="fixed">
    <origin xyz="0.160893 0 -0.06903" rpy="0 0 0" />
    <parent link="r_foot" />
    <child link="r_toe" />
  </joint>
  <link name="l_thigh">
    <inertial>
      <origin xyz="0 0 -0.18777045" rpy="0 0 0" />
      <mass value="8.68" />
      <inertia ixx="0.1702956173" ixy="0" ixz="0" iyy="0.1702956173" iyz="0" izz="0.01702956173" />
    </inertial>
    <visual name="l_thigh">
      <origin xyz="0 0.0885 -0.216825" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.06018" length="0.43365" />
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
      <origin xyz="0 0 -0.18853686" rpy="0 0 0" />
      <mass value="4.0362" />
      <inertia ixx="0.06979162509" ixy="0" ixz="0" iyy="0.06979162509" iyz="0" izz="0.006979162509" />
    </inertial>
    <visual name="l_shank">
      <origin xyz="0 0.0885 -0.21771" rpy="0 0 0" />
      <geometry>
        <cylinder radius="0.04425" length="0.43542" />
      </geometry>
      <material name="l" />
    </visual>
  </link>
  <joint name="l_knee" type="revolute">
    <origin xyz="0 0 -0.43365" rpy="0 0 0" />
    <parent link="l_thigh" />
    <child link="l_shank" />
    <axis xyz="0 1 0" />
    <limit lower="-0.1745329252" upper="2.443460953" effort="1500" velocity="20" />
  </joint>
  <link name="l_foot">
    <inertial>
      <origin xyz="0.075579 0 -0.034515" rpy="0 0 0" />
      <mass value="1.2586" />
      <inertia ixx="0.002055458228" ixy="0" ixz="0" iyy="0.02055458228" iyz="0" izz="0.02055458228" />
    </inertial>
    <visual name="l_foot">
      <origin xyz="0.050976 0.0885 -0.034515" rpy="0 0 0" />
      <geometry>
        <box size="0.219834 0.0885 0.06903" />
      </geometry>
      <material name="l" />
    </visual>
  </link>
  <joint name="l_ankle" type="revolute">
    <origin xyz="0 0 -0.43542" rpy="0 0 0" />
    <parent link="l_shank" />
    <child link="l_foot" />
    <axis xyz="0 1 0" />
    <limit lower="-0.6981317008" upper="0.872664626" effort="1500" velocity="20" />
  </joint>
  <link name="l_heel" />
  <joint name="l_heel_fixed" type="fixed">
    <origin xyz="-0.058941 0 -0.06903" rpy="0 0 0" />
    <parent link="l_foot" />
    <child link="l_heel" />
  </joint>
  <link name="l_toe" />
  <joint name="l_toe_fixed" type="fixed">
    <origin xyz="0.160893 0 -0.06903" rpy="0 0 0" />
    <parent link="l_foot" />
    <child link="l_toe" />
  </joint>
</robot>
