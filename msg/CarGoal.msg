# A goal relative to a tracked car, for the path follower (topic car_goal, or ~car_goal).
string car                         # a car id ("3") or "nearest" (the car nearest the robot)
float64 x                          # m, along the car's +x from its centre
float64 y                          # m, to its left
float64 yaw                        # rad, the robot's heading relative to the car's +x
