# Raw fields of a PX4Flow OPTICAL_FLOW (MAVLink id 100) message, for bags and debugging.
# header.stamp is the host receive time; header.frame_id the sensor frame (optic_xx).
std_msgs/Header header
uint64 time_usec            # sensor timestamp, microseconds
uint8 sensor_id
int16 flow_x                # deci-pixels (flow in pixels x 10), sensor x axis
int16 flow_y                # deci-pixels, sensor y axis
float32 flow_comp_m_x       # m/s as reported by the sensor (sonar-scaled; not used)
float32 flow_comp_m_y       # m/s
uint8 quality               # 0 (bad) .. 255 (best)
float32 ground_distance     # m, sonar; negative = unknown (not used: fixed mounting height)
