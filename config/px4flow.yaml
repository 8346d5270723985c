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

# PX4Flow firmware parameters, set by PARAM_SET once the sensor's first frame arrives after
# every (re)connect and every sensor reboot: the board keeps them in RAM only and boots with
# BFLOW_RATE 10 Hz, USB_SEND_VIDEO 1 (a 64x64 image every 50 ms, ~90 kB/s per sensor over USB)
# and BFLOW_GYRO_COM 0. Each is confirmed by the PARAM_VALUE the firmware answers with (the
# read-back; /diagnostics "param NAME", WARN until all are confirmed). Writable firmware names
# only (sensing/px4flow_params.py has the firmware's table).
# BFLOW_RATE (Hz, (0, 400]): the firmware sends on the first camera frame (400 frames/s) MORE
# than 1/BFLOW_RATE after its last message, so the rate is 400/n for a whole number of frames
# n, and a BFLOW_RATE that divides 400 exactly (100: 4 frames of 2.5 ms = 10 ms, not > 10 ms)
# gets one frame more (80 Hz), or flips between the two with the clock's jitter. 110 asks for
# 9.09 ms, half-way between 3 and 4 frames: 100 Hz, steadily. 100 Hz rather than more: the
# UART (115200 baud) carries at most ~130 Hz of OPTICAL_FLOW + OPTICAL_FLOW_RAD (86 B a cycle),
# and each message still integrates 4 frames (RAD's flow is summed over the matched frames).
# USB_SEND_VIDEO 0: the image stream is only useful for focusing the lens (QGroundControl).
# BFLOW_GYRO_COM 0: no gyro compensation (on a flat floor the board does not tilt, and the
# firmware does not compensate yaw).
configure_firmware: true           # false: leave the sensor as it booted
firmware_params:
  BFLOW_RATE: 110.0                # Hz asked; 100 Hz sent (every 4th camera frame)
  USB_SEND_VIDEO: 0.0
  BFLOW_GYRO_COM: 0.0
# [ADVANCED] A PARAM_SET not confirmed within this long is sent again (the firmware reads its
# input once per second), s.
param_retry_s: 1.5
# [ADVANCED] Which message of each cycle is used: auto (OPTICAL_FLOW_RAD when the sensor sends
# it, with its own integration time; else OPTICAL_FLOW), rad, optical_flow. The other message
# of the cycle is a duplicate: counted and dropped.
flow_message: auto
# [ADVANCED] Window of the sensor-to-host clock filter (the least-delayed frame in it gives the
# offset), s. Messages are stamped at the middle of the interval they integrate. Short: a host
# clock that lagged for a moment (a loaded simulation's /clock) misplaces the stamps for at
# most this long; 2 s still holds ~200 frames at 100 Hz, enough for the least USB delay.
clock_window_s: 2.0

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
