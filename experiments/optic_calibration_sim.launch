<launch>
  <!-- The optic_calibration_drive experiment's sensing (config/scenarios/optic_calibration_drive.yaml
       includes it with launch_args extra_launch): the px4flow_node on line_sim's simulated
       PX4Flow ptys, uncalibrated, and the optic_calibration node (launch/optic_calibration.launch)
       against the ground truth, recording record_s (less than the scenario's duration_s, so that
       it writes before the run ends). device_dir must equal the scenario's line_sim/device_dir. -->
  <arg name="device_dir" default="/tmp/assembly_line_nav_devices_optic_calibration"/>
  <arg name="record_s" default="52.0" doc="s: the drive ends at about 50 s; the fit takes seconds of wall (real) time"/>
  <arg name="output"
       default="$(find assembly_line_nav)/results/optic_calibration_drive/optic_calibration.yaml"/>
  <include file="$(find assembly_line_nav)/launch/px4flow.launch">
    <arg name="port_fl" value="$(arg device_dir)/optic_fl"/>
    <arg name="port_bl" value="$(arg device_dir)/optic_bl"/>
    <arg name="port_br" value="$(arg device_dir)/optic_br"/>
    <arg name="port_fr" value="$(arg device_dir)/optic_fr"/>
  </include>
  <include file="$(find assembly_line_nav)/launch/optic_calibration.launch">
    <arg name="output" value="$(arg output)"/>
    <arg name="applied" value=""/>   <!-- the px4flow_node above runs uncalibrated -->
    <arg name="reference_topic" value="/ground_truth/odom"/>
    <arg name="reference_type" value="odometry"/>
    <arg name="record_s" value="$(arg record_s)"/>
  </include>
</launch>
