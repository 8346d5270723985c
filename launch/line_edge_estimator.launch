<launch>
  <!-- Online estimation of the belt's edges (issue 12): line_edge_estimator from the four
       px4flow_node's twists, the fused pose and the scan matcher's velocity; publishes
       /line_edges (assembly_line_nav/LineEdges) and rviz markers. The robot description
       (optic frames) comes from the caller (launch/description.launch or the robot's). Set
       surface_velocity_estimator's and localization_fusion's ~line_edges_topic to /line_edges to
       use the estimate. -->
  <arg name="world_file" default="$(find assembly_line_nav)/config/worlds/assembly_hall.yaml"
       doc="the map's line: the prior of the edges"/>
  <arg name="odom_topic" default="/localization/odom"/>
  <arg name="velocity_topic" default="/scan_matcher/velocity"
       doc="robot twist for eq. 2b; empty: odom_topic's twist"/>
  <arg name="config" default="$(find assembly_line_nav)/config/line_edge_estimator.yaml"/>
  <arg name="output" default="log"/>
  <node pkg="assembly_line_nav" type="line_edge_estimator" name="line_edge_estimator"
        output="$(arg output)" clear_params="true">
    <rosparam command="load" file="$(arg config)"/>
    <param name="world_file" value="$(arg world_file)"/>
    <param name="odom_topic" value="$(arg odom_topic)"/>
    <param name="velocity_topic" value="$(arg velocity_topic)"/>
    <remap from="line_edges" to="/line_edges"/>
  </node>
</launch>
