# The cars tracked on the line, each predicted to header.stamp (header.frame_id: map).
std_msgs/Header header
Car[] cars
