<launch>
  <!-- The scan matcher alone on sim time, for bench/bench_scan_matcher_node.py, which plays the
       recorded run (config/scenarios/matcher_loop.yaml) into it with rosbag play and the clock.
       The node as launch/localization.launch starts it (its config, map, world and remaps);
       the robot description as launch/description.launch loads it (the bag carries the tf of
       robot_state_publisher, so none runs here). -->
  <arg name="mode" default="localization" doc="localization (saved map) or mapping"/>
  <arg name="map_file" default="$(find assembly_line_nav)/maps/assembly_hall.yaml"/>
  <arg name="world_file" default="$(find assembly_line_nav)/config/worlds/assembly_hall.yaml"/>
  <arg name="initial_pose" doc="[x m, y m, yaw rad] in map: the scenario's start pose"/>
  <arg name="save_map_path" default="/tmp/bench_scan_matcher_node/map.yaml"/>
  <arg name="use_sim_time" default="true" doc="false: the bag's stamps on the wall clock (no /clock)"/>
  <arg name="odom_topic" default="/odom" doc="odom -> base_footprint from this Odometry topic; empty: from /tf"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>
  <param name="robot_description" textfile="$(find assembly_line_nav)/urdf/rob_work3.urdf"/>

  <node pkg="assembly_line_nav" type="scan_matcher" name="scan_matcher" output="screen"
        clear_params="true">
    <rosparam command="load" file="$(find assembly_line_nav)/config/scan_matcher.yaml"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="map_file" value="$(arg map_file)"/>
    <param name="world_file" value="$(arg world_file)"/>
    <param name="save_map_path" value="$(arg save_map_path)"/>
    <param name="odom_topic" value="$(arg odom_topic)"/>
    <rosparam param="initial_pose" subst_value="true">$(arg initial_pose)</rosparam>
    <remap from="scan_front" to="/base_laser_front/scan"/>
    <remap from="scan_rear" to="/base_laser_rear/scan"/>
    <remap from="initialpose" to="/initialpose"/>
  </node>
</launch>
