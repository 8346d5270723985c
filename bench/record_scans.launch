<launch>
  <!-- Included by config/scenarios/matcher_loop.yaml (launch_args extra_launch): records what
       the scan matcher listens to, for bench/bench_scan_matcher_node.py to play back into the
       real node. /clock is not recorded (the playback publishes it); on
       sim time the bag's receive times are sim times. -->
  <arg name="bag" default="$(optenv MATCHER_LOOP_BAG /tmp/matcher_loop.bag)"
       doc="output bag (the bench sets MATCHER_LOOP_BAG)"/>
  <node pkg="rosbag" type="record" name="record_scans" output="screen"
        args="-O $(arg bag) /base_laser_front/scan /base_laser_rear/scan /tf /tf_static /joint_states"/>
</launch>
