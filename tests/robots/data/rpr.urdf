<?xml version="1.0"?>
<!-- Revolute - prismatic - revolute arm for tests: a prismatic joint along an axis of
     its own frame, rpy origins, off-diagonal inertias, an unaligned revolute axis. -->
<robot name="rpr">
  <link name="base"/>
  <joint name="turn" type="revolute">
    <parent link="base"/><child link="column"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
  <link name="column">
    <inertial><origin xyz="0.02 0.01 0.3" rpy="0.1 0 0"/><mass value="5.0"/>
      <inertia ixx="0.2" ixy="0.01" ixz="-0.02" iyy="0.25" iyz="0.015" izz="0.05"/></inertial>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="column"/><child link="carriage"/>
    <origin xyz="0.1 0 0.5" rpy="1.5707963267948966 0 0.2"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="0.5" effort="100" velocity="1"/>
  </joint>
  <link name="carriage">
    <inertial><origin xyz="0.05 -0.02 0.03" rpy="0 0.3 0"/><mass value="2.0"/>
      <inertia ixx="0.02" ixy="-0.003" ixz="0.002" iyy="0.03" iyz="0.001" izz="0.025"/></inertial>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="carriage"/><child link="hand"/>
    <origin xyz="0.3 0.05 0" rpy="0.2 -0.4 0.1"/><axis xyz="0.6 0.8 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
  <link name="hand">
    <inertial><origin xyz="0.04 0.03 -0.02" rpy="0 0 0.5"/><mass value="0.8"/>
      <inertia ixx="0.004" ixy="0.0004" ixz="-0.0002" iyy="0.005" iyz="0.0003" izz="0.003"/></inertial>
  </link>
</robot>
