"""The robot's absolute velocity from matched poses: a constant-body-twist Kalman filter.

State ``(x, y, yaw)`` in map and the body twist ``(vx, vy, wz)`` in base_footprint (filterpy
``ExtendedKalmanFilter``), the twist driven by white acceleration noise; each matched pose is a
measurement with the matcher's covariance. A constant body twist follows a turn without lag
(a constant map-frame velocity would lag by v * wz). The velocity is reported in
base_footprint (REP 105 twist convention) with its covariance. Raw
differencing of 25 Hz poses is as noisy as the belt speed (4-5 cm/s RMS), hence the filter.

The filter's prediction is also the scan matcher's motion prior (``predict_pose``), so a robot
carried by the line is expected to keep moving even though its wheels stand still.

Time is passed in (seconds); nothing here imports rospy.
"""
import math

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


class _TwistEKF(ExtendedKalmanFilter):
    def predict_x(self, u=0):
        self.x = _move(self.x, u)


def _move(x, dt):
    x = x.copy()
    yaw_mid = x[2, 0] + 0.5 * x[5, 0] * dt
    c, s = math.cos(yaw_mid), math.sin(yaw_mid)
    x[0, 0] += (c * x[3, 0] - s * x[4, 0]) * dt
    x[1, 0] += (s * x[3, 0] + c * x[4, 0]) * dt
    x[2, 0] += x[5, 0] * dt
    return x


