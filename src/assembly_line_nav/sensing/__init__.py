"""The floor under the robot: PX4Flow MAVLink, flow to velocity, serial links, the surface
estimator (eq. 2b, Kalman filter, line state), the treadmill encoder.
"""
