# localization_ad: parts (a) and (d) of the localization experiment (the suite
# config/scenarios/localization.yaml runs all four). The localization stack (scan matcher on
# the saved hall map, rectified odometry, fusion) drives the robot: (a) across the running line
# with cars riding on it, then (d) a loop with four 90 degree turns north of the line. The path follower takes its pose from
# /localization/odom. Parts (b) and (c) are localization_straddle and localization_carried.
# Needs maps/assembly_hall.yaml (maps/generate_hall_map.py). Format: experiments/README.md.
experiment:
  description: "Localization: (a) cross the line among cars, (d) loop with turns"
  duration_s: 90.0
  evaluation: localization         # src/assembly_line_nav/evaluation/localization.py
  controllers: [compensated]
  real_time_factor: 1.0            # the matcher must keep pace with the scans
  evaluation_params:
    parts:                         # name: [t_start_s, t_end_s]
      a_cross: [2.0, 22.0]
      d_loop: [22.0, 90.0]
  targets:
    a_cross.pose_rms_m: 0.010
    a_cross.heading_rms_deg: 0.3
    a_cross.velocity_rms_mps: 0.010
    d_loop.pose_rms_m: 0.010
    d_loop.heading_rms_deg: 0.3
    d_loop.velocity_rms_mps: 0.010
  launch_args:
    sensing: ideal
    extra_launch: $(find assembly_line_nav)/experiments/localization_sim.launch
    scan_listeners: 1              # time waits for the scan matcher (its map loaded)
    lockstep_command: false        # nor does the controller wait for each cycle's twist

line_sim:
  world: config/worlds/assembly_hall.yaml
  publish_ground_truth_tf: false   # odometry owns odom -> base_footprint, scan_matcher map -> odom
  # the follower answers the fused localization, not each cycle's ground truth: no lockstep
  wait_for_messages: []
  cars:                            # [x along the line, length, width, height]
    - [-7.0, 3.0, 0.8, 1.2]
    - [4.0, 3.0, 0.8, 1.2]
  line_speed:
    on_speed: 0.10
    ramp_time: 1.0
    schedule: [[0.0, "on"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [0.0, -2.5, 90.0]

scan_matcher:
  initial_pose: [0.0, -2.5, 1.5707963267948966]

path_follower:
  pose_topic: /localization/odom
  waypoints: [[0.0, -2.5, 90.0], [0.0, 2.5, 90.0], [3.5, 2.5, 0.0], [3.5, 6.2, 90.0],
              [-3.0, 6.2, 180.0], [-3.0, 2.5, 270.0], [0.0, 2.5, 360.0]]
  start_time: 2.0
