# hold_straddle_across: hold_straddle turned by 90 degrees: the robot faces across the line with
# its front wheels on it and its rear wheels off, so the front wheels must steer round whenever
# the line starts (the harder straddle; the simulator study's worst case). Ideal sensing.
# Format: experiments/README.md.
experiment:
  description: "Hold a pose across the line edge (front wheels on, rear off); line on/off twice"
  duration_s: 34.0
  evaluation: hold                 # src/assembly_line_nav/evaluation/hold.py
  evaluation_params:
    start_s: 0.5                   # s sim, drift counted from here
  targets:
    max_drift_m: 0.010
    max_heading_drift_deg: 0.5
  launch_args:
    sensing: ideal

line_sim:
  world: config/worlds/assembly_hall.yaml
  cars: []
  line_speed:
    on_speed: 0.20
    ramp_time: 1.0
    schedule: [[2.0, "on"], [10.0, "off"], [18.0, "on"], [26.0, "off"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [2.0, -0.75, 90.0]   # centre over the edge, facing across: fl, fr on; bl, br off

path_follower:
  waypoints: [[2.0, -0.75, 90.0]]   # one waypoint: hold it
  start_time: 0.0
