<launch>
  <!-- Optic-flow sensing in simulation: surface_sensing.launch with the px4flow_node reading
       line_sim's SimulatedPX4Flow ptys (line_sim ~px4flow_devices: true). Scenarios include it
       with launch_args extra_launch (see config/scenarios/*_sensed.yaml). The pose and eq. 2b's
       velocity default to ground truth (/ground_truth/odom, no separate velocity); the
       on-board loop (experiments/onboard_sim.launch) passes /localization/odom and
       /scan_matcher/velocity. -->
  <arg name="device_dir" default="/tmp/assembly_line_nav_devices"
       doc="line_sim's ~device_dir (its default)"/>
  <arg name="odom_topic" default="/ground_truth/odom" doc="see launch/surface_sensing.launch"/>
  <arg name="velocity_topic" default="" doc="see launch/surface_sensing.launch"/>
  <include file="$(find assembly_line_nav)/launch/surface_sensing.launch">
    <arg name="port_fl" value="$(arg device_dir)/optic_fl"/>
    <arg name="port_bl" value="$(arg device_dir)/optic_bl"/>
    <arg name="port_br" value="$(arg device_dir)/optic_br"/>
    <arg name="port_fr" value="$(arg device_dir)/optic_fr"/>
    <arg name="odom_topic" value="$(arg odom_topic)"/>
    <arg name="velocity_topic" value="$(arg velocity_topic)"/>
  </include>
</launch>
