<?xml version="1.0"?>
<!-- The box of HPP's benchmark pr2-manipulation-two-hand (hpp_tutorial's box before 9.0:
     3 x 5 x 5 cm, 0.6 kg). hpp_tutorial 9.0.2 ships another box (5 cm cube, one handle);
     taskc's spec and the HPP port (benchmarks/hpp_peer/hpp_pr2.py) both load this one. -->
<robot name="box">
  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.6"/>
      <inertia ixx="0.00025" ixy="0" ixz="0" iyy="0.000170" iyz="0" izz="0.000170"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.05 0.05"/></geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry><box size="0.03 0.05 0.05"/></geometry>
    </collision>
  </link>
</robot>
