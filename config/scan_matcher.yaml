# Parameters of scan_matcher (SI units: m, rad, s). Missing keys take the defaults in
# src/assembly_line_nav/localization/scan_matching.py (MatcherConfig), occupancy_grid.py (GridUpdateModel)
# and velocity_filter.py (VelocityFilter). An unknown key at any depth, a wrong type, NaN or an
# out-of-range value stops the node at start-up with one line naming it (exit status 2).
mode: localization               # mapping (SLAM from an empty map) | localization (saved map)
base_frame: base_footprint
odom_frame: odom
# Where odom -> base_frame comes from: "" = /tf; a nav_msgs/Odometry topic (pose of base_frame in
# odom_frame) instead, and /tf is not read. launch/localization.launch sets /odom when its
# odometry node owns that transform.
odom_topic: ""
map_frame: map
publish_map_odom_tf: true        # map -> odom (REP 105); needs odom -> base_footprint
scan_topics: [scan_front, scan_rear]   # remapped by launch/localization.launch
scan_wait_s: 0.06                # s wall, match without a silent scanner after this wait
footprint_margin_m: 0.05         # growth of the body planform, points inside are the robot
line_edges_topic: ''             # the belt's edges learnt online (LineEdges, /line_edges): they
                                 # replace the world's line as the rejected zone; '' = the world's
line_edges_sigmas: 3.0           # each learnt edge grown outwards by this many of its sigma
range_min_m: 0.05                # readings closer than this are dropped
tf_timeout_s: 0.1
map_publish_period_s: 2.0        # s, latched map republished at most this often when changed
# initial_pose: [x m, y m, yaw rad] of base_footprint in map when the node starts (default
# [0, 0, 0]; a later first scan starts from it moved on by the odometry); set by the launch
# argument or a scenario (not here, so that those are not overridden), or at run time by
# /initialpose.

map:                             # the mapping grid (localization takes extent from the map)
  resolution_m: 0.025            # finest cell; level i has 0.025 * 2^i
  levels: 3
  origin_xy: [-16.0, -9.0]       # m, lower-left corner in map
  size_xy: [32.0, 18.0]          # m
  smoothing_sigma_cells: 0.0     # blur of M for matching (hector: none; blurs bias walls)
  analysis_sigma_cells: 1.5      # blur of the copy that judges degeneracy (ignores texture)

grid:
  p_free: 0.4                    # hector's update_factor_free
  p_occupied: 0.9                # hector's update_factor_occupied
  log_odds_min: -4.0             # clamps (hector leaves free unclamped)
  log_odds_max: 6.0
  free_threshold: -1.0           # log-odds below which a cell is known free
  occupied_threshold: 0.5
  free_clearance_m: 0.25         # known free only this far from occupied cells

matcher:
  iterations: [4, 4, 6]          # Gauss-Newton iterations per level, coarsest first
  max_step_m: 0.2                # clamp per iteration
  max_step_rad: 0.2
  converge_m: 0.00025            # a level stops when a step is below both (0.25 mm, 0.014 deg:
  converge_rad: 0.00025          # the last step before it is ~0.04 mm, far below the noise)
  robust_loss: cauchy            # cauchy | huber | none, on the residual 1 - M
  robust_scale: 0.5
  inlier_residual: 0.5           # residual (1 - M) below which a point counts as matched
  line_margin_m: 0.25            # points over the line grown by this are rejected
  free_space_weight: 0.0         # weight of points in known free space (0 = rejected)
  degeneracy_ratio: 0.02         # eigenvalue ratio (scaled Hessian) below which a direction is weak
  covariance_scale: 1.0          # inflation of sigma^2 H^-1 for correlated residuals
  position_std_floor_m: 0.003    # floors added to the covariance
  heading_std_floor_rad: 0.001
  degenerate_std_m: 1.0          # std given along a degenerate direction
  min_points: 20                 # fewer matched points: match refused, prior kept
  poor_inlier_ratio: 0.5         # fewer matched than this fraction: a poor match (good ~1.0,
                                 # locked 0.5 m / 15 deg off ~0.05); WARN, covariance grown by:
  poor_match_std_m: 0.5
  poor_match_std_rad: 0.26
  tracking_levels: 1             # localization: while the prior is a fresh prediction from a good
                                 # match, match on the finest this many levels only (a failed or
                                 # poor result is matched again on all); 0 = always all levels,
                                 # coarse to fine (as mapping always does)
  tracking_max_gap_s: 0.1        # s, an older prediction is matched on all levels
  tracking_analysis_every: 4     # while tracking, the blurred-map degeneracy analysis on every 4th
                                 # match (the scene changes little in 40 ms; 1 = every match)

recovery:                        # localization mode: a lost matcher searches for its pose
  enabled: true                  # at start-up, after /initialpose, after a failed or poor match
  window_m: 0.6                  # half-width of the x and y window around the prediction
  window_rad: 0.3                # half-width of the yaw window (17 deg)
  initialpose_window_m: 1.1      # after /initialpose (rviz "2D Pose Estimate", within 1 m)
  initialpose_window_rad: 0.35
  yaw_step_rad: 0.0175           # 1 deg; the x, y step is the coarsest map cell (0.1 m)
  max_points: 300                # endpoints scored, evenly subsampled
  candidates: 4                  # best distinct poses refined by Gauss-Newton, best first ...
  sure_inlier_ratio: 0.8         # ... until one matches this fraction of its points
  min_interval_s: 0.25           # s, a search that found nothing is retried after this
# start_after_s: 0.0             # s ROS time, scans stamped earlier are dropped (experiments)

map_update:                      # mapping mode only
  distance_m: 0.1
  angle_rad: 0.05
  period_s: 2.0
  refresh_period_s: 0.0          # s, the matcher's view of the map (snapshots) rebuilt at most
                                 # this often (0: after each batch of queued updates; every
                                 # update's rays go in at once; 0.5 s stale failed matches)

velocity_filter:                 # velocity_filter.VelocityFilter (Singer manoeuvre model)
  maneuver_accel_std: 0.5        # m/s^2, RMS body acceleration (the path follower's cap)
  angular_maneuver_accel_std: 0.5  # rad/s^2
  maneuver_time_s: 0.6           # s, correlation time of the acceleration (one speed ramp)
  smoothing_lag_s: 0.16          # s, the smoothed twist is this far behind the newest pose
  gate_chi2: 25.0                # Mahalanobis gate on matched poses (3 dof)
  robust_chi2: 7.81              # above this (95 % of 3 dof) a pose's covariance is inflated
  max_rejections: 5              # refusals in a row after which the filter restarts at the pose
  max_gap_s: 1.0                 # s, a longer gap between poses restarts the pose (twist kept)
