# preflight (scripts/preflight): what a running Rob@Work 3 stack must show before it drives.
# Rates are the minimum over a ~duration_s window; the nominal ones are in the comments.
duration_s: 3.0                    # s wall
joint_states_topic: /joint_states  # every steering and drive joint of robot_description
topics:                            # [topic, minimum rate Hz]
  - [/joint_states, 40.0]                 # 50 Hz (cob's driver)
  - [/base_laser_front/scan, 20.0]        # 25 Hz (S300)
  - [/base_laser_rear/scan, 20.0]
  - [/scan_matcher/pose, 20.0]            # one per pair of scans
  - [/scan_matcher/velocity, 20.0]
  - [/localization/odom, 40.0]            # at the odometry's rate
  - [/base/surface_velocity, 40.0]        # 50 Hz (surface_velocity_estimator)
# PX4Flows [sensor frame id, its twist topic]: found on /diagnostics by their status name
# ("px4flow: PX4Flow optic_fl", whichever px4flow_node drives them); every firmware parameter the node sets
# (config/px4flow.yaml firmware_params) read back as set, from its /diagnostics; and the twist
# rate against the rate it configured (its "configured rate (Hz)", BFLOW_RATE), not a fixed
# number: the firmware sends on the first camera frame more than 1/BFLOW_RATE after its last
# message, so the rate is at most BFLOW_RATE (110 -> 100 Hz at 400 frames/s); quality-gated.
px4flow_sensors:
  - [optic_fl, /optic_fl/twist]
  - [optic_bl, /optic_bl/twist]
  - [optic_br, /optic_br/twist]
  - [optic_fr, /optic_fr/twist]
px4flow_rate_ratio: [0.8, 1.05]    # measured / configured rate
frames:                            # [parent, child]: tf must resolve each
  - [base_footprint, optic_fl]
  - [base_footprint, optic_bl]
  - [base_footprint, optic_br]
  - [base_footprint, optic_fr]
  - [base_footprint, base_laser_front_link]
  - [base_footprint, base_laser_rear_link]
  - [map, base_footprint]                 # scan matcher (map -> odom) and odometry (odom -> base)
# Controllers and tf parents (issue 11; config/cob/facts.yaml). launch/preflight.launch with
# cob:=true (the default, a real Rob@Work 3) loads config/cob/preflight.yaml, which sets them.
single_parent_frames: [base_footprint]   # one odometry parent (odom or odom_combined, not both)