class VelocityFilter:
    """Constant-velocity filter over matched poses.

    :param accel_noise: white-acceleration spectral density, linear (m^2/s^3).
    :param angular_accel_noise: same for yaw (rad^2/s^3).
    :param gate_chi2: Mahalanobis gate (3 dof) above which a pose is refused as an outlier.
    :param max_rejections: consecutive refusals after which the filter restarts at the pose.
    :param max_gap_s: a gap between poses longer than this restarts the filter.
    :param maneuver_chi2: innovation (Mahalanobis^2, 3 dof) above which a step counts as a
        manoeuvre and gets ``maneuver_gain * (d2 / maneuver_chi2 - 1)`` times the process
        noise on top: quiet while the twist is steady, quick when it changes.
    """

    def __init__(self, accel_noise=0.005, angular_accel_noise=0.005, gate_chi2=25.0,
                 max_rejections=5, max_gap_s=1.0, initial_velocity_std=0.3,
                 maneuver_chi2=6.0, maneuver_gain=50.0):
        for name, v in (('accel_noise', accel_noise), ('angular_accel_noise', angular_accel_noise),
                        ('gate_chi2', gate_chi2), ('max_gap_s', max_gap_s),
                        ('initial_velocity_std', initial_velocity_std)):
            if not v > 0:
                raise ValueError(f'{name} must be > 0, got {v}')
        self.maneuver_chi2 = float(maneuver_chi2)
        self.maneuver_gain = float(maneuver_gain)
        self.maneuvers = 0
        self.q_lin = float(accel_noise)
        self.q_ang = float(angular_accel_noise)
        self.gate = float(gate_chi2)
        self.max_rejections = int(max_rejections)
        self.max_gap = float(max_gap_s)
        self.v0_std = float(initial_velocity_std)
        self.kf = _TwistEKF(dim_x=6, dim_z=3)
        self.stamp = None
        self.rejections = 0
        self.total_rejections = 0

    @property
    def initialised(self):
        return self.stamp is not None

    def reset(self, pose, stamp, covariance=None, velocity_body=None):
        """Restart at ``pose`` (x, y, yaw) with zero (or the given body) velocity."""
        self.kf.x = np.zeros((6, 1))
        self.kf.x[:3, 0] = pose
        if velocity_body is not None:
            self.kf.x[3:, 0] = velocity_body
        p = np.zeros((6, 6))
        p[:3, :3] = np.diag([0.01, 0.01, 0.01]) if covariance is None else covariance
        p[3:, 3:] = np.diag([self.v0_std ** 2, self.v0_std ** 2, self.v0_std ** 2])
        self.kf.P = p
        self.stamp = float(stamp)
        self.rejections = 0

    def _matrices(self, dt):
        x = self.kf.x[:, 0]
        yaw_mid = x[2] + 0.5 * x[5] * dt
        c, s = math.cos(yaw_mid), math.sin(yaw_mid)
        vxm = (c * x[3] - s * x[4]) * dt       # map-frame displacement
        vym = (s * x[3] + c * x[4]) * dt
        f = np.eye(6)
        f[0, 2], f[1, 2] = -vym, vxm
        f[0, 3], f[0, 4], f[1, 3], f[1, 4] = c * dt, -s * dt, s * dt, c * dt
        f[0, 5], f[1, 5] = -vym * dt / 2, vxm * dt / 2
        f[2, 5] = dt
        rot = np.array([[c, -s], [s, c]])
        q = np.zeros((6, 6))
        q[:2, :2] = np.eye(2) * self.q_lin * dt ** 3 / 3
        q[:2, 3:5] = rot * self.q_lin * dt ** 2 / 2
        q[3:5, :2] = q[:2, 3:5].T
        q[3:5, 3:5] = np.eye(2) * self.q_lin * dt
        q[2, 2] = self.q_ang * dt ** 3 / 3
        q[2, 5] = q[5, 2] = self.q_ang * dt ** 2 / 2
        q[5, 5] = self.q_ang * dt
        return f, q

    def predict_pose(self, stamp):
        """(pose (3,), covariance (3, 3)) predicted at ``stamp``, without changing the state."""
        dt = float(stamp) - self.stamp
        f, q = self._matrices(dt)
        x = _move(self.kf.x, dt)
        p = f @ self.kf.P @ f.T + q
        pose = x[:3, 0].copy()
        pose[2] = _wrap(pose[2])
        return pose, p[:3, :3]

    def update(self, pose, covariance, stamp):
        """Fuse a matched pose (x, y, yaw) with covariance (3, 3) taken at ``stamp``.

        Returns True if the pose was used, False if it was gated out (it restarts the filter
        after ``max_rejections`` refusals in a row). Poses older than the state are ignored.
        """
        pose = np.asarray(pose, dtype=float)
        if not self.initialised:
            self.reset(pose, stamp, covariance)
            return True
        dt = float(stamp) - self.stamp
        if dt < 0:
            return False
        if dt > self.max_gap:
            # a gap: restart the pose, keep the velocity (a carried robot keeps moving)
            self.reset(pose, stamp, covariance, velocity_body=self.kf.x[3:, 0].copy())
            return True
        self.kf.F, self.kf.Q = self._matrices(dt)
        self.kf.predict(u=dt)
        q = self.kf.Q
        self.stamp = float(stamp)
        z = pose.copy()
        z[2] = self.kf.x[2, 0] + _wrap(z[2] - self.kf.x[2, 0])
        r = np.asarray(covariance, dtype=float)
        innov = z - self.kf.x[:3, 0]
        s = self.kf.P[:3, :3] + r
        d2 = float(innov @ np.linalg.solve(s, innov))
        if self.maneuver_chi2 < d2 <= self.gate:
            # the pose left the constant-twist prediction: a manoeuvre. Give this step more
            # process noise (in proportion to the surprise) so that the twist follows quickly.
            self.maneuvers += 1
            self.kf.P = self.kf.P + q * self.maneuver_gain * (d2 / self.maneuver_chi2 - 1.0)
            s = self.kf.P[:3, :3] + r
            d2 = float(innov @ np.linalg.solve(s, innov))
        if d2 > self.gate:
            self.rejections += 1
            self.total_rejections += 1
            if self.rejections >= self.max_rejections:
                self.reset(pose, stamp, covariance)
                return True
            return False
        self.rejections = 0
        h = np.hstack([np.eye(3), np.zeros((3, 3))])
        self.kf.update(z.reshape(3, 1), HJacobian=lambda _x: h, Hx=lambda x: x[:3], R=r)
        self.kf.x[2, 0] = _wrap(self.kf.x[2, 0])
        return True

    def velocity_body(self):
        """(vx, vy, wz) in base_footprint and its 3x3 covariance."""
        return self.kf.x[3:, 0].copy(), self.kf.P[3:, 3:].copy()

    def velocity_map(self):
        """(vx, vy, wz) in map and its 3x3 covariance."""
        v, p = self.velocity_body()
        yaw = self.kf.x[2, 0]
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return rot @ v, rot @ p @ rot.T

    def pose(self):
        x = self.kf.x[:3, 0].copy()
        x[2] = _wrap(x[2])
        return x, self.kf.P[:3, :3].copy()
