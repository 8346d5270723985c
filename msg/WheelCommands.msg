# Per-wheel set-points from the undercarriage controller to the drive layer
# (simulator motor models or the hardware driver). One entry per steering module,
# in the order of steer_joint_names / drive_joint_names (cyclic: fl, bl, br, fr).
std_msgs/Header header
string[] steer_joint_names
string[] drive_joint_names
float64[] steer_target_position   # rad, wrapped to [-pi, pi], steering angle from base +x, CCW
float64[] steer_target_velocity   # rad/s, output of the steering loop
float64[] steer_target_error      # rad, wrap(target - measured)
float64[] drive_target_velocity   # rad/s, wheel spin rate (positive rolls the wheel along +psi)
