# hold_straddle: hold a pose straddling the line's edge (the two left wheels on it, the two right
# ones off) while it turns on and off at 0.20 m/s, twice (paper Fig. 7 right). Ideal sensing.
# Format: experiments/README.md.
experiment:
  description: "Hold a pose straddling the line edge (2 wheels on, 2 off); line on/off twice"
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
  start_pose: [2.0, -0.75, 0.0]    # centre over the edge, along it: fl, bl on; br, fr off

path_follower:
  waypoints: [[2.0, -0.75, 0.0]]   # one waypoint: hold it
  start_time: 0.0
