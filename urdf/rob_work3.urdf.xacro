<?xml version="1.0"?>
<!--
  Rob@Work 3 (long base) with four downward PX4Flow optic-flow sensors.

  This file is the single source of the robot's geometry: the controller, the odometry, the
  surface velocity estimator and the MuJoCo simulator all read the generated URDF
  (rob_work3.urdf, made by `make urdf`; a unit test fails if it is stale).

  Frames (REP 103 / REP 105): base_footprint on the floor under the robot centre, x forward,
  y left, z up; base_link identical. Steering angle psi is measured from base +x, CCW.
-->
<robot name="rob_work3" xmlns:xacro="http://www.ros.org/wiki/xacro">

  <!-- ===== geometry (metres, kilograms) ===== -->
  <xacro:property name="body_length" value="1.03"/>
  <xacro:property name="body_width" value="0.57"/>
  <xacro:property name="body_height" value="0.40"/>
  <xacro:property name="body_clearance" value="0.08"/>
  <xacro:property name="body_mass" value="108.0"/>
  <!-- steering joint height equals the wheel radius (cob convention) -->
  <xacro:property name="wheel_radius" value="0.080"/>
  <xacro:property name="wheel_width" value="0.05"/>
  <xacro:property name="wheel_mass" value="2.0"/>
  <xacro:property name="housing_mass" value="1.0"/>
  <!-- joint limits of the steering modules (rad/s, N m); see config/undercarriage_controller.yaml -->
  <xacro:property name="steer_rate_limit" value="12.0"/>
  <xacro:property name="steer_torque_limit" value="30.0"/>
  <xacro:property name="drive_rate_limit" value="17.5"/>
  <xacro:property name="drive_torque_limit" value="40.0"/>
  <xacro:property name="laser_height" value="0.178"/>

  <material name="body_blue"><color rgba="0.25 0.42 0.68 1.0"/></material>
  <material name="wheel_black"><color rgba="0.08 0.08 0.08 1.0"/></material>
  <material name="housing_orange"><color rgba="0.95 0.55 0.10 1.0"/></material>
  <material name="laser_yellow"><color rgba="0.95 0.85 0.10 1.0"/></material>

  <link name="base_footprint"/>

  <joint name="base_footprint_joint" type="fixed">
    <parent link="base_footprint"/>
    <child link="base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>

  <link name="base_link">
    <visual>
      <origin xyz="0 0 ${body_clearance + (body_height - body_clearance) / 2}" rpy="0 0 0"/>
      <geometry><box size="${body_length} ${body_width} ${body_height - body_clearance}"/></geometry>
      <material name="body_blue"/>
    </visual>
    <collision>
      <origin xyz="0 0 ${body_clearance + (body_height - body_clearance) / 2}" rpy="0 0 0"/>
      <geometry><box size="${body_length} ${body_width} ${body_height - body_clearance}"/></geometry>
    </collision>
    <inertial>
      <origin xyz="0 0 ${body_clearance + (body_height - body_clearance) / 2}" rpy="0 0 0"/>
      <mass value="${body_mass}"/>
      <inertia ixx="${body_mass * (body_width**2 + (body_height - body_clearance)**2) / 12}" ixy="0" ixz="0"
               iyy="${body_mass * (body_length**2 + (body_height - body_clearance)**2) / 12}" iyz="0"
               izz="${body_mass * (body_length**2 + body_width**2) / 12}"/>
    </inertial>
  </link>

  <!-- one steering module: a continuous steering joint (z) carrying a continuous drive joint (y) -->
  <xacro:macro name="steering_module" params="name x y">
    <joint name="${name}_caster_rotation_joint" type="continuous">
      <parent link="base_link"/>
      <child link="${name}_caster_rotation_link"/>
      <origin xyz="${x} ${y} ${wheel_radius}" rpy="0 0 0"/>
      <axis xyz="0 0 1"/>
      <limit effort="${steer_torque_limit}" velocity="${steer_rate_limit}"/>
    </joint>
    <link name="${name}_caster_rotation_link">
      <visual>
        <origin xyz="0 0 0.06" rpy="0 0 0"/>
        <geometry><box size="0.08 0.08 0.06"/></geometry>
        <material name="housing_orange"/>
      </visual>
      <inertial>
        <origin xyz="0 0 0.06" rpy="0 0 0"/>
        <mass value="${housing_mass}"/>
        <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/>
      </inertial>
    </link>
    <joint name="${name}_caster_r_wheel_joint" type="continuous">
      <parent link="${name}_caster_rotation_link"/>
      <child link="${name}_caster_r_wheel_link"/>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <axis xyz="0 1 0"/>
      <limit effort="${drive_torque_limit}" velocity="${drive_rate_limit}"/>
    </joint>
    <link name="${name}_caster_r_wheel_link">
      <visual>
        <origin xyz="0 0 0" rpy="${pi / 2} 0 0"/>
        <geometry><cylinder radius="${wheel_radius}" length="${wheel_width}"/></geometry>
        <material name="wheel_black"/>
      </visual>
      <collision>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <geometry><sphere radius="${wheel_radius}"/></geometry>
      </collision>
      <inertial>
        <mass value="${wheel_mass}"/>
        <inertia ixx="${wheel_mass * (3 * wheel_radius**2 + wheel_width**2) / 12}" ixy="0" ixz="0"
                 iyy="${wheel_mass * wheel_radius**2 / 2}" iyz="0"
                 izz="${wheel_mass * (3 * wheel_radius**2 + wheel_width**2) / 12}"/>
      </inertial>
    </link>
  </xacro:macro>

  <!-- cyclic order fl, bl, br, fr (counter-clockwise), as the cob odometry expects -->
  <xacro:steering_module name="fl" x="0.368" y="0.184"/>
  <xacro:steering_module name="bl" x="-0.368" y="0.134"/>
  <xacro:steering_module name="br" x="-0.368" y="-0.184"/>
  <xacro:steering_module name="fr" x="0.368" y="-0.134"/>

  <!-- SICK S300 scanners on opposite corners, mounted upside down (roll pi) -->
  <xacro:macro name="s300" params="name x y yaw">
    <joint name="${name}_joint" type="fixed">
      <parent link="base_link"/>
      <child link="${name}_link"/>
      <origin xyz="${x} ${y} ${laser_height}" rpy="${pi} 0 ${yaw}"/>
    </joint>
    <link name="${name}_link">
      <visual>
        <origin xyz="0 0 0.03" rpy="0 0 0"/>
        <geometry><cylinder radius="0.05" length="0.12"/></geometry>
        <material name="laser_yellow"/>
      </visual>
    </link>
  </xacro:macro>
  <xacro:s300 name="base_laser_front" x="0.465" y="-0.232" yaw="${-pi / 4}"/>
  <xacro:s300 name="base_laser_rear" x="-0.465" y="0.232" yaw="${-5 * pi / 4}"/>

  <!-- PX4Flow optic-flow sensors, looking down: x forward, y right, z down (roll pi), at the
       corners of the planform, the lens 184 mm above the floor: config/optic_mounts.yaml -->
  <xacro:include filename="optic_flow_sensors.urdf.xacro"/>
  <xacro:optic_flow_sensors parent="base_link"/>
</robot>
