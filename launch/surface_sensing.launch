<launch>
  <!-- Optic-flow surface sensing: the px4flow_node (launch/px4flow.launch) and the
       surface_velocity_estimator, which publishes /base/surface_velocity for the controller.
       The robot description (robot_state_publisher, for the optic frames) comes from
       launch/description.launch, started by the caller. -->
  <arg name="px4flow" default="true" doc="start the px4flow_node"/>
  <arg name="port_fl" default="/dev/ttyACM0" doc="serial device of the front-left sensor"/>
  <arg name="port_bl" default="/dev/ttyACM1" doc="serial device of the back-left sensor"/>
  <arg name="port_br" default="/dev/ttyACM2" doc="serial device of the back-right sensor"/>
  <arg name="port_fr" default="/dev/ttyACM3" doc="serial device of the front-right sensor"/>
  <arg name="odom_topic" default="/localization/odom"
       doc="robot pose (map) and absolute twist (base_frame): the on-board fusion
            (launch/localization.launch); simulation: /ground_truth/odom (surface_sensing_sim.launch)"/>
  <arg name="velocity_topic" default="/scan_matcher/velocity"
       doc="the robot's absolute twist for eq. 2b from this TwistWithCovarianceStamped and only
            the pose from odom_topic (needed with /localization/odom, whose twist is the rectified
            odometry's, computed from the estimate); empty: eq. 2b on odom_topic's twist (ground
            truth)"/>
  <arg name="base_frame" default="base_footprint" doc="frame of the output and of the twists"/>
  <arg name="output_topic" default="/base/surface_velocity"/>
  <arg name="world_file" default="$(find assembly_line_nav)/config/worlds/assembly_hall.yaml"/>
  <arg name="config" default="$(find assembly_line_nav)/config/surface_velocity_estimator.yaml"/>
  <arg name="optic_calibration" default="" doc="the px4flow_node's calibration file ('' = none)"/>
  <arg name="output" default="log"/>

  <include file="$(find assembly_line_nav)/launch/px4flow.launch" if="$(arg px4flow)">
    <arg name="port_fl" value="$(arg port_fl)"/>
    <arg name="port_bl" value="$(arg port_bl)"/>
    <arg name="port_br" value="$(arg port_br)"/>
    <arg name="port_fr" value="$(arg port_fr)"/>
    <arg name="output" value="$(arg output)"/>
    <arg name="calibration_file" value="$(arg optic_calibration)"/>
  </include>

  <node pkg="assembly_line_nav" type="surface_velocity_estimator"
        name="surface_velocity_estimator" output="$(arg output)" clear_params="true">
    <rosparam command="load" file="$(arg config)"/>
    <param name="world_file" value="$(arg world_file)"/>
    <param name="odom_topic" value="$(arg odom_topic)"/>
    <param name="velocity_topic" value="$(arg velocity_topic)"/>
    <param name="base_frame" value="$(arg base_frame)"/>
    <remap from="surface_velocity" to="$(arg output_topic)"/>
  </node>
</launch>
