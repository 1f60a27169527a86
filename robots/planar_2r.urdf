<?xml version="1.0"?>
<!-- A planar 2R arm moving in the XY plane: joint1 at the origin, joint2 at 1.0 m along link1,
     frame "tip" 0.8 m along link2. P = [cos(q1) + 0.8 cos(q1+q2), sin(q1) + 0.8 sin(q1+q2), 0]. -->
<robot name="planar_2r">
  <material name="base_grey"><color rgba="0.45 0.45 0.5 1"/></material>
  <material name="link_blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="link_orange"><color rgba="0.9 0.55 0.15 1"/></material>
  <material name="tip_red"><color rgba="0.85 0.1 0.1 1"/></material>
  <link name="base">
    <visual><origin xyz="0 0 -0.05"/><geometry><cylinder radius="0.1" length="0.1"/></geometry>
      <material name="base_grey"/></visual>
  </link>
  <link name="link1">
    <visual><origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.04" length="1.0"/></geometry><material name="link_blue"/></visual>
  </link>
  <link name="link2">
    <visual><origin xyz="0.4 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.03" length="0.8"/></geometry><material name="link_orange"/></visual>
  </link>
  <link name="tip">
    <visual><geometry><sphere radius="0.05"/></geometry><material name="tip_red"/></visual>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/><origin xyz="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="10" velocity="2"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/><origin xyz="1.0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="10" velocity="2"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link2"/><child link="tip"/><origin xyz="0.8 0 0"/>
  </joint>
</robot>
