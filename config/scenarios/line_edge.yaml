# line_edge (issue 12 part 2): traverse_onboard with a wrong map of the line. line_sim simulates
# the true hall (config/worlds/assembly_hall.yaml); every node of the stack gets
# config/worlds/assembly_hall_line_off.yaml, whose line is drawn 5 cm to the left of the belt
# (its left edge 5 cm out, its right edge 5 cm in; experiments/line_edge_sim.launch).
# line_edge_estimator learns the edges from the optic-flow sensors' floor/belt switches, and the
# surface velocity estimator takes its line from that estimate (~line_edges_topic). Ground truth
# only scores the run. Format: experiments/README.md.
experiment:
  description: "Cross the line on board with the line's map 5 cm off; the edges learnt online"
  duration_s: 24.0                 # s sim
  evaluation: line_edge            # src/assembly_line_nav/evaluation/line_edge.py
  evaluation_params:
    start_s: 2.0                   # s sim, deviation counted from here (the follower's start)
  controllers: [compensated]       # the nominal crossing does not depend on the map
  targets:                         # for the compensated controller (checked and reported)
    edge_error_m: 0.010              # each edge within 1 cm after the first crossing
    max_deviation_m: 0.020           # the crossing with the wrong map
  # real time: the serial chain and the scan matcher must keep pace with sim time
  real_time_factor: 1.0            # run_experiment.py --rtf overrides it
  launch_args:
    sensing: estimated
    extra_launch: $(find assembly_line_nav)/experiments/line_edge_sim.launch
    scan_listeners: 1              # time waits for the scan matcher (its map loaded)
    lockstep_command: false        # nor does the controller wait for each cycle's twist

line_sim:
  px4flow_devices: true            # one SimulatedPX4Flow pty per optic frame
  device_dir: /tmp/assembly_line_nav_devices_line_edge   # its own (other runs may be under way)
  world: config/worlds/assembly_hall.yaml   # the truth; the stack's copy is 5 cm off
  publish_ground_truth_tf: false   # odometry owns odom -> base_footprint, scan_matcher map -> odom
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

scan_matcher:
  initial_pose: [0.0, -2.5, 1.5707963267948966]
  line_edges_topic: /line_edges    # its rejected line from the learnt edges too

surface_velocity_estimator:
  line_edges_topic: /line_edges    # the line from the edges learnt online, not the map

localization:                      # localization_fusion: its static-floor test, the same line
  line_edges_topic: /line_edges

path_follower:
  pose_topic: /localization/odom
  waypoints: [[0.0, -2.5, 90.0], [0.0, 2.5, 90.0]]
  start_time: 2.0                  # s sim
