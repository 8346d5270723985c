# The belt's two long edges as estimated online (line_edge_estimator), in the frame of the
# map's line (config/worlds/*.yaml): "along" its direction of motion from its centre, "lateral"
# along its normal (left of the motion). header.frame_id is the map frame.
std_msgs/Header header
# The map's line the offsets refer to: centre (m, map), yaw (rad, map), length (m).
float64 line_center_x
float64 line_center_y
float64 line_yaw
float64 line_length
# Per edge, in this order: "left" (the map has it at +width/2), "right" (-width/2).
string[] names
float64[] offset_m         # lateral offset of the edge at along = 0, m
float64[] offset_sigma_m   # its standard deviation, m
float64[] slope            # change of the offset per metre along (the edge's yaw, small), m/m
float64[] slope_sigma      # m/m
float64[] offset_slope_cov # covariance of offset and slope, m
float64[] map_offset_m     # the map's offset (the prior), m
uint32[] observations      # floor/belt switches fused
uint32[] rejected          # switches the Mahalanobis gate refused
