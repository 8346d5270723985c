<launch>
  <!-- Watch a scenario in rviz: line_sim + controller + path follower at real time, with rviz
       showing the robot, both scans, the line, the desired and driven paths and an arrow per
       wheel for the surface velocity under it.
         roslaunch assembly_line_nav demo_rviz.launch scenario:=traverse_fast compensate:=false -->
  <arg name="scenario" default="traverse" doc="a name in config/scenarios/"/>
  <arg name="compensate" default="true"/>
  <arg name="real_time_factor" default="1.0"/>
  <arg name="rviz" default="true"/>
  <arg name="sensing" default="ideal" doc="ideal or estimated (the *_sensed and *_onboard scenarios)"/>
  <arg name="extra_launch" default="" doc="as in experiment.launch, e.g. the on-board loop:
       $(find assembly_line_nav)/experiments/onboard_sim.launch with scenario:=traverse_onboard"/>

  <include file="$(find assembly_line_nav)/launch/sim.launch">
    <arg name="compensate" value="$(arg compensate)"/>
    <arg name="sensing" value="$(arg sensing)"/>
    <arg name="real_time_factor" value="$(arg real_time_factor)"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>
  <node pkg="assembly_line_nav" type="path_follower" name="path_follower" output="screen"
        clear_params="true">
    <rosparam command="load" file="$(find assembly_line_nav)/config/path_follower.yaml"/>
    <!-- the simulator's ground truth; a scenario's path_follower: section may name another -->
    <param name="pose_topic" value="/ground_truth/odom"/>
  </node>
  <rosparam command="load" subst_value="true"
            file="$(find assembly_line_nav)/config/scenarios/$(arg scenario).yaml"/>
  <!-- no recorder here: do not hold the clock for the ground-truth subscriber that the
       on-board scenarios wait for in an experiment run -->
  <rosparam param="/line_sim/wait_for_subscribers">[]</rosparam>
  <include file="$(arg extra_launch)" if="$(eval extra_launch != '')"/>
</launch>
