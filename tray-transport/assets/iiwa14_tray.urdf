<?xml version="1.0"?>
<!--
  KUKA LBR iiwa 14 R820 carrying a tray through a 6-axis force/torque sensor: the project's own model.

  Written by hand for tray-transport from the public facts collected in shared/reference/iiwa14-r820.md:
  - joint origins, axes and link inertial parameters (mass, COM, principal inertia about the COM):
    Drake's iiwa14_no_collision.urdf (drake/manipulation/models/iiwa_description);
  - position, velocity and torque limits: KUKA's LBR iiwa 14 R820 data sheet as quoted in IFL-CAMP
    iiwa_stack (iiwa_description) and Drake; velocities converted from deg/s to rad/s;
  - joint viscous damping 0.5 N m s/rad: Drake's iiwa14 model;
  - flange 0.045 m beyond link_7, and the 0.2 x 0.2 x 0.016 m tray of 1 kg behind a 6-axis F/T sensor:
    the public simulation of the authors' earlier controller (Selvaggio et al.).
  The sensor's thickness (0.035 m) is our choice of a typical 6-axis F/T sensor; its mass is neglected
  (the sensor's own mass is carried by link_7 in a real set-up and is not what it measures).

  Frames after link_7 (all fixed):
    flange       mounting face of the robot flange, 0.045 m along link_7's z;
    ft_sensor    measuring frame of the F/T sensor at its tool-side face, 0.035 m above the flange, same axes;
                 the wrench the tray exerts on the sensor is referred to this frame;
    tray         the tray's bottom face centre (rests on the sensor), same axes; the tray's COM is 0.008 m up;
    tray_surface centre of the tray's top face, z along the tray normal (up when the tray is level).
-->
<robot name="iiwa14_tray">
  <link name="base"/>
  <joint name="base_joint" type="fixed">
    <parent link="base"/>
    <child link="link_0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <link name="link_0">
    <inertial>
      <origin xyz="-0.1 0 0.07" rpy="0 0 0"/>
      <mass value="5.0"/>
      <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.06" iyz="0" izz="0.03"/>
    </inertial>
  </link>
  <joint name="joint_1" type="revolute">
    <parent link="link_0"/>
    <child link="link_1"/>
    <origin xyz="0 0 0.1575" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.4835" effort="320"/>
    <dynamics damping="0.5"/>
  </joint>
  <link name="link_1">
    <inertial>
      <origin xyz="0 -0.03 0.12" rpy="0 0 0"/>
      <mass value="5.76"/>
      <inertia ixx="0.033" ixy="0" ixz="0" iyy="0.0333" iyz="0" izz="0.0123"/>
    </inertial>
  </link>
  <joint name="joint_2" type="revolute">
    <parent link="link_1"/>
    <child link="link_2"/>
    <origin xyz="0 0 0.2025" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.4835" effort="320"/>
    <dynamics damping="0.5"/>
  </joint>
  <link name="link_2">
    <inertial>
      <origin xyz="0.0003 0.059 0.042" rpy="0 0 0"/>
      <mass value="6.35"/>
      <inertia ixx="0.0305" ixy="0" ixz="0" iyy="0.0304" iyz="0" izz="0.011"/>
    </inertial>
  </link>
  <joint name="joint_3" type="revolute">
    <parent link="link_2"/>
    <child link="link_3"/>
    <origin xyz="0 0.2045 0" rpy="1.5707963267948966 0 3.141592653589793"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="1.7453" effort="176"/>
    <dynamics damping="0.5"/>
  </joint>
  <link name="link_3">
    <inertial>
      <origin xyz="0 0.03 0.13" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.025" ixy="0" ixz="0" iyy="0.0238" iyz="0" izz="0.0076"/>
    </inertial>
  </link>
  <joint name="joint_4" type="revolute">
    <parent link="link_3"/>
    <child link="link_4"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="1.309" effort="176"/>
    <dynamics damping="0.5"/>
  </joint>
  <link name="link_4">
    <inertial>
      <origin xyz="0 0.067 0.034" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.017" ixy="0" ixz="0" iyy="0.0164" iyz="0" izz="0.006"/>
    </inertial>
  </link>
  <joint name="joint_5" type="revolute">
    <parent link="link_4"/>
    <child link="link_5"/>
    <origin xyz="0 0.1845 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9670597283903604" upper="2.9670597283903604" velocity="2.2689" effort="110"/>
    <dynamics damping="0.5"/>
  </joint>
  <link name="link_5">
    <inertial>
      <origin xyz="0.0001 0.021 0.076" rpy="0 0 0"/>
      <mass value="3.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.0087" iyz="0" izz="0.00449"/>
    </inertial>
  </link>
  <joint name="joint_6" type="revolute">
    <parent link="link_5"/>
    <child link="link_6"/>
    <origin xyz="0 0 0.2155" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.0943951023931953" upper="2.0943951023931953" velocity="2.3562" effort="40"/>
    <dynamics damping="0.5"/>
  </joint>
  <link name="link_6">
    <inertial>
      <origin xyz="0 0.0006 0.0004" rpy="0 0 0"/>
      <mass value="1.8"/>
      <inertia ixx="0.0049" ixy="0" ixz="0" iyy="0.0047" iyz="0" izz="0.0036"/>
    </inertial>
  </link>
  <joint name="joint_7" type="revolute">
    <parent link="link_6"/>
    <child link="link_7"/>
    <origin xyz="0 0.081 0" rpy="-1.5707963267948966 3.141592653589793 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0543261909900767" upper="3.0543261909900767" velocity="2.3562" effort="40"/>
    <dynamics damping="0.5"/>
  </joint>
  <link name="link_7">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="1.2"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
    </inertial>
  </link>
  <joint name="flange_joint" type="fixed">
    <parent link="link_7"/>
    <child link="flange"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
  </joint>
  <link name="flange"/>
  <joint name="ft_sensor_joint" type="fixed">
    <parent link="flange"/>
    <child link="ft_sensor"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
  </joint>
  <link name="ft_sensor"/>
  <joint name="tray_joint" type="fixed">
    <parent link="ft_sensor"/>
    <child link="tray"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <!-- uniform 0.2 x 0.2 x 0.016 m plate of 1 kg: ixx = iyy = m (0.2^2 + 0.016^2) / 12, izz = m (0.2^2 + 0.2^2) / 12 -->
  <link name="tray">
    <inertial>
      <origin xyz="0 0 0.008" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.0033546666666666673" ixy="0" ixz="0" iyy="0.0033546666666666673" iyz="0" izz="0.006666666666666668"/>
    </inertial>
  </link>
  <joint name="tray_surface_joint" type="fixed">
    <parent link="tray"/>
    <child link="tray_surface"/>
    <origin xyz="0 0 0.016" rpy="0 0 0"/>
  </joint>
  <link name="tray_surface"/>
</robot>
