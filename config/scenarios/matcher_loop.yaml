# matcher_loop: the recorded run of bench/bench_scan_matcher_node.py. The robot drives a closed
# loop in the hall at 0.5 m/s, crossing the running line (0.15 m/s) twice per lap with two cars
# riding on it, for 60 s of sim time, on ideal sensing and line_sim's ground-truth tf (odom ->
# base_footprint, so a scan matcher fed with the bag has odometry for map -> odom). The extra
# launch file records the two scans, /tf, /tf_static and /joint_states into a bag
# ($MATCHER_LOOP_BAG). Real time, so the bag carries the rates the robot sees.
# Format: experiments/README.md. Sections named after nodes become their private parameters.
experiment:
  description: "Loop at 0.5 m/s across the running line among two cars (scan bag for the bench)"
  duration_s: 60.0                 # s sim: one lap (~47 s) and the start of the next
  evaluation: crossing             # deviation from the loop (a sanity check of the run)
  evaluation_params:
    start_s: 2.0
  controllers: [compensated]
  real_time_factor: 1.0            # the bag is played back at the rates the robot sees
  launch_args:
    sensing: ideal
    extra_launch: $(find assembly_line_nav)/bench/record_scans.launch
    scan_listeners: 1              # sim time waits for rosbag record: the bag starts at t0

line_sim:
  world: config/worlds/assembly_hall.yaml
  publish_ground_truth_tf: true    # odom -> base_footprint (and map -> odom, cut by the bench)
  # Cars [x along the line, length, width, height], placed so that neither is at x = 0 or
  # x = 7 when the robot crosses there (t ~ 3-8 s, 27-32 s, 48-53 s at 0.15 m/s).
  cars:
    - [-11.0, 3.0, 0.8, 1.2]
    - [5.5, 3.0, 0.8, 1.2]
  line_speed:
    on_speed: 0.15                 # m/s
    ramp_time: 1.0                 # s
    schedule: [[0.0, "on"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [0.0, -1.8, 90.0]    # x m, y m, yaw deg: facing across the line, 1.05 m off it

# A loop (0, -1.8) -> (0, 2.5) -> (7, 2.5) -> (7, -1.8) -> (0, -1.8) and around again, turning
# with the path (the yaw is interpolated along each leg); clear of the pillars (-4, 3.5) and
# (3, -3), the cart (5.5, 4), the rack (9, 2.5) and the workbench (-6.5, -4.5).
path_follower:
  speed: 0.5                       # m/s
  max_linear_speed: 0.7            # m/s, headroom over the path speed for the cross-track term
  waypoints: [[0.0, -1.8, 90.0], [0.0, 2.5, 90.0], [7.0, 2.5, 0.0], [7.0, -1.8, -90.0],
              [0.0, -1.8, -180.0], [0.0, 2.5, -270.0], [7.0, 2.5, -360.0]]
  start_time: 2.0                  # s sim
