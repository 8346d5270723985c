<launch>
  <!-- The car tracker: the cars riding the line from both S300s (points over the line, fitted
       as rectangles, tracked). Needs tf map -> odom -> base_footprint and the laser mounts
       (robot_description). Publishes /cars (assembly_line_nav/Cars) and /cars/markers. -->
  <arg name="world_file" default="$(find assembly_line_nav)/config/worlds/assembly_hall.yaml"
       doc="hall description: the line's polygon"/>
  <arg name="line_velocity_topic" default="/surface_velocity_estimator/line_velocity"
       doc="the belt's velocity (a car rides it); '' = not used"/>
  <arg name="line_velocity_type" default="twist_with_covariance" doc="or twist_stamped"/>
  <node pkg="assembly_line_nav" type="car_tracker" name="car_tracker" output="screen"
        clear_params="true">
    <rosparam command="load" file="$(find assembly_line_nav)/config/car_tracker.yaml"/>
    <param name="world_file" value="$(arg world_file)"/>
    <param name="line_velocity_topic" value="$(arg line_velocity_topic)"/>
    <param name="line_velocity_type" value="$(arg line_velocity_type)"/>
    <remap from="scan_front" to="/base_laser_front/scan"/>
    <remap from="scan_rear" to="/base_laser_rear/scan"/>
    <remap from="cars" to="/cars"/>
    <remap from="cars/markers" to="/cars/markers"/>
  </node>
</launch>
