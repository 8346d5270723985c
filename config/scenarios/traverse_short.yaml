# traverse_short: the first seconds of `traverse`, starting 0.55 m from the line's edge, so
# the front and then the rear wheels cross onto the moving line within 6 s of sim time. Short
# enough to run twice in a test: experiments/repeatability.py compares the two runs' logs.
# Ideal surface sensing, lock-stepped. Format: experiments/README.md.
experiment:
  description: "Cross onto the line at 0.3 m/s from 0.55 m off its edge; line at 0.10 m/s (6 s)"
  duration_s: 6.0                  # s sim
  evaluation: crossing             # src/assembly_line_nav/evaluation/crossing.py
  evaluation_params:
    start_s: 0.5                   # s sim, deviation counted from the follower's start
  targets:
    max_deviation_m: 0.010
  launch_args:
    sensing: ideal

line_sim:
  world: config/worlds/assembly_hall.yaml
  cars: []
  line_speed:
    on_speed: 0.10                 # m/s
    ramp_time: 0.5                 # s
    schedule: [[0.0, "on"]]
    variation: 0.05                # +-5 % slow variation of the on speed (phase from the seed)
    variation_period: 20.0         # s
  start_pose: [0.0, -1.3, 90.0]    # x m, y m, yaw deg: facing across the line, 0.55 m off it

path_follower:
  waypoints: [[0.0, -1.3, 90.0], [0.0, 2.5, 90.0]]
  start_time: 0.5                  # s sim
