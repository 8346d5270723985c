# localization_carried: part (c) of the localization experiment: the robot stands fully on the
# line with its wheels still (no commands: the path follower listens to a silent topic; it runs
# the nominal controller, whose zero command holds the wheels: the compensated controller would
# hold the robot in place against the line) and is carried at 0.20 m/s for ~4.8 m between
# a car ahead and a car behind. The encoders see nothing; a matcher that trusted the cars would
# stay put. Format: experiments/README.md.
experiment:
  description: "Localization (c): carried on the line between two cars, wheels still"
  duration_s: 26.0
  evaluation: localization
  controllers: [nominal]           # the targets bound this run
  real_time_factor: 1.0            # the matcher must keep pace with the scans
  evaluation_params:
    parts:
      c_carried: [1.0, 26.0]
    odometry_parts: [c_carried]
  targets:
    c_carried.pose_rms_m: 0.020
    c_carried.velocity_rms_mps: 0.010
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
  initial_pose: [0.0, 0.0, 0.0]

path_follower:
  pose_topic: /localization/silent  # nothing publishes it: no commands, wheels held
  waypoints: [[0.0, 0.0, 0.0]]
  start_time: 0.0
