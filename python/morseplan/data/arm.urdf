<?xml version="1.0"?>
<robot name="arm7">
  <link name="link0">
    <collision><origin xyz="0 0 0.05" rpy="0 0 0"/><geometry><sphere radius="0.09"/></geometry></collision>
    <collision><origin xyz="0 0 0.17" rpy="0 0 0"/><geometry><sphere radius="0.07"/></geometry></collision>
    <collision><origin xyz="-0.06 0 0.06" rpy="0 0 0"/><geometry><sphere radius="0.07"/></geometry></collision>
  </link>
  <link name="link1">
    <collision><origin xyz="0 -0.07 0" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry></collision>
    <collision><origin xyz="0 -0.02 0" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry></collision>
    <collision><origin xyz="0 0 -0.11" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry></collision>
    <collision><origin xyz="0 0 -0.17" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry></collision>
  </link>
  <link name="link2">
    <collision><origin xyz="0 0 0.03" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry></collision>
    <collision><origin xyz="0 0 0.08" rpy="0 0 0"/><geometry><sphere radius="0.065"/></geometry></collision>
    <collision><origin xyz="0 -0.11 0" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry></collision>
    <collision><origin xyz="0 -0.17 0" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry></collision>
  </link>
  <link name="link3">
    <collision><origin xyz="0 0 -0.1" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry></collision>
    <collision><origin xyz="0 0 -0.05" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></collision>
    <collision><origin xyz="0.08 0.06 0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></collision>
    <collision><origin xyz="0.08 0.02 0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></collision>
  </link>
  <link name="link4">
    <collision><origin xyz="-0.08 0.1 0" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry></collision>
    <collision><origin xyz="0 0 0.02" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></collision>
    <collision><origin xyz="0 0 0.06" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></collision>
    <collision><origin xyz="-0.08 0.06 0" rpy="0 0 0"/><geometry><sphere radius="0.055"/></geometry></collision>
  </link>
  <link name="link5">
    <collision><origin xyz="0 0.055 0" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry></collision>
    <collision><origin xyz="0 0.08 0" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry></collision>
    <collision><origin xyz="0 0 -0.22" rpy="0 0 0"/><geometry><sphere radius="0.06"/></geometry></collision>
    <collision><origin xyz="0 0.05 -0.18" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
    <collision><origin xyz="0.01 0.08 -0.14" rpy="0 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
    <collision><origin xyz="0.01 0.085 -0.11" rpy="0 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
    <collision><origin xyz="0.01 0.09 -0.08" rpy="0 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
    <collision><origin xyz="0.01 0.095 -0.05" rpy="0 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
    <collision><origin xyz="-0.01 0.08 -0.14" rpy="0 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
    <collision><origin xyz="-0.01 0.085 -0.11" rpy="0 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
    <collision><origin xyz="-0.01 0.09 -0.08" rpy="0 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
    <collision><origin xyz="-0.01 0.095 -0.05" rpy="0 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
  </link>
  <link name="link6">
    <collision><origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
    <collision><origin xyz="0.08 -0.01 0" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
    <collision><origin xyz="0.08 0.035 0" rpy="0 0 0"/><geometry><sphere radius="0.052"/></geometry></collision>
  </link>
  <link name="link7">
    <collision><origin xyz="0 0 0.07" rpy="0 0 0"/><geometry><sphere radius="0.05"/></geometry></collision>
    <collision><origin xyz="0.02 0.04 0.08" rpy="0 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
    <collision><origin xyz="0.04 0.02 0.08" rpy="0 0 0"/><geometry><sphere radius="0.025"/></geometry></collision>
    <collision><origin xyz="0.04 0.06 0.085" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
    <collision><origin xyz="0.06 0.04 0.085" rpy="0 0 0"/><geometry><sphere radius="0.02"/></geometry></collision>
  </link>
  <link name="link8">
  </link>
  <link name="hand">
    <collision><origin xyz="0 -0.075 0.01" rpy="0 0 0"/><geometry><sphere radius="0.028"/></geometry></collision>
    <collision><origin xyz="0 -0.045 0.01" rpy="0 0 0"/><geometry><sphere radius="0.028"/></geometry></collision>
    <collision><origin xyz="0 -0.015 0.01" rpy="0 0 0"/><geometry><sphere radius="0.028"/></geometry></collision>
    <collision><origin xyz="0 0.015 0.01" rpy="0 0 0"/><geometry><sphere radius="0.028"/></geometry></collision>
    <collision><origin xyz="0 0.045 0.01" rpy="0 0 0"/><geometry><sphere radius="0.028"/></geometry></collision>
    <collision><origin xyz="0 0.075 0.01" rpy="0 0 0"/><geometry><sphere radius="0.028"/></geometry></collision>
    <collision><origin xyz="0 -0.075 0.03" rpy="0 0 0"/><geometry><sphere radius="0.026"/></geometry></collision>
    <collision><origin xyz="0 -0.045 0.03" rpy="0 0 0"/><geometry><sphere radius="0.026"/></geometry></collision>
    <collision><origin xyz="0 -0.015 0.03" rpy="0 0 0"/><geometry><sphere radius="0.026"/></geometry></collision>
    <collision><origin xyz="0 0.015 0.03" rpy="0 0 0"/><geometry><sphere radius="0.026"/></geometry></collision>
    <collision><origin xyz="0 0.045 0.03" rpy="0 0 0"/><geometry><sphere radius="0.026"/></geometry></collision>
    <collision><origin xyz="0 0.075 0.03" rpy="0 0 0"/><geometry><sphere radius="0.026"/></geometry></collision>
    <collision><origin xyz="0 -0.075 0.05" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
    <collision><origin xyz="0 -0.045 0.05" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
    <collision><origin xyz="0 -0.015 0.05" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
    <collision><origin xyz="0 0.015 0.05" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
    <collision><origin xyz="0 0.045 0.05" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
    <collision><origin xyz="0 0.075 0.05" rpy="0 0 0"/><geometry><sphere radius="0.024"/></geometry></collision>
  </link>
  <link name="finger_left">
    <collision><origin xyz="0 0.015 0.022" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></collision>
    <collision><origin xyz="0 0.008 0.044" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <link name="finger_right">
    <collision><origin xyz="0 -0.015 0.022" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></collision>
    <collision><origin xyz="0 -0.008 0.044" rpy="0 0 0"/><geometry><sphere radius="0.012"/></geometry></collision>
  </link>
  <link name="tcp">
  </link>
  <joint name="j1" type="revolute"><parent link="link0"/><child link="link1"/><origin xyz="0 0 0.34" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" effort="50" velocity="2.0"/></joint>
  <joint name="j2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-1.7" upper="1.7" effort="50" velocity="2.0"/></joint>
  <joint name="j3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0 -0.32 0" rpy="1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" effort="50" velocity="2.0"/></joint>
  <joint name="j4" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0.08 0 0" rpy="1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-3.0" upper="-0.1" effort="50" velocity="2.0"/></joint>
  <joint name="j5" type="revolute"><parent link="link4"/><child link="link5"/><origin xyz="-0.08 0.39 0" rpy="-1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" effort="50" velocity="2.0"/></joint>
  <joint name="j6" type="revolute"><parent link="link5"/><child link="link6"/><origin xyz="0 0 0" rpy="1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="0.0" upper="3.7" effort="50" velocity="2.0"/></joint>
  <joint name="j7" type="revolute"><parent link="link6"/><child link="link7"/><origin xyz="0.09 0 0" rpy="1.5708 0 0"/><axis xyz="0 0 1"/><limit lower="-2.8" upper="2.8" effort="50" velocity="2.0"/></joint>
  <joint name="flange" type="fixed"><parent link="link7"/><child link="link8"/><origin xyz="0 0 0.11" rpy="0 0 0"/><axis xyz="0 0 0"/></joint>
  <joint name="hand_joint" type="fixed"><parent link="link8"/><child link="hand"/><origin xyz="0 0 0" rpy="0 0 -0.785398"/><axis xyz="0 0 0"/></joint>
  <joint name="finger_joint_left" type="fixed"><parent link="hand"/><child link="finger_left"/><origin xyz="0 0.04 0.058" rpy="0 0 0"/><axis xyz="0 0 0"/></joint>
  <joint name="finger_joint_right" type="fixed"><parent link="hand"/><child link="finger_right"/><origin xyz="0 -0.04 0.058" rpy="0 0 0"/><axis xyz="0 0 0"/><mimic joint="finger_joint_left"/></joint>
  <joint name="tcp_joint" type="fixed"><parent link="hand"/><child link="tcp"/><origin xyz="0 0 0.105" rpy="0 0 0"/><axis xyz="0 0 0"/></joint>
</robot>
