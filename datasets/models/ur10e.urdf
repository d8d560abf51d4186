<?xml version="1.0"?>
<!--
  Universal Robots UR10e, nominal kinematics, written for poecal from the published DH table:

    Universal Robots, "DH parameters for calculations of kinematics and dynamics"
    (support article, universal-robots.com, section UR10e):
      a     = [0, -0.6127, -0.57155, 0, 0, 0] m
      d     = [0.1807, 0, 0, 0.17415, 0.11985, 0.11655] m
      alpha = [pi/2, 0, 0, pi/2, -pi/2, 0] rad
      mass  = [7.369, 13.051, 3.989, 2.1, 1.98, 0.615] kg
    Joint ranges +-360 deg (the elbow +-180 deg, as ROS-Industrial's ur_description limits
    it), speeds 120 deg/s (base, shoulder) and 180 deg/s (elbow, wrists), torques
    330 / 330 / 150 / 56 / 56 / 56 N m, from the UR10e datasheet.

  Layout as in ROS-Industrial's ur_description: the standard DH product
  Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i) is regrouped (Rz and Tz commute) so that joint i has
  the origin Tx(a_{i-1}) Rx(alpha_{i-1}) Tz(d_i) and turns about its z axis; the DH base frame
  is base_link_inertia, turned by pi about z from base_link (REP-103); flange and tool0 are
  fixed frames after wrist_3_link (tool0 = DH frame 6). The inertial centres are the
  published ones; the inertia tensors and the cylinder visuals are rough placeholders for
  viewers and simulators (poecal reads only the kinematics). Checked by a poecal test: FK of
  the imported chain base_link -> tool0 = Rz(pi) times the DH product above.
-->
<robot name="ur10e">
  <link name="base_link"/>
  <link name="base_link_inertia">
    <visual>
      <geometry><cylinder radius="0.095" length="0.12"/></geometry>
      <material name="ur_grey"><color rgba="0.7 0.7 0.7 1"/></material>
    </visual>
    <inertial>
      <mass value="4.0"/>
      <inertia ixx="0.0061" ixy="0" ixz="0" iyy="0.0061" iyz="0" izz="0.0112"/>
    </inertial>
  </link>
  <link name="shoulder_link">
    <visual>
      <geometry><cylinder radius="0.09" length="0.18"/></geometry>
      <material name="ur_blue"><color rgba="0.2 0.4 0.8 1"/></material>
    </visual>
    <inertial>
      <mass value="7.369"/>
      <origin xyz="0.021 0 0.027"/>
      <inertia ixx="0.0344" ixy="0" ixz="0" iyy="0.0344" iyz="0" izz="0.0218"/>
    </inertial>
  </link>
  <link name="upper_arm_link">
    <visual>
      <origin xyz="-0.306 0 0.176" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.075" length="0.6127"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <inertial>
      <mass value="13.051"/>
      <origin xyz="-0.38 0 0.158"/>
      <inertia ixx="0.0420" ixy="0" ixz="0" iyy="0.4454" iyz="0" izz="0.4454"/>
    </inertial>
  </link>
  <link name="forearm_link">
    <visual>
      <origin xyz="-0.286 0 0.04" rpy="0 1.5707963267948966 0"/>
      <geometry><cylinder radius="0.06" length="0.57155"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <inertial>
      <mass value="3.989"/>
      <origin xyz="-0.24 0 0.068"/>
      <inertia ixx="0.0072" ixy="0" ixz="0" iyy="0.1122" iyz="0" izz="0.1122"/>
    </inertial>
  </link>
  <link name="wrist_1_link">
    <visual>
      <geometry><cylinder radius="0.045" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <inertial>
      <mass value="2.1"/>
      <origin xyz="0 0.007 0.018"/>
      <inertia ixx="0.0034" ixy="0" ixz="0" iyy="0.0034" iyz="0" izz="0.0021"/>
    </inertial>
  </link>
  <link name="wrist_2_link">
    <visual>
      <geometry><cylinder radius="0.045" length="0.12"/></geometry>
      <material name="ur_blue"/>
    </visual>
    <inertial>
      <mass value="1.98"/>
      <origin xyz="0 0.007 0.018"/>
      <inertia ixx="0.0032" ixy="0" ixz="0" iyy="0.0032" iyz="0" izz="0.0020"/>
    </inertial>
  </link>
  <link name="wrist_3_link">
    <visual>
      <origin xyz="0 0 -0.02"/>
      <geometry><cylinder radius="0.045" length="0.04"/></geometry>
      <material name="ur_grey"/>
    </visual>
    <inertial>
      <mass value="0.615"/>
      <origin xyz="0 0 -0.026"/>
      <inertia ixx="0.0004" ixy="0" ixz="0" iyy="0.0004" iyz="0" izz="0.0006"/>
    </inertial>
  </link>
  <link name="flange"/>
  <link name="tool0"/>

  <joint name="base_link-base_link_inertia" type="fixed">
    <parent link="base_link"/>
    <child link="base_link_inertia"/>
    <origin xyz="0 0 0" rpy="0 0 3.141592653589793"/>
  </joint>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link_inertia"/>
    <child link="shoulder_link"/>
    <origin xyz="0 0 0.1807" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.0943951023931953"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/>
    <child link="upper_arm_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="330" velocity="2.0943951023931953"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/>
    <child link="forearm_link"/>
    <origin xyz="-0.6127 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="150" velocity="3.141592653589793"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/>
    <child link="wrist_1_link"/>
    <origin xyz="-0.57155 0 0.17415" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.141592653589793"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/>
    <child link="wrist_2_link"/>
    <origin xyz="0 -0.11985 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.141592653589793"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/>
    <child link="wrist_3_link"/>
    <origin xyz="0 0.11655 0" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="56" velocity="3.141592653589793"/>
  </joint>
  <joint name="wrist_3-flange" type="fixed">
    <parent link="wrist_3_link"/>
    <child link="flange"/>
    <origin xyz="0 0 0" rpy="0 -1.5707963267948966 -1.5707963267948966"/>
  </joint>
  <joint name="flange-tool0" type="fixed">
    <parent link="flange"/>
    <child link="tool0"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 1.5707963267948966"/>
  </joint>

  <gazebo reference="shoulder_link">
    <material>Gazebo/Blue</material>
  </gazebo>
</robot>
