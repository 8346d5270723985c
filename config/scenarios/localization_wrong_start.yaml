# localization_wrong_start: part (c) of the localization experiment (localization_carried, carried
# on the line at 0.20 m/s between two cars) with the scan matcher started 0.5 m and 15 deg away
# from the robot (issue 10 item 7): its start-up search must find the robot, converged (position
# error <= 2 cm) within 2 s of its first pose, and part (c) must stay within its 2 cm RMS.
# Format: experiments/README.md.
experiment:
  description: "Localization (c) with the matcher started 0.5 m / 15 deg off"
  duration_s: 26.0
  evaluation: localization
  controllers: [nominal]           # the targets bound this run
  real_time_factor: 1.0            # the matcher must keep pace with the scans
  evaluation_params:
    parts:
      c_carried: [1.0, 26.0]
      start: [0.0, 26.0]           # from the matcher's first pose: its convergence time
    odometry_parts: [c_carried]
  targets:
    c_carried.pose_rms_m: 0.020
    c_carried.velocity_rms_mps: 0.010
    start.converge_time_s: 2.0     # s from the first pose to <= 2 cm for good
  launch_args:
    sensing: ideal
    extra_launch: $(find assembly_line_nav)/experiments/localization_sim.launch
    scan_listeners: 1              # time waits for the scan matcher (its map loaded)
    lockstep_command: false        # nor does the controller wait for each cycle's twist

line_sim:
  world: config/worlds/assembly_hall.yaml
  publish_ground_truth_tf: false
  # the follower answers the fused localization, not each cycle's ground truth: no lockstep
  wait_for_messages: []
  cars:
    - [-3.5, 3.0, 0.8, 1.2]        # behind: its front 1.5 m behind the robot's rear
    - [3.5, 3.0, 0.8, 1.2]         # ahead
  line_speed:
    on_speed: 0.20
    ramp_time: 1.0
    schedule: [[0.0, "on"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [0.0, 0.0, 0.0]

scan_matcher:
  initial_pose: [0.354, 0.354, 0.2618]   # 0.50 m and 15 deg from line_sim's start_pose

path_follower:
  pose_topic: /localization/silent  # nothing publishes it: no commands, wheels held
  waypoints: [[0.0, 0.0, 0.0]]
  start_time: 0.0
