<launch>
  <!-- The sensing of the optic_calibration suite's flow_vs_truth parts
       (config/scenarios/optic_calibration_reference.yaml; optic_calibration_check_sim.launch
       with a calibration): the px4flow_node on line_sim's simulated PX4Flow ptys loading
       `calibration` ('' = none) and the surface_velocity_estimator on ground truth
       (launch/surface_sensing.launch). device_dir must equal the scenarios'
       line_sim/device_dir. -->
  <arg name="device_dir" default="/tmp/assembly_line_nav_devices_optic_calibration_flow"/>
  <arg name="calibration" default="" doc="the px4flow_node's ~calibration_file"/>
  <include file="$(find assembly_line_nav)/launch/px4flow.launch">
    <arg name="port_fl" value="$(arg device_dir)/optic_fl"/>
    <arg name="port_bl" value="$(arg device_dir)/optic_bl"/>
    <arg name="port_br" value="$(arg device_dir)/optic_br"/>
    <arg name="port_fr" value="$(arg device_dir)/optic_fr"/>
    <arg name="calibration_file" value="$(arg calibration)"/>
  </include>
  <include file="$(find assembly_line_nav)/launch/surface_sensing.launch">
    <arg name="px4flow" value="false"/>
    <arg name="odom_topic" value="/ground_truth/odom"/>
    <arg name="velocity_topic" value=""/>
  </include>
</launch>
