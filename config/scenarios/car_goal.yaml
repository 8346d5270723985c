# car_goal (issue 12, part 1): a goal relative to a car riding the line. A 3.0 x 0.8 m car body
# rides the line at 0.20 m/s (+-5 %), which stops twice; the robot starts 3 m off the line
# (north side, its centre at y = 3.75), approaches across the static floor onto the line's edge
# to the car's front door, 0.4 m from its left side (offset x 1.1 m ahead of the car's centre,
# 0.4 m behind its front; y 0.8 m = half its width + 0.4 m), then rides along while the car
# moves, stops and starts again. The car tracker (launch/car_tracker.launch) sees it with both
# S300s; tf from line_sim's ground truth (the robot's own pose is not the question here),
# surface velocity ideal. Scored against line_sim's ground truth of the car
# (src/assembly_line_nav/evaluation/car_goal.py). Format: experiments/README.md.
experiment:
  description: "Car goal: approach a car riding the line (0.20 m/s, two stops), ride at its front door"
  duration_s: 72.0
  evaluation: car_goal
  controllers: [compensated]
  real_time_factor: 1.0            # the tracker must keep pace with the scans
  evaluation_params:
    start_s: 2.0                   # s sim, the follower's start time
    reached_m: 0.02                # m, the goal counts as reached within this
    settle_s: 2.0                  # s, riding is scored from this long after reaching it
  targets:
    riding_rel_pos_rms_m: 0.010
    riding_rel_pos_max_m: 0.025
    riding_rel_yaw_rms_deg: 0.5
  launch_args:
    sensing: ideal
    extra_launch: $(find assembly_line_nav)/experiments/car_goal_sim.launch
    scan_listeners: 1              # time waits for the car tracker
    # lock-stepped like the other scenarios: the follower answers every pose (zero twists
    # until the car is tracked), each cycle's twist is the one from that cycle's pose

line_sim:
  world: config/worlds/assembly_hall.yaml
  cars:                            # [x along the line, length, width, height]
    - [-6.0, 3.0, 0.8, 1.2]
  line_speed:
    on_speed: 0.20
    ramp_time: 1.0
    schedule: [[0.0, "on"], [30.0, "off"], [36.0, "on"], [50.0, "off"], [55.0, "on"]]
    variation: 0.05
    variation_period: 20.0
  start_pose: [-1.0, 3.75, 0.0]

path_follower:
  car_goal: {car: nearest, x_m: 1.1, y_m: 0.8, yaw_deg: 0.0}
  start_time: 2.0
