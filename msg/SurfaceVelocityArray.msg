# Absolute surface velocity under every wheel, for Algorithm 1 of the controller.
# header.stamp: time the estimate is valid for; header.frame_id: the robot frame (base_footprint).
std_msgs/Header header
WheelSurfaceVelocity[] wheels
