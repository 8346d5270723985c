"""A minimal swerve wheel driver for the simulator's own tests and benchmark (not the controller).

Twist (and optionally the surface velocity under each wheel, the paper's Algorithm 1) in, joint
rate targets out: P steering on the wrapped angle error with psi / psi + pi flipping, drive rate
equal to the wheel velocity's component along the measured heading. It lets the simulator be
exercised without the undercarriage controller; the real stack uses undercarriage_controller.
"""
import numpy as np

from assembly_line_nav.control.swerve_kinematics import (
    choose_steering,
    contact_velocities,
    wrap_angle,
)


class SimpleSwerveDrive:
    def __init__(self, geometry, steer_gain=15.0):
        self.geometry = geometry
        self.steer_gain = steer_gain
        self._previous = np.zeros(geometry.num_wheels)

    def rates(self, twist, steer_angles, surface_velocity=None):
        """(steer_rates, drive_rates) in rad/s for a body twist (vx, vy, wz).

        :param steer_angles: (N,) measured steering angles (rad)
        :param surface_velocity: (N, 2) floor velocity under each wheel in the base frame, or None
        """
        g = self.geometry
        v = contact_velocities(g.steer_axes_xy, twist)
        if surface_velocity is not None:
            v = v - np.asarray(surface_velocity)
        speed = np.hypot(v[:, 0], v[:, 1])
        moving = speed > 1e-6
        target, _ = choose_steering(v, steer_angles, self._previous)
        target = np.where(moving, target, steer_angles)
        self._previous = target
        err = wrap_angle(target - steer_angles)
        steer = np.clip(self.steer_gain * err, -g.steer_rate_limit, g.steer_rate_limit)
        along = v[:, 0] * np.cos(steer_angles) + v[:, 1] * np.sin(steer_angles)
        drive = np.where(moving, along / g.wheel_radius, 0.0)
        return steer, drive
