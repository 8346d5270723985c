# preflight on a real Rob@Work 3 inside cob's bringup (loaded after config/preflight.yaml by
# launch/preflight.launch cob:=true). Facts: config/cob/facts.yaml (issue 11).
joint_states_topic: /base/joint_states   # the drivers' joint states (50 Hz)
controllers:
  namespace: /base                       # ros_canopen's controller manager
  running: [joint_state_controller, wheel_velocity_controller]   # launch/cob_base.launch
  not_running: [twist_controller, odometry_controller]          # cob's, spawned by its bringup
# each sensor's px4flow_node must apply the robot's optic calibration (make calibrate), not the identity
# config/optic_calibration.yaml ships with (issue 11 item 7)
px4flow_require_calibration: true
