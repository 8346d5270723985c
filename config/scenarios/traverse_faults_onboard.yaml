# traverse_faults_onboard: traverse_onboard while the optic-flow sensors fail one after another
# (line_sim ~device_faults): the front-left one is unplugged as the front wheels enter the
# line, the back-right one sends only broken frames as the back wheels enter, and the
# back-left one hangs while the back pair is the only one over the line. At every moment one
# sensor over the line still works, so the estimator must carry on with what is left: the
# px4flow_node reconnects, the corrupt frames are counted and skipped, and no wheel goes stale.
# Format: experiments/README.md.
experiment:
  description: "traverse_onboard with optic-flow sensors unplugged, corrupt and hung in turn"
  controllers: [compensated]       # the nominal controller does not read the estimate
  duration_s: 24.0                 # s sim
  evaluation: crossing             # src/assembly_line_nav/evaluation/crossing.py
  evaluation_params:
    start_s: 2.0                   # s sim, deviation counted from here (the follower's start)
  targets:                         # for the compensated controller (checked and reported)
    max_deviation_m: 0.040           # the paper's result, < 4 cm at 0.10 m/s
  # real time: the serial chain and the scan matcher must keep pace with sim time
  real_time_factor: 1.0            # run_experiment.py --rtf overrides it
  launch_args:
    sensing: estimated
    extra_launch: $(find assembly_line_nav)/experiments/onboard_sim.launch
    scan_listeners: 1              # time waits for the scan matcher (its map loaded)
    lockstep_command: false        # nor does the controller wait for each cycle's twist
    realtime_priority: 20          # SCHED_FIFO for the loop and the world (launch/realtime.launch)

line_sim:
  px4flow_devices: true            # one SimulatedPX4Flow pty per optic frame
  device_dir: /tmp/assembly_line_nav_devices
  world: config/worlds/assembly_hall.yaml
  publish_ground_truth_tf: false   # odometry owns odom -> base_footprint, scan_matcher map -> odom
  # the follower answers the fused localization, not each cycle's ground truth: no lockstep
  # (at real time the serial chain paces the run anyway); wait at start-up for the recorder
  # (ground truth) and the scan matcher (scans)
  wait_for_messages: []
  wait_for_subscribers: [[ground_truth/odom, 1], [base_laser_front/scan, 1]]
  cars:                            # [x along the line, length, width, height]
    - [-7.0, 3.0, 0.8, 1.2]
    - [4.0, 3.0, 0.8, 1.2]
  line_speed:
    on_speed: 0.10                 # m/s
    ramp_time: 1.0                 # s
    schedule: [[0.0, "on"]]
    variation: 0.05                # +-5 % slow variation of the on speed
    variation_period: 20.0         # s
  start_pose: [0.0, -2.5, 90.0]    # x m, y m, yaw deg: facing across the line, 1.2 m off it
  # front sensors over the line from about 7 s to 12 s, back ones from 9.5 s to 14.4 s
  device_faults:                   # [device, start_s, end_s, kind]
    - [optic_fl, 7.0, 10.0, unplug]
    - [optic_br, 10.0, 12.5, corrupt]
    - [optic_bl, 12.5, 13.5, silent]

scan_matcher:
  initial_pose: [0.0, -2.5, 1.5707963267948966]

path_follower:
  pose_topic: /localization/odom
  waypoints: [[0.0, -2.5, 90.0], [0.0, 2.5, 90.0]]
  start_time: 2.0                  # s sim
