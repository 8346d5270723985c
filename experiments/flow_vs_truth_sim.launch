<launch>
  <!-- The flow_vs_truth experiment's sensing (config/scenarios/flow_vs_truth.yaml includes it
       with launch_args extra_launch): the px4flow_node and the surface_velocity_estimator
       on line_sim's simulated PX4Flow ptys (launch/surface_sensing_sim.launch), and the
       ground_truth_encoder on the simulated treadmill encoder (line_sim ~encoder_device).
       device_dir must equal the scenario's line_sim/device_dir: a directory of its own, so that
       this experiment's ptys never meet those of another sensed scenario running at the same
       time. -->
  <arg name="device_dir" default="/tmp/assembly_line_nav_devices_flow_vs_truth"/>
  <include file="$(find assembly_line_nav)/launch/surface_sensing_sim.launch">
    <arg name="device_dir" value="$(arg device_dir)"/>
  </include>
  <include file="$(find assembly_line_nav)/launch/ground_truth_encoder.launch">
    <arg name="port" value="$(arg device_dir)/surface_encoder"/>
  </include>
</launch>
