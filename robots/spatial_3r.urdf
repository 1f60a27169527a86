<?xml version="1.0"?>
<!-- The spatial 3R of Ambike, Schmiedeler and Stanisic (Fig. 1): DH a1 = 0, alpha1 = pi/2,
     a2 = 1, alpha2 = 0, a3 = 1.5, alpha3 = 0, all d = 0. joint1 is nu (about the base Z axis),
     joint2 is lambda and joint3 is mu (parallel horizontal axes); frame "tip" is the point P.
     P = [(a2 cos(l) + a3 cos(l+m)) cos(n), (a2 cos(l) + a3 cos(l+m)) sin(n), a2 sin(l) + a3 sin(l+m)]. -->
<robot name="spatial_3r">
  <!-- MuJoCo reads this URDF too (tracker.simulation): keep the fixed-joint tip as its own body. -->
  <mujoco><compiler fusestatic="false" discardvisual="false"/></mujoco>
  <material name="base_grey"><color rgba="0.45 0.45 0.5 1"/></material>
  <material name="link_blue"><color rgba="0.2 0.4 0.8 1"/></material>
  <material name="link_orange"><color rgba="0.9 0.55 0.15 1"/></material>
  <material name="tip_red"><color rgba="0.85 0.1 0.1 1"/></material>

  <!-- Visuals only (the kinematics are the joints below): a pedestal, a turret on joint1,
       housings on the axes of joint2 and joint3, links about as thick as an industrial
       arm's of this reach (0.34 m and 0.28 m across), a slim tool ending in a marker at P. -->
  <link name="base">
    <visual><origin xyz="0 0 -0.2"/><geometry><cylinder radius="0.25" length="0.2"/></geometry>
      <material name="base_grey"/></visual>
  </link>
  <link name="link1">
    <inertial><mass value="1.0"/><origin xyz="0 0 0"/><inertia ixx="0.004" iyy="0.004" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><origin xyz="0 0 -0.05"/><geometry><cylinder radius="0.2" length="0.1"/></geometry>
      <material name="base_grey"/></visual>
  </link>
  <link name="link2">
    <inertial><mass value="1.0"/><origin xyz="0.5 0 0"/><inertia ixx="0.00125" iyy="0.0839583" izz="0.0839583" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><cylinder radius="0.22" length="0.46"/></geometry><material name="base_grey"/></visual>
    <visual><origin xyz="0.5 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.17" length="1.0"/></geometry><material name="link_blue"/></visual>
  </link>
  <link name="link3">
    <inertial><mass value="1.0"/><origin xyz="0.75 0 0"/><inertia ixx="0.0008" iyy="0.1879" izz="0.1879" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><cylinder radius="0.19" length="0.4"/></geometry><material name="base_grey"/></visual>
    <visual><origin xyz="0.65 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.14" length="1.3"/></geometry><material name="link_orange"/></visual>
    <visual><origin xyz="1.38 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.05" length="0.16"/></geometry><material name="base_grey"/></visual>
  </link>
  <link name="tip">
    <inertial><mass value="0.2"/><origin xyz="0 0 0"/><inertia ixx="0.000288" iyy="0.000288" izz="0.000288" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><sphere radius="0.06"/></geometry><material name="tip_red"/></visual>
  </link>

  <joint name="joint1" type="revolute">
    <parent link="base"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="10" velocity="2"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="10" velocity="2"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/><child link="link3"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="10" velocity="2"/>
  </joint>
  <joint name="tip_joint" type="fixed">
    <parent link="link3"/><child link="tip"/>
    <origin xyz="1.5 0 0" rpy="0 0 0"/>
  </joint>
</robot>
