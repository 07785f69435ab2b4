<?xml version="1.0"?>
<!-- A rail-mounted SCARA, P-R-R: a carriage on a horizontal rail (x), a shoulder and an elbow
     about vertical axes, a tool frame at the forearm's end. Link lengths 0.35 m and 0.30 m; the
     joints' <dynamics> give their friction (plant.model_friction = true reads it). -->
<robot name="scara_rail">
  <link name="base"/>

  <joint name="rail" type="prismatic">
    <parent link="base"/>
    <child link="carriage"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.6" upper="0.6" effort="150" velocity="1.0"/>
    <dynamics damping="4.0" friction="3.0"/>
  </joint>
  <link name="carriage">
    <inertial>
      <origin xyz="0 0 0.05"/>
      <mass value="6.0"/>
      <inertia ixx="0.03" iyy="0.03" izz="0.04" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="shoulder" type="revolute">
    <parent link="carriage"/>
    <child link="upper_arm"/>
    <origin xyz="0 0 0.2" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="40" velocity="3.0"/>
    <dynamics damping="0.6" friction="0.8"/>
  </joint>
  <link name="upper_arm">
    <inertial>
      <origin xyz="0.175 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="0.002" iyy="0.026" izz="0.026" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/>
    <child link="forearm"/>
    <origin xyz="0.35 0 0" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.6" upper="2.6" effort="20" velocity="4.0"/>
    <dynamics damping="0.3" friction="0.4"/>
  </joint>
  <link name="forearm">
    <inertial>
      <origin xyz="0.15 0 0"/>
      <mass value="1.5"/>
      <inertia ixx="0.001" iyy="0.012" izz="0.012" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="tool_mount" type="fixed">
    <parent link="forearm"/>
    <child link="tool"/>
    <origin xyz="0.30 0 0" rpy="0 0 0"/>
  </joint>
  <link name="tool">
    <inertial>
      <origin xyz="0 0 0"/>
      <mass value="0.2"/>
      <inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
</robot>
