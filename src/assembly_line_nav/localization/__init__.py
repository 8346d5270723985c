"""Where the robot is: scan matching on both S300s, velocity from matched poses, eq. 3 odometry,
fusion.
"""
