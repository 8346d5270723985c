# Optic-flow calibration (px4flow_node ~calibration_file; issue 11 item 5): per sensor the scale
# (effective focal length / focal_length_px: the flow reads `scale` times the truth) and the
# board's yaw about the optic frame's z axis (deg; the board's flow_x axis is optic +x turned
# by yaw_deg: 90 for a board mounted Y axis forward, as the PX4 docs do). Each px4flow_node
# corrects its twist by them: v = R(yaw_deg) v_measured / scale.
# This file is what bringup.launch loads (arg optic_calibration). `make calibrate` (the
# optic_calibration node beside the running stack, a drive on static floor) overwrites it with
# the robot's; until then: uncalibrated.
version: 1
sensors:
  optic_fl: {scale: 1.0, yaw_deg: 0.0}
  optic_bl: {scale: 1.0, yaw_deg: 0.0}
  optic_br: {scale: 1.0, yaw_deg: 0.0}
  optic_fr: {scale: 1.0, yaw_deg: 0.0}
