<launch>
  <!-- The whole on-board loop in an experiment run (config/scenarios/*_onboard.yaml include it
       with launch_args extra_launch): nothing that steers the robot reads ground truth.
         scans -> scan_matcher (saved hall map) -> pose, absolute velocity
         PX4Flow ptys -> px4flow_node x4 -> surface_velocity_estimator (pose from the fusion,
             velocity from the scan matcher: eq. 2b) -> /base/surface_velocity -> controller
         joint_states + /base/surface_velocity -> odometry (eq. 3) -> fusion -> path follower
       The scenario sets line_sim's publish_ground_truth_tf false (the odometry node owns
       odom -> base_footprint, the scan matcher map -> odom), px4flow_devices true, the scan
       matcher's initial_pose and the path follower's pose_topic. -->
  <include file="$(find assembly_line_nav)/launch/localization.launch">
    <arg name="surface_velocity_topic" value="/base/surface_velocity"/>
  </include>
  <include file="$(find assembly_line_nav)/launch/surface_sensing_sim.launch">
    <arg name="odom_topic" value="/localization/odom"/>
    <arg name="velocity_topic" value="/scan_matcher/velocity"/>
  </include>
</launch>
