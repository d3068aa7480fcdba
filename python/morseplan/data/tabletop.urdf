<?xml version="1.0"?>
<robot name="dual_arm">
  <link name="base">
    <collision><origin xyz="0 0 0.15"/><geometry><box size="0.66 0.66 0.3"/></geometry></collision>
  </link>
  <link name="torso">
    <collision><origin xyz="-0.08 0 0.78"/><geometry><box size="0.3 0.44 0.95"/></geometry></collision>
  </link>
  <joint name="torso_fixed" type="fixed">
    <parent link="base"/><child link="torso"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/>
  </joint>
  <link name="head">
    <collision><origin xyz="0 0 0"/><geometry><box size="0.2 0.28 0.16"/></geometry></collision>
  </link>
  <joint name="head_fixed" type="fixed">
    <parent link="torso"/><child link="head"/>
    <origin xyz="-0.05 0 1.4"/><axis xyz="0 0 1"/>
  </joint>
  <link name="l_shoulder_pan_link">
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.14"/></geometry></collision>
  </link>
  <joint name="l_shoulder_pan_joint" type="revolute">
    <parent link="torso"/><child link="l_shoulder_pan_link"/>
    <origin xyz="0.05 0.24 1.15"/><axis xyz="0 0 1"/>
    <limit lower="-0.7" upper="2.3" effort="30" velocity="3"/>
  </joint>
  <link name="l_shoulder_lift_link">
    <collision><origin xyz="0 0 0"/><geometry><box size="0.08 0.08 0.08"/></geometry></collision>
  </link>
  <joint name="l_shoulder_lift_joint" type="revolute">
    <parent link="l_shoulder_pan_link"/><child link="l_shoulder_lift_link"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="1.4" effort="30" velocity="3"/>
  </joint>
  <link name="l_upper_arm_link">
    <collision><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.045" length="0.28"/></geometry></collision>
  </link>
  <joint name="l_upper_arm_roll_joint" type="revolute">
    <parent link="l_shoulder_lift_link"/><child link="l_upper_arm_link"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3.9" upper="0.8" effort="30" velocity="3"/>
  </joint>
  <link name="l_elbow_flex_link">
    <collision><origin xyz="0 0 0"/><geometry><box size="0.07 0.07 0.07"/></geometry></collision>
  </link>
  <joint name="l_elbow_flex_joint" type="revolute">
    <parent link="l_upper_arm_link"/><child link="l_elbow_flex_link"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.3" upper="0.0" effort="30" velocity="3"/>
  </joint>
  <link name="l_forearm_link">
    <collision><origin xyz="0.16 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.035" length="0.2"/></geometry></collision>
  </link>
  <joint name="l_forearm_roll_joint" type="continuous">
    <parent link="l_elbow_flex_link"/><child link="l_forearm_link"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
  </joint>
  <link name="l_wrist_flex_link">
    <collision><origin xyz="0 0 0"/><geometry><box size="0.04 0.04 0.04"/></geometry></collision>
  </link>
  <joint name="l_wrist_flex_joint" type="revolute">
    <parent link="l_forearm_link"/><child link="l_wrist_flex_link"/>
    <origin xyz="0.32 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.1" upper="0.0" effort="30" velocity="3"/>
  </joint>
  <link name="l_gripper_link">
    <collision><origin xyz="0.09 0 0"/><geometry><box size="0.12 0.08 0.03"/></geometry></collision>
  </link>
  <joint name="l_wrist_roll_joint" type="continuous">
    <parent link="l_wrist_flex_link"/><child link="l_gripper_link"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
  </joint>
  <link name="r_shoulder_pan_link">
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><cylinder radius="0.06" length="0.14"/></geometry></collision>
  </link>
  <joint name="r_shoulder_pan_joint" type="revolute">
    <parent link="torso"/><child link="r_shoulder_pan_link"/>
    <origin xyz="0.05 -0.24 1.15"/><axis xyz="0 0 1"/>
    <limit lower="-2.3" upper="0.7" effort="30" velocity="3"/>
  </joint>
  <link name="r_shoulder_lift_link">
    <collision><origin xyz="0 0 0"/><geometry><box size="0.08 0.08 0.08"/></geometry></collision>
  </link>
  <joint name="r_shoulder_lift_joint" type="revolute">
    <parent link="r_shoulder_pan_link"/><child link="r_shoulder_lift_link"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.5" upper="1.4" effort="30" velocity="3"/>
  </joint>
  <link name="r_upper_arm_link">
    <collision><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.045" length="0.28"/></geometry></collision>
  </link>
  <joint name="r_upper_arm_roll_joint" type="revolute">
    <parent link="r_shoulder_lift_link"/><child link="r_upper_arm_link"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.8" upper="3.9" effort="30" velocity="3"/>
  </joint>
  <link name="r_elbow_flex_link">
    <collision><origin xyz="0 0 0"/><geometry><box size="0.07 0.07 0.07"/></geometry></collision>
  </link>
  <joint name="r_elbow_flex_joint" type="revolute">
    <parent link="r_upper_arm_link"/><child link="r_elbow_flex_link"/>
    <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.3" upper="0.0" effort="30" velocity="3"/>
  </joint>
  <link name="r_forearm_link">
    <collision><origin xyz="0.16 0 0" rpy="0 1.5707963267948966 0"/><geometry><cylinder radius="0.035" length="0.2"/></geometry></collision>
  </link>
  <joint name="r_forearm_roll_joint" type="continuous">
    <parent link="r_elbow_flex_link"/><child link="r_forearm_link"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
  </joint>
  <link name="r_wrist_flex_link">
    <collision><origin xyz="0 0 0"/><geometry><box size="0.04 0.04 0.04"/></geometry></collision>
  </link>
  <joint name="r_wrist_flex_joint" type="revolute">
    <parent link="r_forearm_link"/><child link="r_wrist_flex_link"/>
    <origin xyz="0.32 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2.1" upper="0.0" effort="30" velocity="3"/>
  </joint>
  <link name="r_gripper_link">
    <collision><origin xyz="0.09 0 0"/><geometry><box size="0.12 0.08 0.03"/></geometry></collision>
  </link>
  <joint name="r_wrist_roll_joint" type="continuous">
    <parent link="r_wrist_flex_link"/><child link="r_gripper_link"/>
    <origin xyz="0 0 0"/><axis xyz="1 0 0"/>
  </joint>
</robot>
