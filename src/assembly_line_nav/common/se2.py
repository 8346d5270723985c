"""Planar rigid-body helpers shared by every part: angles, yaw <-> quaternion, 2-D rotations.

Quaternions are (x, y, z, w), the order of geometry_msgs/Quaternion and tf2. Angles in rad.
"""
import math

import numpy as np


def wrap_angle(angle):
    """Angle(s) wrapped to [-pi, pi); a float for a float, an array for an array."""
    wrapped = (np.asarray(angle, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi
    return float(wrapped) if wrapped.ndim == 0 else wrapped


def interpolate_pose(p0, p1, a):
    """The pose ``a`` of the way from ``p0`` to ``p1`` (x, y, yaw), an array (3,): position
    linear, yaw along the shorter way round (tf interpolates a planar rotation so)."""
    dyaw = wrap_angle(p1[2] - p0[2])
    return np.array([p0[0] + a * (p1[0] - p0[0]), p0[1] + a * (p1[1] - p0[1]),
                     wrap_angle(p0[2] + a * dyaw)])


def yaw_from_quaternion(x, y, z, w):
    """Yaw (rad) of a quaternion: the rotation about z of its heading (roll/pitch ignored)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quaternion_from_yaw(yaw):
    """(x, y, z, w) of a rotation by ``yaw`` about z."""
    return 0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw)


def rotation_2d(yaw):
    """2x2 rotation matrix of ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s], [s, c]])


def quaternion_matrix(x, y, z, w):
    """3x3 rotation matrix of a quaternion, normalised first; ValueError if zero or not finite."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if not (math.isfinite(n) and n > 1e-9):
        raise ValueError('quaternion is zero or not finite')
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


#: Rows/columns of x, y and yaw in a ROS 6x6 (x, y, z, roll, pitch, yaw) covariance.
PLANAR_INDICES = (0, 1, 5)
#: Variance given to z, roll and pitch, which a planar estimate does not observe (small, so
#: that consumers treat the robot as planar; not zero, so that the matrix stays invertible).
UNOBSERVED_VARIANCE = 1e-6


def planar_covariance_6x6(cov3):
    """Row-major 36 floats of the 6x6 covariance of a planar (x, y, yaw) 3x3 covariance."""
    c = np.diag([0.0, 0.0, UNOBSERVED_VARIANCE, UNOBSERVED_VARIANCE, UNOBSERVED_VARIANCE, 0.0])
    c[np.ix_(PLANAR_INDICES, PLANAR_INDICES)] = np.asarray(cov3, dtype=float)
    return c.reshape(-1).tolist()


def planar_covariance_3x3(cov36):
    """The (x, y, yaw) 3x3 block of a row-major 36-float ROS covariance."""
    c = np.asarray(cov36, dtype=float).reshape(6, 6)
    return c[np.ix_(PLANAR_INDICES, PLANAR_INDICES)].copy()
