<launch>
  <!-- The on-board loop's nodes under SCHED_FIFO: ~realtime_priority of each (0 = the normal
       scheduler). A woken node then runs as soon as a core is free of real-time work, instead of
       waiting its turn behind every busy process (src/assembly_line_nav/ros/scheduling.py; the
       measured difference is in README "Real-time priority"). Needs root, CAP_SYS_NICE or an
       rtprio limit (e.g. "@ros - rtprio 50" in /etc/security/limits.conf); refused, each node
       warns and runs on under the normal scheduler. Included by bringup.launch and, for the
       on-board scenarios, experiments' experiment.launch. -->
  <arg name="priority" default="0" doc="SCHED_FIFO priority 1-99 of the loop's nodes; 0 = off"/>
  <arg name="path_follower" default="false" doc="also the experiments' /path_follower"/>
  <arg name="wheel_command_bridge" default="true" doc="the real robot's /base/wheel_command_bridge"/>
  <param name="/px4flow/realtime_priority" type="int" value="$(arg priority)"/>
  <param name="/surface_velocity_estimator/realtime_priority" type="int" value="$(arg priority)"/>
  <param name="/scan_matcher/realtime_priority" type="int" value="$(arg priority)"/>
  <param name="/odometry/realtime_priority" type="int" value="$(arg priority)"/>
  <param name="/localization/realtime_priority" type="int" value="$(arg priority)"/>
  <param name="/base/twist_controller/realtime_priority" type="int" value="$(arg priority)"/>
  <param name="/base/wheel_command_bridge/realtime_priority" type="int" value="$(arg priority)"
         if="$(arg wheel_command_bridge)"/>
  <param name="/path_follower/realtime_priority" type="int" value="$(arg priority)"
         if="$(arg path_follower)"/>
</launch>
