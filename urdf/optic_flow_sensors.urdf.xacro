<?xml version="1.0"?>
<!--
  The four downward PX4Flow optic-flow sensors of assembly_line_nav, as a macro a robot's
  description can include (numbers: config/optic_mounts.yaml, their one source):

    <xacro:include filename="$(find assembly_line_nav)/urdf/optic_flow_sensors.urdf.xacro"/>
    <xacro:optic_flow_sensors parent="base_link"/>

  Links optic_fl, optic_bl, optic_br, optic_fr (x forward, y right, z down), each on a fixed
  joint <name>_joint to `parent` (default: the yaml's `parent`, base_link).
-->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <!-- relative to this file: ../config is next to ../urdf in the source and the install space -->
  <xacro:property name="optic_mounts" value="${xacro.load_yaml('../config/optic_mounts.yaml')}"
                  lazy_eval="false"/>

  <material name="optic_blue"><color rgba="0.15 0.35 0.95 1.0"/></material>

  <xacro:macro name="optic_flow_sensor" params="name parent mount">
    <joint name="${name}_joint" type="fixed">
      <parent link="${parent}"/>
      <child link="${name}"/>
      <origin xyz="${' '.join(str(v) for v in mount['xyz'])}"
              rpy="${' '.join(str(radians(v)) for v in mount['rpy_deg'])}"/>
    </joint>
    <link name="${name}">
      <visual>
        <origin xyz="0 0 0" rpy="0 0 0"/>
        <geometry><box size="0.045 0.035 0.02"/></geometry>
        <material name="optic_blue"/>
      </visual>
    </link>
  </xacro:macro>

  <xacro:macro name="optic_flow_sensors" params="parent:=${optic_mounts['parent']}">
    <xacro:optic_flow_sensor name="optic_fl" parent="${parent}" mount="${optic_mounts['mounts']['optic_fl']}"/>
    <xacro:optic_flow_sensor name="optic_bl" parent="${parent}" mount="${optic_mounts['mounts']['optic_bl']}"/>
    <xacro:optic_flow_sensor name="optic_br" parent="${parent}" mount="${optic_mounts['mounts']['optic_br']}"/>
    <xacro:optic_flow_sensor name="optic_fr" parent="${parent}" mount="${optic_mounts['mounts']['optic_fr']}"/>
  </xacro:macro>
</robot>
