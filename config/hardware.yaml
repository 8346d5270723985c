# Real Rob@Work 3 (cob_canopen / ros_control): a joint-group velocity controller over the eight
# joints takes the undercarriage controller's set-points through wheel_command_bridge.
# bringup.launch loads this into the driver's namespace (/base/driver); spawn
# `wheel_velocity_controller` there instead of cob's twist_controller. wheel_command_bridge
# reads the joint order from it (~joints_param).
wheel_velocity_controller:
  type: velocity_controllers/JointGroupVelocityController
  joints:
    - fl_caster_rotation_joint
    - fl_caster_r_wheel_joint
    - bl_caster_rotation_joint
    - bl_caster_r_wheel_joint
    - br_caster_rotation_joint
    - br_caster_r_wheel_joint
    - fr_caster_rotation_joint
    - fr_caster_r_wheel_joint

