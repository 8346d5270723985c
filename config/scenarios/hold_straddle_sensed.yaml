# hold_straddle_sensed: hold_straddle with the surface velocity estimated from the four simulated
# PX4Flow sensors (line_sim ptys -> px4flow_node -> surface_velocity_estimator) instead of the
# ideal one (issue 4, item 6). Format: experiments/README.md.
experiment:
  description: "Hold straddling the edge as hold_straddle, with the estimated surface velocity"
  duration_s: 34.0
  evaluation: hold                 # src/assembly_line_nav/evaluation/hold.py
  evaluation_params:
    start_s: 0.5                   # s sim, drift counted from here
  targets:
    max_drift_m: 0.020              # issue 4: <= 2.0 cm
    max_heading_drift_deg: 0.5
  # real time: px4flow_node stamps frames with their receive time, so the serial chain must
  # keep pace with sim time; as fast as possible on 2 shared cores it falls behind and goes
  # stale (hold_straddle_sensed at rtf 0: one stale stop, 3.2 cm; at rtf 1: 0.5 cm)
  real_time_factor: 1.0            # run_experiment.py --rtf overrides it
  launch_args:
    sensing: estimated
    extra_launch: $(find assembly_line_nav)/launch/surface_sensing_sim.launch

line_sim:
  px4flow_devices: true            # one SimulatedPX4Flow pty per optic frame
  device_dir: /tmp/assembly_line_nav_devices
  world: config/worlds/assembly_hall.yaml
  cars: []
  line_speed:
    on_speed: 0.20
    ramp_time: 1.0
    schedule: [[2.0, "on"], [10.0, "off"], [18.0, "on"], [26.0, "off"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [2.0, -0.75, 0.0]    # centre over the edge, along it: fl, bl on; br, fr off

path_follower:
  waypoints: [[2.0, -0.75, 0.0]]   # one waypoint: hold it
  start_time: 0.0
