"""Kinematics of an N-wheel independently steered base (Rob@Work 3: four modules).

Conventions: body twist ``(vx, vy, wz)`` of base_footprint in m/s and rad/s (REP 103); wheel
steering angle ``psi`` from base +x, counter-clockwise, wrapped to [-pi, pi]; wheel drive rate
``theta_dot`` in rad/s, positive when the wheel rolls the base along ``psi``. Arrays are (N, ...)
in the order of the geometry's wheel names.
"""
import math

import numpy as np

from assembly_line_nav.common.se2 import wrap_angle

__all__ = ['body_twist_from_wheel_velocities', 'choose_steering', 'contact_velocities',
           'twist_jacobian', 'wheel_velocities_from_joints', 'wrap_angle']


def contact_velocities(axes_xy, twist):
    """Eq. 1 of the paper: velocity (N, 2) of each contact point for a body twist.

    v_x,i = vx - wz * y_i,  v_y,i = vy + wz * x_i.
    """
    vx, vy, wz = twist
    axes_xy = np.asarray(axes_xy, dtype=float)
    return np.stack([vx - wz * axes_xy[:, 1], vy + wz * axes_xy[:, 0]], axis=-1)


def twist_jacobian(axes_xy):
    """(2N, 3) matrix A with ``A @ (vx, vy, wz)`` = stacked contact velocities [vx0, vy0, ...]."""
    axes_xy = np.asarray(axes_xy, dtype=float)
    n = len(axes_xy)
    a = np.zeros((2 * n, 3))
    a[0::2, 0] = 1.0
    a[0::2, 2] = -axes_xy[:, 1]
    a[1::2, 1] = 1.0
    a[1::2, 2] = axes_xy[:, 0]
    return a


def body_twist_from_wheel_velocities(axes_xy, wheel_velocities_xy, weights=None):
    """Least-squares rigid-body twist (vx, vy, wz) from contact-point velocities (N, 2).

    ``weights`` (N,) down-weights wheels (0 drops a wheel). Returns the twist and the residual
    RMS (m/s), which measures how far the wheels disagree with a rigid motion (slip, scrub).
    """
    a = twist_jacobian(axes_xy)
    b = np.asarray(wheel_velocities_xy, dtype=float).reshape(-1)
    if weights is not None:
        w = np.repeat(np.sqrt(np.asarray(weights, dtype=float)), 2)
        a, b = a * w[:, None], b * w
    twist, *_ = np.linalg.lstsq(a, b, rcond=None)
    resid = a @ twist - b
    rms = float(np.sqrt(np.mean(resid ** 2))) if len(b) else 0.0
    return twist, rms


def wheel_velocities_from_joints(steer_angles, drive_rates, wheel_radius):
    """Velocity (N, 2) of each wheel relative to the floor under it, from its encoders."""
    steer_angles = np.asarray(steer_angles, dtype=float)
    speed = np.asarray(drive_rates, dtype=float) * wheel_radius
    return np.stack([speed * np.cos(steer_angles), speed * np.sin(steer_angles)], axis=-1)


def choose_steering(v_xy, measured_psi, previous_target_psi, weight_measured=0.6,
                    weight_previous=0.4):
    """Pick psi or psi + pi for each wheel velocity (N, 2), with the cob hysteresis.

    The candidate with the lower cost ``0.6 |wrap(c - measured)| + 0.4 |wrap(c - previous)|``
    wins (ties keep psi); the weight on the previous target stops wheels flipping back and forth
    near +-90 degrees. Returns ``(target_psi, sign)``: ``sign`` is +1 when the wheel drives along
    atan2(v), -1 when it is flipped and drives backwards.
    """
    v_xy = np.asarray(v_xy, dtype=float)
    psi1 = np.arctan2(v_xy[:, 1], v_xy[:, 0])
    psi2 = wrap_angle(psi1 + math.pi)

    def cost(c):
        return (weight_measured * np.abs(wrap_angle(c - measured_psi))
                + weight_previous * np.abs(wrap_angle(c - previous_target_psi)))

    flip = cost(psi2) < cost(psi1)
    target = np.where(flip, psi2, psi1)
    sign = np.where(flip, -1.0, 1.0)
    return wrap_angle(target), sign
