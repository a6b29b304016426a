<?xml version="1.0"?>
<!-- A two-link arm whose hand names a mesh that does not exist (spec corpus: missing_urdf_mesh). -->
<robot name="two_link">
  <link name="base">
    <collision><geometry><cylinder radius="0.05" length="0.1"/></geometry></collision>
  </link>
  <link name="hand">
    <visual><geometry><mesh filename="meshes/hand.stl"/></geometry></visual>
    <collision><geometry><box size="0.05 0.05 0.05"/></geometry></collision>
  </link>
  <joint name="joint1" type="revolute">
    <parent link="base"/>
    <child link="hand"/>
    <origin xyz="0 0 0.3"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="10" velocity="2.0"/>
  </joint>
</robot>
