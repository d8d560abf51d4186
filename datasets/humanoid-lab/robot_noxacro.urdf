<?xml version="1.0" ?>
<robot name="hlab_upper_body">
  <material name="Grey">
    <color rgba="0.6 0.6 0.6 1.0"/>
  </material>
  <material name="Black">
    <color rgba="0.1 0.1 0.1 1.0"/>
  </material>
  <link name="stand"/>
  <joint name="stand_joint" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0.85"/>
    <parent link="stand"/>
    <child link="pelvis"/>
  </joint>
  <link name="pelvis">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.03"/>
      <mass value="6.2"/>
      <inertia ixx="0.05394" ixy="0.0" ixz="0.0" iyy="0.0281067" iyz="0.0" izz="0.0671667"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.03"/>
      <geometry>
        <box size="0.2 0.3 0.12"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <link name="torso_yaw_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.03"/>
      <mass value="1.8"/>
      <inertia ixx="0.0027" ixy="0.0" ixz="0.0" iyy="0.0027" iyz="0.0" izz="0.00432"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.03"/>
      <geometry>
        <box size="0.12 0.12 0.06"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="torso_yaw_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0.11"/>
    <parent link="pelvis"/>
    <child link="torso_yaw_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="120.0" lower="-0.79" upper="0.79" velocity="1.0"/>
  </joint>
  <link name="chest_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.2"/>
      <mass value="9.5"/>
      <inertia ixx="0.207733" ixy="0.0" ixz="0.0" iyy="0.158333" iyz="0.0" izz="0.112733"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.2"/>
      <geometry>
        <box size="0.2 0.32 0.4"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="torso_pitch_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0.06"/>
    <parent link="torso_yaw_link"/>
    <child link="chest_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="160.0" lower="-0.26" upper="0.61" velocity="1.0"/>
  </joint>
  <link name="neck_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0.03"/>
      <mass value="0.4"/>
      <inertia ixx="0.00024" ixy="0.0" ixz="0.0" iyy="0.00024" iyz="0.0" izz="0.00024"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0.03"/>
      <geometry>
        <box size="0.06 0.06 0.06"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="head_yaw_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0.42"/>
    <parent link="chest_link"/>
    <child link="neck_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="6.0" lower="-1.4" upper="1.4" velocity="3.0"/>
  </joint>
  <link name="head_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0.02 0 0.08"/>
      <mass value="1.3"/>
      <inertia ixx="0.00563333" ixy="0.0" ixz="0.0" iyy="0.00628333" iyz="0.0" izz="0.00489667"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0.02 0 0.08"/>
      <geometry>
        <box size="0.16 0.14 0.18"/>
      </geometry>
      <material name="Black"/>
    </visual>
  </link>
  <joint name="head_pitch_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0.05"/>
    <parent link="neck_link"/>
    <child link="head_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="6.0" lower="-0.5" upper="0.7" velocity="3.0"/>
  </joint>
  <link name="head_camera_link"/>
  <joint name="head_camera_joint" type="fixed">
    <origin rpy="0 0 0" xyz="0.085 0 0.09"/>
    <parent link="head_link"/>
    <child link="head_camera_link"/>
  </joint>
  <link name="r_shoulder_mount_link"/>
  <joint name="r_shoulder_mount_joint" type="fixed">
    <origin rpy="0 0 0" xyz="0.0 -0.205 0.34"/>
    <parent link="chest_link"/>
    <child link="r_shoulder_mount_link"/>
  </joint>
  <link name="r_shoulder_pitch_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 -0.02 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0006375" ixy="0.0" ixz="0.0" iyy="0.000735" iyz="0.0" izz="0.0006375"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 -0.02 0"/>
      <geometry>
        <box size="0.07 0.06 0.07"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="r_shoulder_pitch_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <parent link="r_shoulder_mount_link"/>
    <child link="r_shoulder_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="60.0" lower="-2.6" upper="1.0" velocity="2.0"/>
  </joint>
  <link name="r_shoulder_roll_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 -0.03"/>
      <mass value="0.8"/>
      <inertia ixx="0.000653333" ixy="0.0" ixz="0.0" iyy="0.000653333" iyz="0.0" izz="0.000653333"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 -0.03"/>
      <geometry>
        <box size="0.07 0.07 0.07"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="r_shoulder_roll_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 -0.045 0"/>
    <parent link="r_shoulder_pitch_link"/>
    <child link="r_shoulder_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="60.0" lower="-1.6" upper="0.2" velocity="2.0"/>
  </joint>
  <link name="r_upper_arm_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 -0.1"/>
      <mass value="1.6"/>
      <inertia ixx="0.00598667" ixy="0.0" ixz="0.0" iyy="0.00598667" iyz="0.0" izz="0.00130667"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 -0.1"/>
      <geometry>
        <box size="0.07 0.07 0.2"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="r_shoulder_yaw_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 -0.085"/>
    <parent link="r_shoulder_roll_link"/>
    <child link="r_upper_arm_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="30.0" lower="-1.7" upper="1.7" velocity="2.5"/>
  </joint>
  <link name="r_elbow_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 -0.04"/>
      <mass value="0.7"/>
      <inertia ixx="0.000583333" ixy="0.0" ixz="0.0" iyy="0.000583333" iyz="0.0" izz="0.00042"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 -0.04"/>
      <geometry>
        <box size="0.06 0.06 0.08"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="r_elbow_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.012 0 -0.195"/>
    <parent link="r_upper_arm_link"/>
    <child link="r_elbow_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="30.0" lower="-2.3" upper="0.0" velocity="2.5"/>
  </joint>
  <link name="r_forearm_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 -0.1"/>
      <mass value="1.1"/>
      <inertia ixx="0.00394396" ixy="0.0" ixz="0.0" iyy="0.00394396" iyz="0.0" izz="0.000554583"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 -0.1"/>
      <geometry>
        <box size="0.055 0.055 0.2"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="r_wrist_yaw_joint" type="revolute">
    <origin rpy="0 0 0" xyz="-0.012 0 -0.055"/>
    <parent link="r_elbow_link"/>
    <child link="r_forearm_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="12.0" lower="-1.9" upper="1.9" velocity="3.0"/>
  </joint>
  <link name="r_wrist_pitch_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <mass value="0.25"/>
      <inertia ixx="6.66667e-05" ixy="0.0" ixz="0.0" iyy="6.66667e-05" iyz="0.0" izz="6.66667e-05"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <box size="0.04 0.04 0.04"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="r_wrist_pitch_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 -0.195"/>
    <parent link="r_forearm_link"/>
    <child link="r_wrist_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="8.0" lower="-1.2" upper="1.2" velocity="3.0"/>
  </joint>
  <link name="r_hand_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 -0.06"/>
      <mass value="0.55"/>
      <inertia ixx="0.00070125" ixy="0.0" ixz="0.0" iyy="0.000953333" iyz="0.0" izz="0.000334583"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 -0.06"/>
      <geometry>
        <box size="0.08 0.03 0.12"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="r_wrist_roll_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <parent link="r_wrist_pitch_link"/>
    <child link="r_hand_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="8.0" lower="-0.9" upper="0.9" velocity="3.0"/>
  </joint>
  <link name="r_thumb_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 -0.02"/>
      <mass value="0.03"/>
      <inertia ixx="4.5625e-06" ixy="0.0" ixz="0.0" iyy="4.5625e-06" iyz="0.0" izz="1.125e-06"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 -0.02"/>
      <geometry>
        <box size="0.015 0.015 0.04"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="r_thumb_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.03 -0.01 -0.05"/>
    <parent link="r_hand_link"/>
    <child link="r_thumb_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="1.0" lower="0.0" upper="1.4" velocity="4.0"/>
  </joint>
  <link name="r_fingers_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 -0.03"/>
      <mass value="0.06"/>
      <inertia ixx="1.9125e-05" ixy="0.0" ixz="0.0" iyy="4.25e-05" iyz="0.0" izz="2.5625e-05"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 -0.03"/>
      <geometry>
        <box size="0.07 0.015 0.06"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="r_fingers_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 -0.12"/>
    <parent link="r_hand_link"/>
    <child link="r_fingers_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="2.0" lower="-1.5" upper="0.0" velocity="4.0"/>
  </joint>
  <link name="r_palm_marker_plate"/>
  <joint name="r_palm_marker_plate_joint" type="fixed">
    <origin rpy="0 0 0" xyz="0 0.025 -0.086"/>
    <parent link="r_hand_link"/>
    <child link="r_palm_marker_plate"/>
  </joint>
  <link name="l_shoulder_mount_link"/>
  <joint name="l_shoulder_mount_joint" type="fixed">
    <origin rpy="0 0 0" xyz="0.0 0.205 0.34"/>
    <parent link="chest_link"/>
    <child link="l_shoulder_mount_link"/>
  </joint>
  <link name="l_shoulder_pitch_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0.02 0"/>
      <mass value="0.9"/>
      <inertia ixx="0.0006375" ixy="0.0" ixz="0.0" iyy="0.000735" iyz="0.0" izz="0.0006375"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0.02 0"/>
      <geometry>
        <box size="0.07 0.06 0.07"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="l_shoulder_pitch_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0"/>
    <parent link="l_shoulder_mount_link"/>
    <child link="l_shoulder_pitch_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="60.0" lower="-2.6" upper="1.0" velocity="2.0"/>
  </joint>
  <link name="l_shoulder_roll_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 -0.03"/>
      <mass value="0.8"/>
      <inertia ixx="0.000653333" ixy="0.0" ixz="0.0" iyy="0.000653333" iyz="0.0" izz="0.000653333"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 -0.03"/>
      <geometry>
        <box size="0.07 0.07 0.07"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="l_shoulder_roll_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0.045 0"/>
    <parent link="l_shoulder_pitch_link"/>
    <child link="l_shoulder_roll_link"/>
    <axis xyz="1 0 0"/>
    <limit effort="60.0" lower="-0.2" upper="1.6" velocity="2.0"/>
  </joint>
  <link name="l_upper_arm_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 -0.1"/>
      <mass value="1.6"/>
      <inertia ixx="0.00598667" ixy="0.0" ixz="0.0" iyy="0.00598667" iyz="0.0" izz="0.00130667"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 -0.1"/>
      <geometry>
        <box size="0.07 0.07 0.2"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="l_shoulder_yaw_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 -0.085"/>
    <parent link="l_shoulder_roll_link"/>
    <child link="l_upper_arm_link"/>
    <axis xyz="0 0 1"/>
    <limit effort="30.0" lower="-1.7" upper="1.7" velocity="2.5"/>
  </joint>
  <link name="l_forearm_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 -0.12"/>
      <mass value="1.5"/>
      <inertia ixx="0.00765" ixy="0.0" ixz="0.0" iyy="0.00765" iyz="0.0" izz="0.0009"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 -0.12"/>
      <geometry>
        <box size="0.06 0.06 0.24"/>
      </geometry>
      <material name="Grey"/>
    </visual>
  </link>
  <joint name="l_elbow_joint" type="revolute">
    <origin rpy="0 0 0" xyz="0.012 0 -0.195"/>
    <parent link="l_upper_arm_link"/>
    <child link="l_forearm_link"/>
    <axis xyz="0 1 0"/>
    <limit effort="30.0" lower="-2.3" upper="0.0" velocity="2.5"/>
  </joint>
  <transmission name="r_elbow_trans">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="r_elbow_joint">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="r_elbow_motor">
      <mechanicalReduction>160</mechanicalReduction>
    </actuator>
  </transmission>
  <gazebo reference="chest_link">
    <material>Gazebo/Grey</material>
  </gazebo>
</robot>
