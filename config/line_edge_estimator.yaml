# line_edge_estimator parameters (launch/line_edge_estimator.launch loads this file). SI units.
# A missing key takes the default documented in src/assembly_line_nav/nodes/line_edge_estimator.py
# (EdgeEstimatorConfig in sensing/line_edge_estimation.py); an unknown key, a wrong type or an
# out-of-range value stops the node at start-up (exit status 2) with one line naming it.
# ~world_file and robot_description are set by the launch file.

sensors: [optic_fl, optic_bl, optic_br, optic_fr]   # each read from <name>/twist
odom_topic: /localization/odom          # pose in map with covariance (the on-board fusion)
velocity_topic: /scan_matcher/velocity  # robot twist for eq. 2b; empty: odom_topic's twist
# The belt's estimated velocity (surface_velocity_estimator ~line_velocity): while it says the
# line rests, nothing is observed. Empty (off) by default: that filter reports a small variance
# before it has seen the belt at all (a robot that starts off the line), so "at rest" cannot be
# told from "not seen yet"; the change detectors need no known belt speed.
line_velocity_topic: ""
base_frame: base_footprint
publish_rate_hz: 10.0                   # Hz, processing and line_edges
marker_period_s: 0.5                    # s, rviz markers (and at every new observation)

# --- the edges' filters
prior_sigma_m: 0.05          # m, how far off the map's edges may be (1 sigma): centimetres
prior_slope_sigma: 0.005     # m/m, the map's edge yaw (1 sigma); 0: offsets only
process_sigma_m: 0.0001      # m per sqrt(s), random walk of a fixed edge
gate_sigma: 4.0              # Mahalanobis gate of an observation

# --- the floor/belt change detectors (per sensor)
min_line_speed_mps: 0.05     # m/s, smallest belt speed a switch is detected at
detect_threshold: 16.0       # nats
default_flow_sigma_mps: 0.03 # m/s, a twist without covariance
min_flow_sigma_mps: 0.01     # m/s, floor of a sample's along-line sigma
max_sample_gap_s: 0.05       # s, a longer gap restarts a detector
min_state_samples: 8         # samples of one floor before a switch can follow
detect_window_s: 0.5         # s, change points searched this far back

# --- from a switch to an observation
min_crossing_speed_mps: 0.03 # m/s, the sensor's lateral speed across the edge, at least
max_edge_distance_m: 0.15    # m, an observation this far from both edges is not used (3 prior sigma)
line_end_margin_m: 0.5       # m, nor one this close to the line's ends
observation_floor_sigma_m: 0.003   # m, the sensor's footprint
# s, a twist's stamp lags the end of the frame it integrates by this: px4flow_node stamps each
# frame at the middle of its integration (10 ms at 100 Hz), i.e. half a frame before its end.
flow_delay_s: -0.005
state_timeout_s: 0.5         # s, a sample waits this long for the pose and the velocity
default_pose_sigma_m: 0.01   # m, a pose without covariance
default_yaw_sigma_rad: 0.005 # rad
rest_sigma_mps: 0.02         # m/s, a line speed below min_line_speed_mps this certain: at rest
