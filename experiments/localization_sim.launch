<launch>
  <!-- Localization in an experiment run (config/scenarios/localization*.yaml include it with
       launch_args extra_launch): scan matcher on the saved hall map, odometry (eq. 3) on the
       ideal surface velocity, the fusion, and the recorder of their outputs. The scenario sets
       line_sim's publish_ground_truth_tf false (the odometry node owns odom -> base_footprint,
       the scan matcher map -> odom) and the scan matcher's initial_pose. -->
  <include file="$(find assembly_line_nav)/launch/localization.launch">
    <arg name="surface_velocity_topic" value="/ground_truth/surface_velocity"/>
  </include>
  <node pkg="assembly_line_nav" type="localization_recorder" name="localization_recorder"
        output="screen"/>
</launch>
