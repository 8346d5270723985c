<launch>
  <!-- Record what is needed to replay and inspect a run (sim or robot) into a bag:
         roslaunch assembly_line_nav record.launch bag:=/tmp/run
       Sensors (scans, raw optic flow, joint states: /joint_states in simulation, /base/joint_states
       on the robot), the controller's inputs and outputs (wheel commands under the simulation's
       and the robot's names), the estimates, localization, tf and diagnostics; ground truth when
       it exists. -->
  <arg name="bag" default="$(env HOME)/assembly_line_nav" doc="bag file prefix"/>
  <node pkg="rosbag" type="record" name="record_assembly_line_nav" output="screen"
        args="-o $(arg bag) --lz4
              /tf /tf_static /clock /diagnostics /joint_states
              /base_laser_front/scan /base_laser_rear/scan
              /optic_fl/twist /optic_bl/twist /optic_br/twist /optic_fr/twist
              /optic_fl/opt_flow /optic_bl/opt_flow /optic_br/opt_flow /optic_fr/opt_flow
              /base/twist_controller/command /base/twist_controller/wheel_commands
              /base/assembly_line_nav/wheel_commands /base/joint_states
              /base/surface_velocity /surface_velocity_estimator/line_velocity
              /surface_velocity_estimator/line_velocity_raw
              /scan_matcher/pose /scan_matcher/velocity /odom /odom_nominal /localization/odom
              /ground_truth/odom /ground_truth/line_velocity /ground_truth/surface_velocity
              /ground_truth/wheel_effort /ground_truth_encoder/surface_speed"/>
</launch>
