<launch>
  <!-- The car goal experiment (config/scenarios/car_goal.yaml includes it with launch_args
       extra_launch): the car tracker on both S300s (tf from line_sim's ground truth and the
       robot description) and the recorder of the cars' truth and tracks. The path follower's
       car goal comes from the scenario. -->
  <include file="$(find assembly_line_nav)/launch/car_tracker.launch"/>
  <node pkg="assembly_line_nav" type="car_goal_recorder" name="car_goal_recorder"
        output="screen"/>
</launch>
