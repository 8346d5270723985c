# One car tracked on the line (assembly_line_nav car_tracker), in the frame of Cars.header.
uint32 id                          # track id, kept while the car is tracked
geometry_msgs/Pose pose            # centre of the body's footprint; orientation: the car's +x
                                   # (its direction of travel along the line), yaw only
geometry_msgs/Vector3 size         # m: x length, y width (z 0: not measured)
geometry_msgs/Vector3 velocity     # x, y m/s of the centre in the frame of Cars.header; z yaw rate rad/s
float64[9] pose_covariance         # x, y, yaw rows (m^2, m rad, rad^2), row-major
float64[4] velocity_covariance     # vx, vy rows (m^2/s^2), row-major
float64[2] size_variance           # length, width (m^2)
time last_update                   # stamp of the scan that last updated it
uint32 hits                        # scans that updated it
