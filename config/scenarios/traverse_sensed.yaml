# traverse_sensed: traverse with the surface velocity estimated from the four simulated PX4Flow
# sensors (line_sim ptys -> px4flow_node -> surface_velocity_estimator) instead of the
# ideal one (issue 4, item 6). Format: experiments/README.md.
experiment:
  description: "Cross the line as traverse, with the estimated (optic-flow) surface velocity"
  duration_s: 24.0                 # s sim
  evaluation: crossing             # src/assembly_line_nav/evaluation/crossing.py
  evaluation_params:
    start_s: 2.0                   # s sim, deviation counted from here (the follower's start)
  targets:                         # for the compensated controller (checked and reported)
    max_deviation_m: 0.020           # issue 4: <= 2.0 cm at 0.10 m/s
  # real time: px4flow_node stamps frames with their receive time, so the serial chain must
  # keep pace with sim time; as fast as possible on 2 shared cores it falls behind and goes
  # stale (hold_straddle_sensed at rtf 0: one stale stop, 3.2 cm; at rtf 1: 0.5 cm)
  real_time_factor: 1.0            # run_experiment.py --rtf overrides it
  launch_args:                     # extra arguments of launch/experiment.launch
    sensing: estimated
    extra_launch: $(find assembly_line_nav)/launch/surface_sensing_sim.launch

line_sim:
  px4flow_devices: true            # one SimulatedPX4Flow pty per optic frame
  device_dir: /tmp/assembly_line_nav_devices
  world: config/worlds/assembly_hall.yaml
  cars: []
  line_speed:
    on_speed: 0.10                 # m/s
    ramp_time: 1.0                 # s
    schedule: [[0.0, "on"]]
    variation: 0.05                # +-5 % slow variation of the on speed
    variation_period: 20.0         # s
  start_pose: [0.0, -2.5, 90.0]    # x m, y m, yaw deg: facing across the line, 1.2 m off it

path_follower:
  waypoints: [[0.0, -2.5, 90.0], [0.0, 2.5, 90.0]]
  start_time: 2.0                  # s sim
