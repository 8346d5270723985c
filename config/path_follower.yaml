# Parameters of path_follower (SI units). The same gains serve both controllers (compensated
# and nominal): they belong to the planner, not to the undercarriage.
# Missing keys take the defaults in src/assembly_line_nav/control/path_following.py (FollowerConfig)
# and control/follower_params.py, which reads and checks every key (types, bounds); an unknown key
# stops the node at start-up (exit status 2).
pose_topic: /localization/odom     # pose source: the on-board localization (launch/localization.launch);
                                   # simulation launch files set /ground_truth/odom
pose_type: odometry                # odometry | pose_with_covariance
frame_id: map
speed: 0.3                         # m/s, cruise speed along the path
max_accel: 0.5                     # m/s^2, start-up ramp of the path speed
k_position: 1.5                    # 1/s, cross-track and goal-position gain
k_yaw: 1.5                         # 1/s, heading gain
lookahead: 0.2                     # m, the direction of motion is taken this far ahead
max_linear_speed: 0.6              # m/s, norm limit of the commanded linear velocity
max_angular_speed: 0.6             # rad/s
goal_tolerance: 0.01               # m, reported "goal reached" (the goal is held regardless)
progress_window: 1.0               # m, [ADVANCED] forward search window of the projection
actual_path_period: 0.5            # s, sampling of the driven path published for rviz
actual_path_max_poses: 600         # the driven path keeps the newest this many (5 min at 0.5 s)
# A goal relative to a tracked car (control/car_goal.py; replaces the waypoints when set):
# car_goal: {car: nearest, x_m: 1.1, y_m: 0.8, yaw_deg: 0.0}   # car: an id or nearest; the
#                                  # offset in the car's frame (centre, +x its heading, +y left)
car_goal_topic: ''                 # assembly_line_nav/CarGoal messages set the car goal ('' = none)
cars_topic: /cars                  # the car tracker's output (launch/car_tracker.launch)
car_timeout_s: 1.0                 # s, a car not seen this long stops the base (zero twists)
car_k_integral: 0.5                # 1/s^2, integral gain of the car goal's hold (0 = none)
car_integral_zone_m: 0.05          # m, it integrates within this of the goal
car_integral_max_mps: 0.05         # m/s, its bound
car_lead_s: 0.04                   # s, the car's velocity fed forward is the one this long after
                                   # the pose (the base's lag behind a twist), carried forward
                                   # with the car's acceleration while the line ramps
car_accel_window_s: 0.2            # s, that acceleration: the tracked velocity's slope over this
car_max_accel: 1.0                 # m/s^2, its bound
