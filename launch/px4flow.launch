<launch>
  <!-- Four downward PX4Flow sensors, one px4flow_node each, in namespaces optic_fl, optic_bl,
       optic_br, optic_fr: publishes /optic_xx/twist (frame optic_xx) and /optic_xx/opt_flow.
       Each takes its height above the floor from robot_description (launch/description.launch,
       started by the caller; ~mount_height_m overrides it).
       All PX4Flows report the same USB serial number: name them by /dev/serial/by-path. -->
  <arg name="port_fl" default="/dev/ttyACM0" doc="serial device of the front-left sensor"/>
  <arg name="port_bl" default="/dev/ttyACM1" doc="serial device of the back-left sensor"/>
  <arg name="port_br" default="/dev/ttyACM2" doc="serial device of the back-right sensor"/>
  <arg name="port_fr" default="/dev/ttyACM3" doc="serial device of the front-right sensor"/>
  <arg name="config" default="$(find assembly_line_nav)/config/px4flow.yaml"/>
  <arg name="calibration_file" default=""
       doc="the optic calibration each node applies ('' = none; make calibrate writes config/optic_calibration.yaml)"/>
  <arg name="output" default="log"/>

  <group ns="optic_fl">
    <node pkg="assembly_line_nav" type="px4flow_node" name="px4flow" output="$(arg output)"
          clear_params="true">
      <rosparam command="load" file="$(arg config)"/>
      <param name="port" value="$(arg port_fl)"/>
      <param name="frame_id" value="optic_fl"/>
      <param name="calibration_file" value="$(arg calibration_file)"/>
    </node>
  </group>
  <group ns="optic_bl">
    <node pkg="assembly_line_nav" type="px4flow_node" name="px4flow" output="$(arg output)"
          clear_params="true">
      <rosparam command="load" file="$(arg config)"/>
      <param name="port" value="$(arg port_bl)"/>
      <param name="frame_id" value="optic_bl"/>
      <param name="calibration_file" value="$(arg calibration_file)"/>
    </node>
  </group>
  <group ns="optic_br">
    <node pkg="assembly_line_nav" type="px4flow_node" name="px4flow" output="$(arg output)"
          clear_params="true">
      <rosparam command="load" file="$(arg config)"/>
      <param name="port" value="$(arg port_br)"/>
      <param name="frame_id" value="optic_br"/>
      <param name="calibration_file" value="$(arg calibration_file)"/>
    </node>
  </group>
  <group ns="optic_fr">
    <node pkg="assembly_line_nav" type="px4flow_node" name="px4flow" output="$(arg output)"
          clear_params="true">
      <rosparam command="load" file="$(arg config)"/>
      <param name="port" value="$(arg port_fr)"/>
      <param name="frame_id" value="optic_fr"/>
      <param name="calibration_file" value="$(arg calibration_file)"/>
    </node>
  </group>
</launch>
