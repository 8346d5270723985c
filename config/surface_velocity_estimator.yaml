# surface_velocity_estimator parameters (launch/surface_sensing.launch loads this file).
# SI units. A missing key takes the default documented in
# src/assembly_line_nav/nodes/surface_velocity_estimator.py; a key the node does not know, a
# wrong type or an out-of-range value stops it at start-up (exit status 2) with one line naming
# the parameter (sensing/estimator_params.py). ~world_file, ~odom_topic, ~velocity_topic,
# ~base_frame and robot_description are set by the launch file.

# Optic-flow sensors: frame names; each is read from <name>/twist and <name>/opt_flow.
sensors: [optic_fl, optic_bl, optic_br, optic_fr]
# Output rate of /base/surface_velocity, Hz. Measurements are fused per output period.
publish_rate_hz: 50.0

# --- staleness: the controller stops the robot when a wheel on the line is stale
# A wheel on the line is stale when the newest accepted measurement from a sensor over the line,
# and the newest sample of the start/stop watch (motion_*), are older than this, s. Defaults to
# 0.3.
measurement_timeout_s: 0.3
# A robot pose older than this makes every wheel stale, s. Defaults to 0.2. (A late separate
# velocity, velocity_timeout_s, stales the wheels on the line only: the floor beside it is at
# rest; and none while a detected ramp is followed on its model.)
odom_timeout_s: 0.2
# Add the odometry's twist covariance (mapped to each sensor) to the measurement covariance.
use_odom_covariance: true
# The belt's edges estimated online (assembly_line_nav/LineEdges from line_edge_estimator,
# launch/line_edge_estimator.launch publishes /line_edges): each message replaces the line the
# on-line tests of wheels and sensors use. Default empty: the map's line from ~world_file. (Left
# out here so that a scenario's surface_velocity_estimator: section can set it.)
# line_edges_topic: /line_edges

# --- steady-state Kalman filter of the belt speed (paper Sec. VI-A)
# Process noise: 3 sigma = 1 cm/s over one process period (the nominal sensor period), m/s, s.
process_sigma_mps: 0.003333
process_period_s: 0.01
# Nominal measurement noise, 1 sigma, m/s (the paper's 3 cm/s).
measurement_sigma_mps: 0.03
# Used when a twist carries no covariance (all zeros or negative), m/s.
default_measurement_sigma_mps: 0.03
# [ADVANCED] Covariance floor: no sensor is trusted better than this, m/s.
min_measurement_sigma_mps: 0.005
# [ADVANCED] A weight from each frame's quality (0..255, from <sensor>/opt_flow): 0 (the
# measurement is rejected) below quality_weight_zero_below, rising from 0.1 to 1 up to
# quality_weight_full_at, 1 from there. 0 / 0 = off (opt_flow is then not read), because
# px4flow_node already gates on quality (its own ~min_quality, config/px4flow.yaml) and
# inflates the covariance with it.
quality_weight_zero_below: 0
quality_weight_full_at: 0
# [ADVANCED] Reject a measurement whose velocity across the belt (which cannot move sideways)
# is more than this many sigma off zero.
cross_gate_sigma: 5.0
# Plausibility bound: a measurement whose absolute surface speed exceeds this is refused and
# counted on /diagnostics (rejected implausible), m/s. 5 x the fastest line of the scenarios
# (0.20 m/s); raise it for a faster line. Defaults to 1.0.
max_plausible_speed_mps: 1.0

# --- line on/off detection (CUSUM, see src/assembly_line_nav/sensing/line_state.py)
# Smallest belt speed to detect, m/s, and the decision threshold, nats. With 3 cm/s noise at
# 100 Hz: 0 false detections in 3 x 10 min at rest; on within 0.24 s of the start of a 1 s ramp
# with 4 sensors over the line (0.34 s with one); off within 0.12 s of the line coming to rest
# (bench/bench_surface_estimator.py).
detect_speed_mps: 0.05
detect_threshold: 16.0
# Also detect a line moving against its nominal direction.
bidirectional: true
# Restart the filter at the detector's change-point estimate when it decides a change.
reset_on_change: true
# Output zero velocity while the line is detected at rest.
gate_output_by_line_state: true

# --- the line's starts and stops from the belt's displacement (line_motion_model.py): the scan
# matcher's per-scan pose (~scan_pose_topic, default /scan_matcher/pose; "" = off) plus each
# over-line sensor's integrated flow. A sequential test (GLR) at the newest scan detects the
# known ramp and backdates its onset; the speed then follows the ramp, refitted to every scan,
# until settled, then the filter takes over. Fully on the line, the relative flow cannot see a
# start: without this, the estimate waits for the scan matcher's smoothed velocity (0.16 s late).
motion_enabled: true
# Noise of one displacement sample (scan pose, m); the flow integral's own random walk is added
# from each flow's variance. The simulated scan matcher's is ~0.9 mm.
motion_pose_sigma_m: 0.0012
# Decision threshold, nats: no false start or stop in 4 x 60 s of synthetic rest and motion
# (largest statistic 7.5), a start found 0.2-0.3 s after its onset (test/unit/test_surface_line_motion.py).
motion_threshold: 12.0
# Defaults until a cycle is learned: the line's on-speed (m/s) and ramp time (start and stop, s).
motion_on_speed_mps: 0.20
motion_ramp_s: 1.0
# The ramp's model is followed this long after its end before the filter takes over, s.
motion_settle_s: 0.5
# Sigma of the belt speed while the model is followed (the output covariance says the mode), m/s.
motion_model_speed_sigma_mps: 0.01
# The ramp is found ~0.25 s after its onset: while it is followed, the published speed can add
# the displacement the robot was carried meanwhile (the backdated ramp's, less what was
# published), divided by this time constant, s (at most 0.05 m/s). Off (0): the path follower
# corrects that displacement from the pose already, and both together overshot (hold_on_onboard,
# --rtf 0.5, seeds 0-2: 1.66-2.10 cm max drift with 0.3 s, 1.14-1.15 cm without).
motion_catch_up_s: 0.0
# A scan pose is the robot's this long before its stamp, s (a recorded run's displacement was
# smoothest with 0.02-0.04 s; results/localization_carried's poses lead the truth by ~14 ms).
motion_pose_delay_s: 0.02
# Refit the followed ramp's onset and size to every scan (false: the learned ramp from the
# backdated onset; the robot's walk back against the belt puts mm errors into the fit).
motion_refit: false

# --- geometry
# On-line hysteresis band around the line's edge for the wheel contact points, m.
wheel_hysteresis_m: 0.02
# The wheels' on-line flags are taken this far ahead along the robot's motion (a crossing wheel's
# steering starts turning before it reaches the edge), s.
wheel_lead_s: 0.12
# Sensors closer than this to the line's edge are ignored, m.
sensor_margin_m: 0.02
# Output covariance: sigma across the belt for wheels on it, sigma of the zero off it, m/s.
cross_line_sigma_mps: 0.002
off_line_sigma_mps: 0.001
