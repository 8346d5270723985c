# The optic_calibration node (src/assembly_line_nav/nodes/optic_calibration.py; issue 11 item 5):
# records a short drive on STATIC floor, fits each PX4Flow's scale (effective focal length /
# focal_length_px) and board yaw against the robot's reference velocity, writes the calibration
# file the px4flow_node loads (~calibration_file). SI units. Unknown keys, wrong types and
# out-of-range values stop the node at start-up (exit status 2); a drive that cannot calibrate
# writes nothing and exits 1 with one line per sensor saying what to drive.

# The optic frames; the px4flow_node publishes <sensor>/twist for each.
sensors: [optic_fl, optic_bl, optic_br, optic_fr]

# The robot's velocity: the scan matcher's (TwistWithCovarianceStamped in base_frame) on the
# robot; in simulation /ground_truth/odom with reference_type odometry.
reference_topic: /scan_matcher/velocity
reference_type: twist          # twist | odometry (nav_msgs/Odometry, twist in its child frame)
base_frame: base_footprint

# Recording time from the first reference message, s (ROS time). The drive must move every
# sensor forward and sideways and turn the robot on the spot within it.
record_s: 40.0

# Where the result goes (launch/optic_calibration.launch sets it; config/optic_calibration.yaml
# is what bringup loads). The directory must exist.
# output_file: <required>

# Re-stamp each twist from the sensor's own clock (time_usec of <sensor>/opt_flow, the raw
# message px4flow_node publishes with the same stamp): steady where the node's stamp filter
# still moves while it settles.
use_sensor_clock: true

# The calibration the px4flow_node applied while recording ('' = none); the fit composes
# with it, so a robot can be re-calibrated with its old calibration loaded.
applied_calibration_file: ''

fit:
  # time lag of a sensor's stamp behind the middle of its integration interval on the
  # reference's clock, searched in [min, max] (a grid of 5 steps, then steps), s
  min_lag_s: -0.2
  max_lag_s: 0.3
  lag_step_s: 0.005
  # the lag searched again in windows of this length, s; 0: one lag for the drive (enough
  # with use_sensor_clock; without it, 8 s follows a stamp filter that is still settling: a
  # lag error on a turning robot biases the yaw)
  lag_window_s: 0.0
  # outliers: residual above outlier_k robust sigmas, in outlier_rounds refits; refuse when
  # more than max_outlier_fraction of the samples are outliers
  outlier_k: 4.0
  outlier_rounds: 4
  max_outlier_fraction: 0.2
  # excitation: samples per sensor, RMS flow along each sensor's weaker axis (m/s), RMS yaw
  # rate of the robot (rad/s)
  min_samples: 100
  min_axis_rms_mps: 0.05
  min_yaw_rate_rms_radps: 0.1
  # fit quality: residual RMS / flow RMS at most this; scale within [min_scale, max_scale]
  max_residual_ratio: 0.5
  min_scale: 0.5
  max_scale: 2.0

diagnostic_period_s: 1.0
