"""Wheel odometry on a moving floor: eq. 3 of the paper, least squares, dead reckoning.

Each wheel's encoders (steering angle, drive rate) give its velocity relative to the floor
under it (:func:`swerve_kinematics.wheel_velocities_from_joints`). On a moving line that floor
moves, so the wheel's absolute velocity is rectified by the absolute surface velocity at its
contact point (eq. 3): ``v_rectified,i = v_encoder,i + v_surf,i`` (all in base_footprint). The
body twist is the weighted least-squares rigid motion of the four contact points, weights from
the encoder noise plus the surface velocity's variance (a wheel on the line whose surface
velocity is stale gets a large variance, so it barely counts). Poses are integrated with the
midpoint rule and carry a propagated covariance.

With ``surface`` omitted the result is the nominal encoder odometry, which is only right while
every wheel stands on static floor. Time is passed in; nothing here imports rospy.
"""
import math
from dataclasses import dataclass

import numpy as np

from assembly_line_nav.control.swerve_kinematics import (
    body_twist_from_wheel_velocities,
    twist_jacobian,
    wheel_velocities_from_joints,
)


@dataclass(frozen=True)
class SurfaceAtWheels:
    """Absolute floor velocity under each wheel (base_footprint), as the estimator reports it."""

    velocity: np.ndarray      # (N, 2) m/s
    variance: np.ndarray      # (N,) m^2/s^2, per axis
    on_line: np.ndarray       # (N,) bool
    stale: np.ndarray         # (N,) bool

    @classmethod
    def static_floor(cls, n):
        return cls(np.zeros((n, 2)), np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=bool))


@dataclass(frozen=True)
class TwistEstimate:
    twist: np.ndarray          # (3,) vx m/s, vy m/s, wz rad/s in base_footprint
    covariance: np.ndarray     # (3, 3)
    residual_rms: float        # m/s, disagreement of the wheels with a rigid motion
    rectified: bool            # eq. 3 applied with trustworthy surface data at every wheel


class WheelOdometry:
    """Body twist from the wheels (eq. 3) and its integration into an odom-frame pose.

    :param axes_xy: (N, 2) steering-axis positions in base_footprint (m), from the URDF.
    :param wheel_radius: m.
    :param encoder_velocity_std: std (m/s) of one wheel's velocity component from encoders.
    :param stale_surface_std: std (m/s) given to the surface velocity of a wheel on the line
        whose estimate is stale (no trustworthy measurement).
    """

    def __init__(self, axes_xy, wheel_radius, encoder_velocity_std=0.005,
                 stale_surface_std=0.5):
        self.axes = np.asarray(axes_xy, dtype=float).reshape(-1, 2)
        if not wheel_radius > 0:
            raise ValueError(f'wheel_radius must be > 0 m, got {wheel_radius}')
        if not encoder_velocity_std > 0 or not stale_surface_std > 0:
            raise ValueError('encoder_velocity_std and stale_surface_std must be > 0')
        self.radius = float(wheel_radius)
        self.enc_var = float(encoder_velocity_std) ** 2
        self.stale_var = float(stale_surface_std) ** 2
        self.a = twist_jacobian(self.axes)
        self.pose = np.zeros(3)
        self.covariance = np.zeros((3, 3))
        self.stamp = None
        self.last_twist = None
        self.distance = 0.0

    def wheel_velocities(self, steer_angles, drive_rates, surface=None):
        """Eq. 3: (N, 2) rectified wheel velocities and (N,) their variances."""
        v_enc = wheel_velocities_from_joints(steer_angles, drive_rates, self.radius)
        n = len(v_enc)
        if surface is None:
            return v_enc, np.full(n, self.enc_var)
        vs = np.asarray(surface.velocity, dtype=float).reshape(n, 2)
        var = np.asarray(surface.variance, dtype=float).reshape(n)
        untrusted = np.asarray(surface.stale, dtype=bool) & np.asarray(surface.on_line, dtype=bool)
        bad = ~np.all(np.isfinite(vs), axis=1) | ~np.isfinite(var)
        vs = np.where((untrusted | bad)[:, None], 0.0, vs)
        var = np.where(untrusted | bad, self.stale_var, np.maximum(var, 0.0))
        return v_enc + vs, self.enc_var + var

    def twist(self, steer_angles, drive_rates, surface=None):
        """Weighted least-squares body twist; ``surface`` None gives the nominal odometry."""
        v, var = self.wheel_velocities(steer_angles, drive_rates, surface)
        w = 1.0 / var
        twist, rms = body_twist_from_wheel_velocities(self.axes, v, weights=w)
        wa = self.a * np.repeat(w, 2)[:, None]
        info = self.a.T @ wa
        cov = np.linalg.inv(info)
        # residuals larger than the stated noise mean slip or scrub: inflate accordingly
        resid = (self.a @ twist - v.reshape(-1)) ** 2 * np.repeat(w, 2)
        dof = max(2 * len(v) - 3, 1)
        cov *= max(1.0, float(resid.sum()) / dof)
        rectified = surface is not None and not bool(
            np.any(np.asarray(surface.stale) & np.asarray(surface.on_line)))
        return TwistEstimate(twist=np.asarray(twist, dtype=float), covariance=cov,
                             residual_rms=rms, rectified=rectified)

    def reset(self, pose=(0.0, 0.0, 0.0), stamp=None):
        self.pose = np.array(pose, dtype=float)
        self.covariance = np.zeros((3, 3))
        self.stamp = stamp
        self.last_twist = None
        self.distance = 0.0

    def integrate(self, estimate, stamp):
        """Advance the pose to ``stamp`` (s) with the midpoint rule (mean of the previous and
        current twist, heading at mid-step). Returns the new pose (x, y, yaw) in odom."""
        stamp = float(stamp)
        if self.stamp is None or self.last_twist is None:
            self.stamp, self.last_twist = stamp, estimate
            return self.pose.copy()
        dt = stamp - self.stamp
        if dt <= 0:
            return self.pose.copy()
        t_mean = 0.5 * (self.last_twist.twist + estimate.twist)
        yaw_mid = self.pose[2] + 0.5 * t_mean[2] * dt
        c, s = math.cos(yaw_mid), math.sin(yaw_mid)
        dx = (c * t_mean[0] - s * t_mean[1]) * dt
        dy = (s * t_mean[0] + c * t_mean[1]) * dt
        f = np.array([[1.0, 0.0, -dy], [0.0, 1.0, dx], [0.0, 0.0, 1.0]])
        g = np.array([[c * dt, -s * dt, 0.0], [s * dt, c * dt, 0.0], [0.0, 0.0, dt]])
        self.covariance = f @ self.covariance @ f.T + g @ estimate.covariance @ g.T
        self.pose = self.pose + np.array([dx, dy, t_mean[2] * dt])
        self.pose[2] = (self.pose[2] + math.pi) % (2 * math.pi) - math.pi
        self.distance += math.hypot(dx, dy)
        self.stamp, self.last_twist = stamp, estimate
        return self.pose.copy()
