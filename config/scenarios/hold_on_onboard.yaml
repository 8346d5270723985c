# hold_on_onboard: hold_on with the whole on-board loop (experiments/onboard_sim.launch): the
# follower holds the fused localization's pose; fully on the line, the rectified odometry is
# only as good as the optic-flow estimate, and the estimate's eq. 2b uses the scan matcher's
# velocity. Format: experiments/README.md.
experiment:
  description: "Hold a pose fully on the line as hold_on, on-board: localization + optic flow"
  duration_s: 34.0
  evaluation: hold                 # src/assembly_line_nav/evaluation/hold.py
  evaluation_params:
    start_s: 0.5                   # s sim, drift counted from here
  targets:
    max_drift_m: 0.015              # issue 12 part 3 (worst of 3 runs)
    max_heading_drift_deg: 0.3
  real_time_factor: 1.0            # the serial chain and the scan matcher keep pace
  launch_args:
    sensing: estimated
    extra_launch: $(find assembly_line_nav)/experiments/onboard_sim.launch
    scan_listeners: 1              # time waits for the scan matcher (its map loaded)
    lockstep_command: false        # nor does the controller wait for each cycle's twist
    realtime_priority: 20          # SCHED_FIFO for the loop and the world (launch/realtime.launch)

line_sim:
  px4flow_devices: true
  device_dir: /tmp/assembly_line_nav_devices
  world: config/worlds/assembly_hall.yaml
  publish_ground_truth_tf: false
  # the follower answers the fused localization, not each cycle's ground truth: no lockstep
  # (at real time the serial chain paces the run anyway); wait at start-up for the recorder
  # (ground truth) and the scan matcher (scans)
  wait_for_messages: []
  wait_for_subscribers: [[ground_truth/odom, 1], [base_laser_front/scan, 1]]
  cars: []
  line_speed:
    on_speed: 0.20
    ramp_time: 1.0
    schedule: [[2.0, "on"], [10.0, "off"], [18.0, "on"], [26.0, "off"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [2.0, 0.0, 0.0]      # centred on the line, along it: all four wheels on

scan_matcher:
  initial_pose: [2.0, 0.0, 0.0]

path_follower:
  pose_topic: /localization/odom
  waypoints: [[2.0, 0.0, 0.0]]     # one waypoint: hold it
  start_time: 0.0
