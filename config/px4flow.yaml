# Parameters shared by the four px4flow_node instances (launch/px4flow.launch loads this file
# into each; ~port and ~frame_id are set per sensor by the launch file). SI units; a missing key
# takes the default documented in src/assembly_line_nav/nodes/px4flow_node.py. Unknown keys, wrong
# types and out-of-range values stop the node at start-up (exit status 2).

# Serial link. USB CDC ignores the baud rate; the PX4Flow's UART (COMM_0) runs at 115200 8N1.
baud: 115200

# Metric scale: v = (flow / 10) * h / (focal_length_px * T).
# h is the fixed height of the sensor's optical centre above the floor: the height of the
# sensor's frame (~frame_id) above base_footprint in robot_description (the URDF is its only
# source; the sonar cannot read below 0.3 m and is not used). 1 mm of error is 0.54 % of scale.
# [ADVANCED] mount_height_m (m) overrides it for a sensor mounted off its described place; it
# has no default: leave it unset.
# Focal length in binned pixels: 16 mm lens / (6 um pixel x 4 binning) = 666.67 px.
# [ADVANCED] Instead, set focal_length_mm and pixel_size_um (binned pitch, 24 um), not both.
focal_length_px: 666.67

# Quality gate (0..255). The firmware reports 0 (10 of 25 tiles or fewer matched; flow forced
# to 0) or at least 112 in steps of ~10. Frames below this are counted and not published on
# `twist`; `opt_flow` carries every frame.
min_quality: 50

# Velocity noise (1 sigma per axis) at quality 255, m/s: velocity_sigma_mps, by default the
# paper's measurement sigma (surface_kalman.PAPER_MEASUREMENT_SIGMA_MPS, defined once there). The
# published variance is velocity_sigma_mps^2 * 255 / quality + deci-pixel quantisation.

# [ADVANCED] A frame covering more than this much sensor time is not used (after a long
# dropout the summed flow cannot be trusted), s.
max_period_s: 0.5
# [ADVANCED] Period T of each frame: "measured" = difference of consecutive time_usec;
# "smoothed" = their running mean, for firmware that stamps in whole milliseconds (2013:
# +-1 ms on an 8 ms period is +-12 % of velocity).
period_mode: measured

# Reconnection after unplugging: first retry after min, doubling up to max, s.
reconnect_backoff_min_s: 0.1
reconnect_backoff_max_s: 5.0
# Reopen a port that stays open but silent this long (wall time), s; 0 disables.
silence_timeout_s: 2.0
# Diagnostics WARN after this long without a flow frame (wall time), s.
stale_timeout_s: 0.5
# [ADVANCED] Accept MAVLink v2 frames too (the PX4Flow firmware sends v1 only).
accept_mavlink_v2: true
# [ADVANCED] Period of the /diagnostics report, s.
diagnostic_period: 1.0
