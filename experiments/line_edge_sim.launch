<launch>
  <!-- The on-board loop of experiments/onboard_sim.launch with a wrong map of the line
       (config/scenarios/line_edge.yaml includes it with launch_args extra_launch): line_sim
       simulates the true hall (its ~world), every node of the stack gets world_file, the copy
       whose line is 5 cm off, and line_edge_estimator learns the edges from the optic flow;
       line_edge_recorder logs /line_edges, localization_recorder the poses. The
       scenario's surface_velocity_estimator: section sets line_edges_topic: /line_edges for the
       estimator to take its line from the estimate (left out: the wrong map, a baseline). -->
  <arg name="world_file" default="$(find assembly_line_nav)/config/worlds/assembly_hall_line_off.yaml"
       doc="the stack's (wrong) copy of the hall"/>
  <arg name="device_dir" default="/tmp/assembly_line_nav_devices_line_edge"
       doc="line_sim's ~device_dir (config/scenarios/line_edge*.yaml set the same)"/>
  <include file="$(find assembly_line_nav)/launch/localization.launch">
    <arg name="surface_velocity_topic" value="/base/surface_velocity"/>
    <arg name="world_file" value="$(arg world_file)"/>
  </include>
  <include file="$(find assembly_line_nav)/launch/surface_sensing.launch">
    <arg name="port_fl" value="$(arg device_dir)/optic_fl"/>
    <arg name="port_bl" value="$(arg device_dir)/optic_bl"/>
    <arg name="port_br" value="$(arg device_dir)/optic_br"/>
    <arg name="port_fr" value="$(arg device_dir)/optic_fr"/>
    <arg name="odom_topic" value="/localization/odom"/>
    <arg name="velocity_topic" value="/scan_matcher/velocity"/>
    <arg name="world_file" value="$(arg world_file)"/>
  </include>
  <include file="$(find assembly_line_nav)/launch/line_edge_estimator.launch">
    <arg name="world_file" value="$(arg world_file)"/>
    <arg name="output" value="screen"/>
  </include>
  <node pkg="assembly_line_nav" type="line_edge_recorder" name="line_edge_recorder"
        output="screen"/>
  <!-- the localization's outputs beside it, to tell the pose's error from the edges' -->
  <node pkg="assembly_line_nav" type="localization_recorder" name="localization_recorder"
        output="screen"/>
</launch>
