# Real Rob@Work 3 (cob_canopen / ros_control): a joint-group velocity controller over the eight
# joints takes the undercarriage controller's set-points through wheel_command_bridge.
# Load into the driver's namespace (/base/driver) and spawn `wheel_velocity_controller`
# instead of cob's twist_controller.
wheel_velocity_controller:
  type: velocity_controllers/JointGroupVelocityController
  joints: &wheel_joints
    - fl_caster_rotation_joint
    - fl_caster_r_wheel_joint
    - bl_caster_rotation_joint
    - bl_caster_r_wheel_joint
    - br_caster_rotation_joint
    - br_caster_r_wheel_joint
    - fr_caster_rotation_joint
    - fr_caster_r_wheel_joint

wheel_command_bridge:
  joints: *wheel_joints
  timeout_s: 0.2          # s, no wheel command for this long -> zero joint velocities
