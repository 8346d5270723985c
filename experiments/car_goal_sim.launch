<launch>
  <!-- The car goal experiment (config/scenarios/car_goal.yaml includes it with launch_args
       extra_launch): the car tracker on both S300s (tf from line_sim's ground truth and the
       robot description) and the recorder of the cars' truth and tracks. The path follower's
       car goal comes from the scenario. -->
  <arg name="line_velocity_topic" default="/ground_truth/line_velocity"
       doc="ideal sensing: the true belt velocity; on board the estimator's line_velocity"/>
  <arg name="line_velocity_type" default="twist_stamped"/>
  <include file="$(find assembly_line_nav)/launch/car_tracker.launch">
    <arg name="line_velocity_topic" value="$(arg line_velocity_topic)"/>
    <arg name="line_velocity_type" value="$(arg line_velocity_type)"/>
  </include>
  <node pkg="assembly_line_nav" type="car_goal_recorder" name="car_goal_recorder"
        output="screen"/>
</launch>
