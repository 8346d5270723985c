<launch>
  <!-- The whole stack on a real Rob@Work 3 (Ubuntu 20.04 + Noetic, cob_bringup running the
       drives through cob_canopen / ros_control; see README "On a real Rob@Work 3").
         roslaunch assembly_line_nav bringup.launch map_file:=/path/hall.yaml world_file:=/path/hall_line.yaml
       The robot's sensors: two S300s (cob's drivers, /base_laser_{front,rear}/scan) and four
       PX4Flows on USB; use stable /dev/serial/by-path names (all PX4Flows share one serial number). -->
  <!-- one BLAS thread per node: numpy works on small matrices, threads only contend -->
  <env name="OPENBLAS_NUM_THREADS" value="1"/>
  <env name="OMP_NUM_THREADS" value="1"/>
  <arg name="world_file" default="$(find assembly_line_nav)/config/worlds/assembly_hall.yaml"
       doc="the hall's line map (the line polygon in map)"/>
  <arg name="map_file" default="$(find assembly_line_nav)/maps/assembly_hall.yaml"
       doc="saved occupancy map (map_server format) to localize against"/>
  <arg name="localization_mode" default="localization" doc="localization or mapping"/>
  <arg name="initial_pose" default="" doc="[x m, y m, yaw rad] of base_footprint in map at start-up
       (empty: [0, 0, 0]); later, /initialpose (rviz 2D Pose Estimate)"/>
  <arg name="compensate" default="true" doc="Algorithm 1 (false: the nominal controller)"/>
  <arg name="realtime_priority" default="0" doc="SCHED_FIFO priority 1-99 of the on-board
       loop's nodes (launch/realtime.launch; needs an rtprio limit); 0 = the normal scheduler"/>
  <arg name="optic_calibration" default="$(find assembly_line_nav)/config/optic_calibration.yaml"
       doc="each PX4Flow's scale and board yaw (make calibrate writes it; '' = none)"/>
  <arg name="port_fl" default="/dev/serial/by-path/pci-0000:00:14.0-usb-0:1:1.0"/>
  <arg name="port_bl" default="/dev/serial/by-path/pci-0000:00:14.0-usb-0:2:1.0"/>
  <arg name="port_br" default="/dev/serial/by-path/pci-0000:00:14.0-usb-0:3:1.0"/>
  <arg name="port_fr" default="/dev/serial/by-path/pci-0000:00:14.0-usb-0:4:1.0"/>
  <!-- Inside cob's raw3 bringup (issue 11; facts in config/cob/facts.yaml): -->
  <arg name="controller_ns" default="/base" doc="namespace of cob's controller manager"/>
  <arg name="cob_base" default="true" doc="launch/cob_base.launch: our controller and spawn list
       in the controller manager, the line-aware stand-still halt"/>
  <arg name="joint_states_topic" default="/base/joint_states"
       doc="the drivers' joint states (50 Hz); /joint_states is cob's 100 Hz merge"/>
  <arg name="wheel_commands_topic" default="/base/assembly_line_nav/wheel_commands"
       doc="our WheelCommands; never cob's /base/twist_controller/wheel_commands, which cob's
            halt_detector reads as cob_base_controller_utils/WheelCommands"/>
  <arg name="odom_frame" default="odom" doc="parent of base_footprint (odom_combined as cob
       names it); our odometry is its only parent, cob's odometry_controller does not run"/>
  <arg name="description" default="false" doc="our robot_state_publisher on our URDF: never
       inside cob's bringup, which runs /robot_state_publisher on the whole robot"/>
  <arg name="optic_frames" default="true" doc="with description:=false: publish the optic frames
       (config/optic_mounts.yaml) as static transforms (launch/optic_frames.launch), for a robot
       description without them (cob's raw3); false when the robot's description includes
       urdf/optic_flow_sensors.urdf.xacro. Ignored with description:=true (our URDF has them)"/>
  <arg name="footprint" default="" doc="the body planform, [[x, y], ...] m in base_footprint, as
       /footprint; empty: base_link's collision box, else the wheel joints (cob's raw3 base_link
       is a mesh)"/>

  <include file="$(find assembly_line_nav)/launch/description.launch" if="$(arg description)"/>
  <include file="$(find assembly_line_nav)/launch/optic_frames.launch"
           if="$(eval optic_frames and not description)"/>
  <rosparam param="footprint" subst_value="true" unless="$(eval footprint == '')">$(arg footprint)</rosparam>

  <include file="$(find assembly_line_nav)/launch/cob_base.launch" if="$(arg cob_base)">
    <arg name="ns" value="$(arg controller_ns)"/>
  </include>

  <group>
    <!-- the controller node keeps cob's twist input /base/twist_controller/command; its
         ~wheel_commands move to a name of our own -->
    <remap from="/base/twist_controller/wheel_commands" to="$(arg wheel_commands_topic)"/>
    <include file="$(find assembly_line_nav)/launch/controller.launch">
      <arg name="compensate" value="$(arg compensate)"/>
      <arg name="surface_velocity_topic" value="/base/surface_velocity"/>
      <arg name="joint_states_topic" value="$(arg joint_states_topic)"/>
    </include>
  </group>

  <!-- wheel commands to the joint-group velocity controller of config/hardware.yaml in the
       controller manager's namespace (loaded and spawned by cob_base.launch) -->
  <node pkg="assembly_line_nav" type="wheel_command_bridge" name="wheel_command_bridge"
        ns="base" output="screen" clear_params="true">
    <param name="joints_param" value="$(arg controller_ns)/wheel_velocity_controller/joints"/>
    <remap from="wheel_commands" to="$(arg wheel_commands_topic)"/>
    <remap from="command" to="$(arg controller_ns)/wheel_velocity_controller/command"/>
  </node>

  <include file="$(find assembly_line_nav)/launch/surface_sensing.launch">
    <arg name="port_fl" value="$(arg port_fl)"/>
    <arg name="port_bl" value="$(arg port_bl)"/>
    <arg name="port_br" value="$(arg port_br)"/>
    <arg name="port_fr" value="$(arg port_fr)"/>
    <arg name="odom_topic" value="/localization/odom"/>
    <!-- eq. 2b on the scan matcher's velocity: /localization/odom's twist is the rectified
         odometry's, computed from the estimate itself -->
    <arg name="velocity_topic" value="/scan_matcher/velocity"/>
    <arg name="world_file" value="$(arg world_file)"/>
    <arg name="optic_calibration" value="$(arg optic_calibration)"/>
  </include>

  <include file="$(find assembly_line_nav)/launch/localization.launch">
    <arg name="mode" value="$(arg localization_mode)"/>
    <arg name="map_file" value="$(arg map_file)"/>
    <arg name="world_file" value="$(arg world_file)"/>
    <arg name="joint_states_topic" value="$(arg joint_states_topic)"/>
    <arg name="initial_pose" value="$(arg initial_pose)"/>
  </include>
  <!-- the odometry frame of the odometry node (odom -> base_footprint) and of the scan matcher
       (map -> odom) -->
  <param name="/odometry/odom_frame" value="$(arg odom_frame)"/>
  <param name="/scan_matcher/odom_frame" value="$(arg odom_frame)"/>

  <include file="$(find assembly_line_nav)/launch/realtime.launch">
    <arg name="priority" value="$(arg realtime_priority)"/>
  </include>

  <node pkg="assembly_line_nav" type="rviz_markers" name="rviz_markers">
    <param name="world_file" value="$(arg world_file)"/>
    <remap from="surface_velocity" to="/base/surface_velocity"/>
  </node>
</launch>
