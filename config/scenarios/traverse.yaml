# traverse: cross the line perpendicular to its motion, static floor to static floor, with the
# line running at 0.10 m/s (paper Sec. VI-B, Figs. 5 and 6). Ideal surface sensing.
# Format: experiments/README.md. Sections named after nodes become their private parameters.
experiment:
  description: "Cross the 1.5 m line at 0.3 m/s, perpendicular to its motion; line at 0.10 m/s"
  duration_s: 24.0                 # s sim
  evaluation: crossing             # src/assembly_line_nav/evaluation/crossing.py
  evaluation_params:
    start_s: 2.0                   # s sim, deviation counted from here (the follower's start)
  targets:                         # for the compensated controller (checked and reported)
    max_deviation_m: 0.010
  launch_args:                     # extra arguments of launch/experiment.launch
    sensing: ideal

line_sim:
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
