<?xml version="1.0"?>
<!-- A 6-revolute 3-D arm (the bundled 6-joint arm of the robot scenarios): rpy origins, off-diagonal inertia tensors with
     rotated inertial frames, unaligned axes, fixed joints (world, a sensor mid-chain, a tool),
     meshes that do not exist, and tags adaptrack ignores (gazebo, transmission). -->
<robot name="chain6">
  <link name="world"/>
  <joint name="world_joint" type="fixed"><parent link="world"/><child link="base_link"/><origin xyz="0.1 -0.05 0.02" rpy="0 0 0.3"/></joint>
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0"/>
      <mass value="4.0"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://missing_description/meshes/link0.dae"/></geometry>
    </visual>
    <collision>
      <geometry><mesh filename="file:///nonexistent/link0.stl" scale="0.001 0.001 0.001"/></geometry>
    </collision>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.163" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="150" velocity="3.15"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0.01 -0.02 0.05" rpy="0.1 -0.2 0.3"/>
      <mass value="3.7"/>
      <inertia ixx="0.031" ixy="0.0021" ixz="-0.0013" iyy="0.027" iyz="0.0017" izz="0.012"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://missing_description/meshes/link1.dae"/></geometry>
    </visual>
    <collision>
      <geometry><mesh filename="file:///nonexistent/link1.stl" scale="0.001 0.001 0.001"/></geometry>
    </collision>
  </link>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0.138 0" rpy="1.5707963267948966 0.3 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="150" velocity="3.15"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0.21 0.012 0.08" rpy="0 0.05 0"/>
      <mass value="8.4"/>
      <inertia ixx="0.052" ixy="-0.0034" ixz="0.0021" iyy="0.049" iyz="-0.0026" izz="0.018"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://missing_description/meshes/link2.dae"/></geometry>
    </visual>
    <collision>
      <geometry><mesh filename="file:///nonexistent/link2.stl" scale="0.001 0.001 0.001"/></geometry>
    </collision>
  </link>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.425 0 -0.02" rpy="0.1 0 0.25"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3.14" upper="3.14" effort="150" velocity="3.15"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0.15 -0.01 0.02" rpy="-0.12 0 0.2"/>
      <mass value="2.3"/>
      <inertia ixx="0.041" ixy="0.0019" ixz="0.0031" iyy="0.038" iyz="0.0012" izz="0.015"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://missing_description/meshes/link3.dae"/></geometry>
    </visual>
    <collision>
      <geometry><mesh filename="file:///nonexistent/link3.stl" scale="0.001 0.001 0.001"/></geometry>
    </collision>
  </link>
  <joint name="sensor_joint" type="fixed"><parent link="link3"/><child link="sensor"/><origin xyz="0.05 0.02 0.01" rpy="0.3 0 -0.2"/></joint>
  <link name="sensor">
    <inertial>
      <origin xyz="0.01 0 0.02" rpy="0 0.2 0"/>
      <mass value="0.4"/>
      <inertia ixx="0.0004" ixy="2e-05" ixz="0" iyy="0.0005" iyz="1e-05" izz="0.0003"/>
    </inertial>
  </link>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.392 0.01 0" rpy="0 -0.2 1.5707963267948966"/>
    <axis xyz="0.6 0 0.8"/>
    <limit lower="-3.14" upper="3.14" effort="150" velocity="3.15"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0.003 0.04 -0.011" rpy="0.3 0.1 -0.1"/>
      <mass value="1.22"/>
      <inertia ixx="0.0092" ixy="-0.0008" ixz="0.0005" iyy="0.0087" iyz="0.0004" izz="0.0041"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://missing_description/meshes/link4.dae"/></geometry>
    </visual>
    <collision>
      <geometry><mesh filename="file:///nonexistent/link4.stl" scale="0.001 0.001 0.001"/></geometry>
    </collision>
  </link>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 0.093 0.05" rpy="-1.5707963267948966 0 0.4"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.14" upper="3.14" effort="150" velocity="3.15"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="-0.002 -0.03 0.009" rpy="0 0 0.4"/>
      <mass value="1.09"/>
      <inertia ixx="0.0071" ixy="0.0006" ixz="-0.0004" iyy="0.0066" iyz="-0.0003" izz="0.0033"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://missing_description/meshes/link5.dae"/></geometry>
    </visual>
    <collision>
      <geometry><mesh filename="file:///nonexistent/link5.stl" scale="0.001 0.001 0.001"/></geometry>
    </collision>
  </link>
  <joint name="joint6" type="continuous">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0.01 0 0.0946" rpy="0.5 0.25 -0.35"/>
    <axis xyz="1 0 0"/>
    <limit lower="-3.14" upper="3.14" effort="150" velocity="3.15"/>
    <dynamics damping="0.1" friction="0.0"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0.001 0.002 0.021" rpy="0.2 -0.3 0.1"/>
      <mass value="0.25"/>
      <inertia ixx="0.0023" ixy="0.0002" ixz="0.0001" iyy="0.0021" iyz="-0.0001" izz="0.0015"/>
    </inertial>
    <visual>
      <geometry><mesh filename="package://missing_description/meshes/link6.dae"/></geometry>
    </visual>
    <collision>
      <geometry><mesh filename="file:///nonexistent/link6.stl" scale="0.001 0.001 0.001"/></geometry>
    </collision>
  </link>
  <joint name="tool_joint" type="fixed"><parent link="link6"/><child link="tool"/><origin xyz="0 0 0.08" rpy="0 1.5707963267948966 0"/></joint>
  <link name="tool">
    <inertial>
      <origin xyz="0 0.01 0.04" rpy="0.1 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.0011" ixy="0.0001" ixz="-5e-05" iyy="0.0012" iyz="2e-05" izz="0.0006"/>
    </inertial>
  </link>
  <transmission name="t1"><type>transmission_interface/SimpleTransmission</type><joint name="joint1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint><actuator name="m1"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
  <gazebo reference="link1"><material>Gazebo/Grey</material></gazebo>
</robot>
