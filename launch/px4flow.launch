<launch>
  <!-- Four downward PX4Flow sensors, optic_fl, optic_bl, optic_br, optic_fr, all read by one
       px4flow_node (/px4flow, one read thread per sensor; ~sensors): publishes
       /optic_xx/twist (frame optic_xx) and /optic_xx/opt_flow, and one /diagnostics status
       per sensor ("px4flow: PX4Flow optic_xx"). One process instead of four saves three
       processes' ROS overhead on the robot's two cores (README, "The whole on-board loop").
       Each sensor takes its height above the floor from robot_description
       (launch/description.launch, started by the caller; ~optic_xx/mount_height_m overrides
       it). All PX4Flows report the same USB serial number: name them by /dev/serial/by-path. -->
  <arg name="port_fl" default="/dev/ttyACM0" doc="serial device of the front-left sensor"/>
  <arg name="port_bl" default="/dev/ttyACM1" doc="serial device of the back-left sensor"/>
  <arg name="port_br" default="/dev/ttyACM2" doc="serial device of the back-right sensor"/>
  <arg name="port_fr" default="/dev/ttyACM3" doc="serial device of the front-right sensor"/>
  <arg name="config" default="$(find assembly_line_nav)/config/px4flow.yaml"
       doc="the parameters the four sensors share"/>
  <arg name="calibration_file" default=""
       doc="the optic calibration the node applies ('' = none; make calibrate writes config/optic_calibration.yaml)"/>
  <arg name="output" default="log"/>

  <node pkg="assembly_line_nav" type="px4flow_node" name="px4flow" output="$(arg output)"
        clear_params="true">
    <rosparam command="load" file="$(arg config)"/>
    <rosparam param="sensors">[optic_fl, optic_bl, optic_br, optic_fr]</rosparam>
    <param name="optic_fl/port" value="$(arg port_fl)"/>
    <param name="optic_bl/port" value="$(arg port_bl)"/>
    <param name="optic_br/port" value="$(arg port_br)"/>
    <param name="optic_fr/port" value="$(arg port_fr)"/>
    <param name="calibration_file" value="$(arg calibration_file)"/>
  </node>
</launch>
