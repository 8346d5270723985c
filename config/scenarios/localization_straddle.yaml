# localization_straddle: part (b) of the localization experiment: hold straddling the line's
# edge (two wheels on, two off) while the line runs at 0.20 m/s and a car passes close by
# (6.5 cm from the robot's body). Pose source: /localization/odom. Format: experiments/README.md.
experiment:
  description: "Localization (b): hold straddling the edge while a car passes"
  duration_s: 28.0
  evaluation: localization
  controllers: [compensated]
  real_time_factor: 1.0            # the matcher must keep pace with the scans
  evaluation_params:
    parts:
      b_straddle: [1.0, 28.0]
  targets:
    b_straddle.pose_rms_m: 0.010
    b_straddle.heading_rms_deg: 0.3
    b_straddle.velocity_rms_mps: 0.010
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
    - [-1.0, 3.0, 0.8, 1.2]        # its front reaches the robot at ~5 s, its rear leaves at ~25 s
  line_speed:
    on_speed: 0.20
    ramp_time: 1.0
    schedule: [[0.0, "on"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [2.0, -0.75, 0.0]

scan_matcher:
  initial_pose: [2.0, -0.75, 0.0]

path_follower:
  pose_topic: /localization/odom
  waypoints: [[2.0, -0.75, 0.0]]
  start_time: 0.0
