<launch>
  <!-- Localization on a moving floor: the scan matcher (hector-style, both S300s), the wheel
       odometry rectified by the surface velocity (eq. 3) and their fusion, published as
       /localization/odom (nav_msgs/Odometry, pose in map, twist in base_footprint).
       Needs the robot description and tf (launch/description.launch). Point the path follower
       (~pose_topic) and the surface velocity estimator (~odom_topic) at /localization/odom to
       use it instead of ground truth; the estimator then takes its eq. 2b velocity from
       /scan_matcher/velocity (~velocity_topic), see README. In simulation, set line_sim's publish_ground_truth_tf
       false when publish_odom_tf is true (one node owns odom -> base_footprint). -->
  <arg name="mode" default="localization" doc="mapping (SLAM from an empty map) or localization (saved map)"/>
  <arg name="map_file" default="$(find assembly_line_nav)/maps/assembly_hall.yaml"
       doc="map_server yaml (localization mode); made by maps/generate_hall_map.py"/>
  <arg name="world_file" default="$(find assembly_line_nav)/config/worlds/assembly_hall.yaml"
       doc="hall description: its line polygon is rejected and decides 'static floor'"/>
  <arg name="publish_odom_tf" default="true" doc="the odometry node broadcasts odom -> base_footprint"/>
  <arg name="initial_pose" default="" doc="[x m, y m, yaw rad] in map; empty: ~initial_pose as set
       elsewhere (e.g. by a scenario), else [0, 0, 0]"/>
  <arg name="surface_velocity_topic" default="/base/surface_velocity"/>
  <arg name="joint_states_topic" default="/joint_states"/>
  <arg name="fusion" default="true" doc="start localization_fusion"/>
  <arg name="scan_matcher" default="true" doc="start scan_matcher (false: poses from elsewhere)"/>

  <node pkg="assembly_line_nav" type="scan_matcher" name="scan_matcher" output="screen"
        clear_params="true" if="$(arg scan_matcher)">
    <rosparam command="load" file="$(find assembly_line_nav)/config/scan_matcher.yaml"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="map_file" value="$(arg map_file)"/>
    <param name="world_file" value="$(arg world_file)"/>
    <rosparam param="initial_pose" subst_value="true"
              if="$(eval initial_pose != '')">$(arg initial_pose)</rosparam>
    <remap from="scan_front" to="/base_laser_front/scan"/>
    <remap from="scan_rear" to="/base_laser_rear/scan"/>
    <remap from="initialpose" to="/initialpose"/>
    <!-- odom -> base_footprint from the odometry below when it owns that transform (/tf then
         need not be read: robot_state_publisher's wheels are most of it) -->
    <param name="odom_topic" value="/odom" if="$(arg publish_odom_tf)"/>
  </node>

  <node pkg="assembly_line_nav" type="odometry" name="odometry" output="screen"
        clear_params="true">
    <rosparam command="load" file="$(find assembly_line_nav)/config/odometry.yaml"/>
    <param name="publish_tf" value="$(arg publish_odom_tf)"/>
    <remap from="joint_states" to="$(arg joint_states_topic)"/>
    <remap from="surface_velocity" to="$(arg surface_velocity_topic)"/>
  </node>

  <node pkg="assembly_line_nav" type="localization_fusion" name="localization" output="screen"
        clear_params="true" if="$(arg fusion)">
    <param name="world_file" value="$(arg world_file)"/>
    <remap from="odom" to="/odom"/>
    <remap from="odom_rectified_twist" to="/odom_rectified_twist"/>
    <remap from="odom_nominal" to="/odom_nominal"/>
    <remap from="scan_pose" to="/scan_matcher/pose"/>
    <remap from="scan_velocity" to="/scan_matcher/velocity"/>
  </node>
</launch>
