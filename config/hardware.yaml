# Real Rob@Work 3 (cob's ros_canopen driver under ros_control): a joint-group velocity controller
# over the eight joints takes the undercarriage controller's set-points through
# wheel_command_bridge.
# Loaded into the controller manager's namespace, /base (issue 11: cob_bringup's
# ros_control_base.launch loads the controller config into namespace `base`), by
# launch/cob_base.launch, which spawns it with joint_state_controller instead of cob's
# twist_controller and odometry_controller. wheel_command_bridge reads the joint order from it
# (~joints_param /base/wheel_velocity_controller/joints); its command topic is
# /base/wheel_velocity_controller/command. test/unit/test_cob_contract.py checks this file
# against config/cob/facts.yaml.
wheel_velocity_controller:
  type: velocity_controllers/JointGroupVelocityController
  # ros_canopen refuses to switch to a controller without it; 3 = CiA-402 profile velocity, the
  # value of raw3's velocity controllers (issue 11; reference undercarriage.md section 2.1)
  required_drive_mode: 3
  joints:
    - fl_caster_rotation_joint
    - fl_caster_r_wheel_joint
    - bl_caster_rotation_joint
    - bl_caster_r_wheel_joint
    - br_caster_rotation_joint
    - br_caster_r_wheel_joint
    - fr_caster_rotation_joint
    - fr_caster_r_wheel_joint
