# What cob's raw3 bringup (cob_robots, cob_bringup, cob_control, ros_canopen) does, as data.
# cob and ros_canopen are not installable here; these facts are the contract our launch/config
# is tested against (test/unit/test_cob_contract.py) and the stand-ins of
# test/rostest/cob_bringup.test are written from (test/rostest/standin_cob_base).
# Every entry cites its source: "issue 11" (issues show 11, checked upstream) or "ref"
# (/work/shared/reference/undercarriage.md, section given). Nothing here is from elsewhere;
# `assumptions:` at the end lists what we had to assume and must be checked on the robot.

controller_manager:
  namespace: /base                  # issue 11 "Controller namespace": ros_canopen's controller
                                    # manager lives in /base; ref 2.1 "ros_control, namespace /base"
  config_namespace: /base           # issue 11: ros_control_base.launch loads the controller
                                    # config into namespace `base`
  spawned_by_cob: [joint_state_controller, twist_controller, odometry_controller]
                                    # issue 11 "Two controllers on one topic"; ref 2.1 (hard-coded)
  required_drive_mode_velocity: 3   # issue 11 "Drive mode": ros_canopen refuses to switch to a
                                    # controller without required_drive_mode; raw3 velocity
                                    # controllers use 3; ref 2.1 (3 = CiA-402 profile velocity)
  must_not_run: [twist_controller, odometry_controller]
                                    # issue 11 Deliver 1: "cob's twist and odometry controllers
                                    # never run"

topics:
  twist_command:                    # issue 11; ref 2.1 "Twist in"
    name: /base/twist_controller/command
    type: geometry_msgs/Twist
  cob_wheel_commands:               # issue 11; ref 2.1 "Debug out"
    name: /base/twist_controller/wheel_commands
    type: cob_base_controller_utils/WheelCommands
  cob_odometry:                     # ref 2.1 "Odometry out"
    name: /base/odometry_controller/odometry
    type: nav_msgs/Odometry
  driver_joint_states:              # issue 11 "Joint states": the drivers publish
    name: /base/joint_states        # /base/joint_states at 50 Hz
    rate_hz: 50.0
  merged_joint_states:              # issue 11: /joint_states is a 100 Hz merge
    name: /joint_states
    rate_hz: 100.0

tf:
  cob_odometry_parent: odom_combined  # issue 11 "tf"; ref 2.1 (raw3 uses odom_combined)
  base_frame: base_footprint          # issue 11 "tf"; ref 3 "Frames"
  base_link: base_link                # ref 3: base_footprint -> base_link (fixed, identity)
  lasers: [base_laser_front_link, base_laser_rear_link]   # ref 3 "Frames"

robot_description:
  state_publisher_node: /robot_state_publisher  # issue 11 "robot_description": cob's bringup
                                    # already runs /robot_state_publisher with the whole URDF
  base_link_collision: mesh         # issue 11: base_link's collision is a mesh
  has_optic_frames: false           # issue 11: no optic frames

# cob_base_controller_utils halt_detector, where the robot's bringup runs it (issue 11,
# "halt_detector"; ref 2.4 "cob_halt_detector"). It runs in /base: its names are relative
# (driver/halt, twist_controller/command).
halt_detector:
  reads:
    twist: twist_controller/command          # issue 11
    wheel_commands: twist_controller/wheel_commands   # issue 11; ref 2.4
  calls:
    halt: driver/halt                        # issue 11; ref 2.4
    recover: driver/recover                  # issue 11; ref 2.4
    switch: controller_manager/switch_controller   # ref 2.4
  switches_on_after_recover: [joint_state_controller, twist_controller]   # issue 11
  # stop rule (issue 11): halt once no twist on twist_controller/command has had a component
  # above stop_threshold for stop_timeout; a twist above the threshold then recovers.
  stop_threshold: 0.001                      # issue 11 (raw3's configuration)
  stop_timeout_s: 10.0                       # issue 11; ref 2.4 (stop_timeout 10 s)
  # stuck rule (issue 11): halt when a wheel's steer_target_error on wheel_commands stays above
  # stuck_threshold; raw3: 0.1745 rad for 2.0 s (ref 2.4)
  stuck_threshold_rad: 0.1745
  stuck_time_s: 2.0                          # ref 2.4
  recover_after_s: 3.0                       # ref 2.4 ("recover after 3 s")

# Not stated in issue 11 or the reference: assumptions of our design and stand-ins, to be checked
# on the robot before relying on them.
assumptions:
  - driver/halt and driver/recover are std_srvs/Trigger services (our stand_still_halt node and
    the stand-in driver use that type)
  - the halt_detector is disabled by its own thresholds (stop_timeout and stuck_threshold beyond
    reach, config/cob/halt_detector_off.yaml), or not started by the robot's bringup
  - the halt_detector only recovers (and switches on cob's twist_controller) after it halted
  - the controller manager's services follow controller_manager_msgs (load_controller name ->
    ok; switch_controller start/stop lists, strictness; list_controllers name/state/type); the
    stand-in uses our own definitions of them (ros/controller_services.py) because
    controller_manager_msgs is not installable here
  - the spawner of cob_base.launch is controller_manager's `spawner` (loads, then switches on)
