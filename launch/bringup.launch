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
  <arg name="compensate" default="true" doc="Algorithm 1 (false: the nominal controller)"/>
  <arg name="port_fl" default="/dev/serial/by-path/pci-0000:00:14.0-usb-0:1:1.0"/>
  <arg name="port_bl" default="/dev/serial/by-path/pci-0000:00:14.0-usb-0:2:1.0"/>
  <arg name="port_br" default="/dev/serial/by-path/pci-0000:00:14.0-usb-0:3:1.0"/>
  <arg name="port_fr" default="/dev/serial/by-path/pci-0000:00:14.0-usb-0:4:1.0"/>
  <arg name="driver_ns" default="/base/driver" doc="namespace of cob's ros_control driver"/>
  <arg name="description" default="true" doc="start robot_state_publisher on this URDF (false if cob_bringup publishes one with the optic frames)"/>

  <include file="$(find assembly_line_nav)/launch/description.launch" if="$(arg description)"/>

  <include file="$(find assembly_line_nav)/launch/controller.launch">
    <arg name="compensate" value="$(arg compensate)"/>
    <arg name="surface_velocity_topic" value="/base/surface_velocity"/>
  </include>

  <!-- wheel commands to the joint-group velocity controller of config/hardware.yaml, whose
       definition is loaded into the driver's namespace (spawn it there with cob's
       controller_manager instead of cob's twist_controller) -->
  <rosparam command="load" file="$(find assembly_line_nav)/config/hardware.yaml"
            ns="$(arg driver_ns)"/>
  <node pkg="assembly_line_nav" type="wheel_command_bridge" name="wheel_command_bridge"
        ns="base" output="screen" clear_params="true">
    <param name="joints_param" value="$(arg driver_ns)/wheel_velocity_controller/joints"/>
    <remap from="wheel_commands" to="/base/twist_controller/wheel_commands"/>
    <remap from="command" to="$(arg driver_ns)/wheel_velocity_controller/command"/>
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
  </include>

  <include file="$(find assembly_line_nav)/launch/localization.launch">
    <arg name="mode" value="$(arg localization_mode)"/>
    <arg name="map_file" value="$(arg map_file)"/>
    <arg name="world_file" value="$(arg world_file)"/>
  </include>

  <node pkg="assembly_line_nav" type="rviz_markers" name="rviz_markers">
    <param name="world_file" value="$(arg world_file)"/>
    <remap from="surface_velocity" to="/base/surface_velocity"/>
  </node>
</launch>
