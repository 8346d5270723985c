# Absolute velocity of the floor surface at one wheel's contact point, expressed in the
# frame of the enclosing message's header (base_footprint).
string wheel                        # steering module name: fl, bl, br or fr
geometry_msgs/Vector3 velocity      # m/s; only x and y are used, z is 0
float64[4] covariance               # m^2/s^2, row-major 2x2 [xx, xy, yx, yy]
bool on_line                        # the contact point lies over the moving line (from the line map)
bool line_moving                    # the line under this wheel is sensed as moving
bool stale                          # no trustworthy measurement: the controller must stop safely
