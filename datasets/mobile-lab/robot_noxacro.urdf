<?xml version="1.0" ?>
<robot name="mm_lab">
  <link name="base_footprint"/>
  <link name="base_link">
    <inertial>
      <origin rpy="0 0 0" xyz="-0.0036 0.0 0.0014"/>
      <mass value="70.1294"/>
      <inertia ixx="1.2869" ixy="0.0" ixz="0.0" iyy="1.1236" iyz="0.0" izz="0.986"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.1"/>
      <geometry>
        <cylinder length="0.3" radius="0.27"/>
      </geometry>
      <material name="White">
        <color rgba="0.9 0.9 0.9 1"/>
      </material>
    </visual>
  </link>
  <joint name="base_footprint_joint" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0.0985"/>
    <parent link="base_footprint"/>
    <child link="base_link"/>
  </joint>
  <link name="wheel_left_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <mass value="1.82"/>
      <inertia ixx="0.0045" ixy="0.0" ixz="0.0" iyy="0.0045" iyz="0.0" izz="0.0084"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963267948966 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder length="0.04" radius="0.0985"/>
      </geometry>
      <material name="DarkGrey">
        <color rgba="0.2 0.2 0.2 1"/>
      </material>
    </visual>
  </link>
  <joint name="wheel_left_joint" type="continuous">
    <origin rpy="0 0 0" xyz="0 0.2022 0"/>
    <parent link="base_link"/>
    <child link="wheel_left_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.85" velocity="17.4"/>
  </joint>
  <link name="wheel_right_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <mass value="1.82"/>
      <inertia ixx="0.0045" ixy="0.0" ixz="0.0" iyy="0.0045" iyz="0.0" izz="0.0084"/>
    </inertial>
    <visual>
      <origin rpy="1.5707963267948966 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder length="0.04" radius="0.0985"/>
      </geometry>
      <material name="DarkGrey">
        <color rgba="0.2 0.2 0.2 1"/>
      </material>
    </visual>
  </link>
  <joint name="wheel_right_joint" type="continuous">
    <origin rpy="0 0 0" xyz="0 -0.2022 0"/>
    <parent link="base_link"/>
    <child link="wheel_right_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.85" velocity="17.4"/>
  </joint>
  <link name="torso_fixed_link">
    <inertial>
      <origin rpy="0 0 0" xyz="-0.0722 0.0057 0.2656"/>
      <mass value="13.2775"/>
      <inertia ixx="0.3861" ixy="0.0" ixz="0.0" iyy="0.3388" iyz="0.0" izz="0.1048"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.275"/>
      <geometry>
        <box size="0.2 0.26 0.55"/>
      </geometry>
      <material name="White">
        <color rgba="0.9 0.9 0.9 1"/>
      </material>
    </visual>
  </link>
  <joint name="torso_fixed_joint" type="fixed">
    <origin rpy="0 0 0" xyz="-0.086 0 0.19"/>
    <parent link="base_link"/>
    <child link="torso_fixed_link"/>
  </joint>
  <link name="torso_lift_link">
    <inertial>
      <origin rpy="0 0 0" xyz="-0.0013 -0.0009 0.2935"/>
      <mass value="10.7796"/>
      <inertia ixx="0.3354" ixy="0.0" ixz="0.0" iyy="0.3308" iyz="0.0" izz="0.0482"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.2"/>
      <geometry>
        <box size="0.18 0.24 0.4"/>
      </geometry>
      <material name="White">
        <color rgba="0.9 0.9 0.9 1"/>
      </material>
    </visual>
  </link>
  <joint name="torso_lift_joint" type="prismatic">
    <origin rpy="0 0 0" xyz="0 0 0.185"/>
    <parent link="torso_fixed_link"/>
    <child link="torso_lift_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="450.0" lower="0.0" upper="0.38" velocity="0.1"/>
    <dynamics damping="100.0"/>
  </joint>
  <link name="shoulder_pan_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0927 -0.0056 0.0564"/>
      <mass value="2.5587"/>
      <inertia ixx="0.0043" ixy="0.0" ixz="0.0" iyy="0.0087" iyz="0.0" izz="0.0087"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0.06 0 0.03"/>
      <geometry>
        <box size="0.16 0.1 0.12"/>
      </geometry>
      <material name="Blue">
        <color rgba="0.35 0.45 0.7 1"/>
      </material>
    </visual>
  </link>
  <joint name="shoulder_pan_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.12 0 0.345"/>
    <parent link="torso_lift_link"/>
    <child link="shoulder_pan_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="33.82" lower="-1.6" upper="1.6" velocity="1.256"/>
    <dynamics damping="1.0"/>
  </joint>
  <link name="shoulder_lift_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.1432 0.0072 -0.0001"/>
      <mass value="2.6615"/>
      <inertia ixx="0.0028" ixy="0.0" ixz="0.0" iyy="0.0111" iyz="0.0" izz="0.0112"/>
    </inertial>
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.11 0 0"/>
      <geometry>
        <cylinder length="0.22" radius="0.055"/>
      </geometry>
      <material name="Blue">
        <color rgba="0.35 0.45 0.7 1"/>
      </material>
    </visual>
  </link>
  <joint name="shoulder_lift_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.115 0 0.06"/>
    <parent link="shoulder_pan_link"/>
    <child link="shoulder_lift_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="131.76" lower="-1.22" upper="1.52" velocity="1.454"/>
    <dynamics damping="1.0"/>
  </joint>
  <link name="upperarm_roll_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.1165 0.0014 0.0000"/>
      <mass value="2.3311"/>
      <inertia ixx="0.0019" ixy="0.0" ixz="0.0" iyy="0.0045" iyz="0.0" izz="0.0047"/>
    </inertial>
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.07 0 0"/>
      <geometry>
        <cylinder length="0.14" radius="0.05"/>
      </geometry>
      <material name="White">
        <color rgba="0.9 0.9 0.9 1"/>
      </material>
    </visual>
  </link>
  <joint name="upperarm_roll_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.22 0 0"/>
    <parent link="shoulder_lift_link"/>
    <child link="upperarm_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="76.94" lower="-3.1" upper="3.1" velocity="1.571"/>
    <dynamics damping="5.0"/>
  </joint>
  <link name="elbow_flex_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.1279 0.0073 0.0000"/>
      <mass value="2.1299"/>
      <inertia ixx="0.0024" ixy="0.0" ixz="0.0" iyy="0.0082" iyz="0.0" izz="0.0084"/>
    </inertial>
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.1 0 0"/>
      <geometry>
        <cylinder length="0.2" radius="0.048"/>
      </geometry>
      <material name="Blue">
        <color rgba="0.35 0.45 0.7 1"/>
      </material>
    </visual>
  </link>
  <joint name="elbow_flex_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.135 0 0"/>
    <parent link="upperarm_roll_link"/>
    <child link="elbow_flex_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="66.18" lower="-2.25" upper="2.25" velocity="1.521"/>
    <dynamics damping="1.0"/>
  </joint>
  <link name="forearm_roll_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.1097 -0.0266 0.0000"/>
      <mass value="1.6563"/>
      <inertia ixx="0.0016" ixy="0.0" ixz="0.0" iyy="0.003" iyz="0.0" izz="0.0035"/>
    </inertial>
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.06 0 0"/>
      <geometry>
        <cylinder length="0.12" radius="0.045"/>
      </geometry>
      <material name="White">
        <color rgba="0.9 0.9 0.9 1"/>
      </material>
    </visual>
  </link>
  <joint name="forearm_roll_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.195 0 0"/>
    <parent link="elbow_flex_link"/>
    <child link="forearm_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="29.35" lower="-3.1" upper="3.1" velocity="1.571"/>
    <dynamics damping="5.0"/>
  </joint>
  <link name="wrist_flex_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0882 0.0009 -0.0001"/>
      <mass value="1.725"/>
      <inertia ixx="0.0018" ixy="0.0" ixz="0.0" iyy="0.0042" iyz="0.0" izz="0.0042"/>
    </inertial>
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.06 0 0"/>
      <geometry>
        <cylinder length="0.12" radius="0.042"/>
      </geometry>
      <material name="Blue">
        <color rgba="0.35 0.45 0.7 1"/>
      </material>
    </visual>
  </link>
  <joint name="wrist_flex_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.125 0 0"/>
    <parent link="forearm_roll_link"/>
    <child link="wrist_flex_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="25.7" lower="-2.16" upper="2.16" velocity="2.268"/>
    <dynamics damping="1.0"/>
  </joint>
  <link name="wrist_roll_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0095 0.0004 -0.0002"/>
      <mass value="0.1354"/>
      <inertia ixx="0.0001" ixy="0.0" ixz="0.0" iyy="0.0001" iyz="0.0" izz="0.0001"/>
    </inertial>
    <visual>
      <origin rpy="0 1.5707963267948966 0" xyz="0.02 0 0"/>
      <geometry>
        <cylinder length="0.04" radius="0.04"/>
      </geometry>
      <material name="White">
        <color rgba="0.9 0.9 0.9 1"/>
      </material>
    </visual>
  </link>
  <joint name="wrist_roll_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.14 0 0"/>
    <parent link="wrist_flex_link"/>
    <child link="wrist_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="7.36" lower="-3.1" upper="3.1" velocity="2.268"/>
    <dynamics damping="5.0"/>
  </joint>
  <link name="gripper_link">
    <inertial>
      <origin rpy="0 0 0" xyz="-0.09 -0.0001 -0.0017"/>
      <mass value="1.5175"/>
      <inertia ixx="0.0013" ixy="0.0" ixz="0.0" iyy="0.0019" iyz="0.0" izz="0.0024"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="-0.07 0 0"/>
      <geometry>
        <box size="0.1 0.13 0.06"/>
      </geometry>
      <material name="DarkGrey">
        <color rgba="0.2 0.2 0.2 1"/>
      </material>
    </visual>
  </link>
  <joint name="gripper_axis" type="fixed">
    <origin rpy="0 0 0" xyz="0.165 0 0"/>
    <parent link="wrist_roll_link"/>
    <child link="gripper_link"/>
    <axis xyz="0 1 0"/>
  </joint>
  <link name="r_gripper_finger_link">
    <inertial>
      <origin rpy="0 0 0" xyz="-0.01 0 0"/>
      <mass value="0.0798"/>
      <inertia ixx="0.002" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0.101425 0"/>
      <geometry>
        <box size="0.06 0.012 0.03"/>
      </geometry>
      <material name="DarkGrey">
        <color rgba="0.2 0.2 0.2 1"/>
      </material>
    </visual>
  </link>
  <joint name="r_gripper_finger_joint" type="prismatic">
    <origin rpy="0 0 0" xyz="0 0.015425 0"/>
    <parent link="gripper_link"/>
    <child link="r_gripper_finger_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="60" lower="0.0" upper="0.05" velocity="0.05"/>
    <dynamics damping="100.0"/>
  </joint>
  <link name="l_gripper_finger_link">
    <inertial>
      <origin rpy="0 0 0" xyz="-0.01 0 0"/>
      <mass value="0.0798"/>
      <inertia ixx="0.002" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 -0.101425 0"/>
      <geometry>
        <box size="0.06 0.012 0.03"/>
      </geometry>
      <material name="DarkGrey">
        <color rgba="0.2 0.2 0.2 1"/>
      </material>
    </visual>
  </link>
  <joint name="l_gripper_finger_joint" type="prismatic">
    <origin rpy="0 0 0" xyz="0 -0.015425 0"/>
    <parent link="gripper_link"/>
    <child link="l_gripper_finger_link"/>
    <axis xyz="0 -1 0"/>
    <limit effort="60" lower="0.0" upper="0.05" velocity="0.05"/>
    <dynamics damping="100.0"/>
  </joint>
  <link name="head_pan_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0321 0.0161 0.039"/>
      <mass value="2.2556"/>
      <inertia ixx="0.0129" ixy="0.0" ixz="0.0" iyy="0.0095" iyz="0.0" izz="0.0184"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0.03 0 0.04"/>
      <geometry>
        <box size="0.12 0.24 0.08"/>
      </geometry>
      <material name="White">
        <color rgba="0.9 0.9 0.9 1"/>
      </material>
    </visual>
  </link>
  <joint name="head_pan_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.053 0 0.603"/>
    <parent link="torso_lift_link"/>
    <child link="head_pan_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="0.32" lower="-1.57" upper="1.57" velocity="1.57"/>
  </joint>
  <link name="head_tilt_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.0081 0.0025 0.0113"/>
      <mass value="0.9087"/>
      <inertia ixx="0.0061" ixy="0.0" ixz="0.0" iyy="0.0014" iyz="0.0" izz="0.0061"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0.02 0 0"/>
      <geometry>
        <box size="0.08 0.22 0.06"/>
      </geometry>
      <material name="DarkGrey">
        <color rgba="0.2 0.2 0.2 1"/>
      </material>
    </visual>
  </link>
  <joint name="head_tilt_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.1425 0 0.058"/>
    <parent link="head_pan_link"/>
    <child link="head_tilt_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="0.68" lower="-0.76" upper="1.45" velocity="1.57"/>
  </joint>
  <link name="head_camera_link"/>
  <joint name="head_camera_joint" type="fixed">
    <origin rpy="0 0 0" xyz="0.055 0 0.0225"/>
    <parent link="head_tilt_link"/>
    <child link="head_camera_link"/>
  </joint>
  <transmission name="torso_lift_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="torso_lift_joint">
      <hardwareInterface>hardware_interface/PositionJointInterface</hardwareInterface>
    </joint>
    <actuator name="torso_lift_motor">
      <mechanicalReduction>1</mechanicalReduction>
    </actuator>
  </transmission>
  <gazebo reference="base_link">
    <kp>100000000.0</kp>
    <kd>10.0</kd>
    <mu1>0.1</mu1>
    <mu2>0.1</mu2>
  </gazebo>
</robot>
