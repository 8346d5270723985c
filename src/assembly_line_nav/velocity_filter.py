"""The robot's absolute velocity from matched poses: a constant-acceleration Kalman filter with a
fixed-lag smoother.

State (9, filterpy ``ExtendedKalmanFilter``): the pose ``(x, y, yaw)`` in map, the body twist
``(vx, vy, wz)`` in base_footprint and its rate ``(ax, ay, alpha)`` (the time derivative of the
body twist). The twist rate is driven by white jerk (the Wiener-process acceleration model of
Bar-Shalom, Li and Kirubarajan, *Estimation with Applications to Tracking and Navigation*,
6.3.3). Each matched pose is a measurement with the matcher's covariance.

Two outputs:

- the *filtered* state at the newest pose (``velocity_body``, ``predict_pose``): causal; its
  prediction is the scan matcher's motion prior, so a robot carried by the line is expected to
  keep moving although its wheels stand still;
- the *smoothed* twist (``smoothed_velocity``): a Rauch-Tung-Striebel pass over the poses of the
  last ``smoothing_lag_s``, i.e. the twist at a stamp that lies that much behind the newest pose,
  returned with that stamp. This is the velocity to publish (stamped at its own time).

Why: the path follower ramps its speed at a bounded acceleration and its corners change the body
twist by up to ~1 m/s^2 for a few tenths of a second. A constant-velocity model lags by
``a * tau`` through every ramp (tau ~ 0.1 s at 25 Hz poses: 5 cm/s at 0.5 m/s^2); a
constant-acceleration model follows a ramp, but from the past alone it only sees a change of
acceleration after several poses (the matcher's poses jitter by ~1 mm scan to scan), so a causal
estimate stays late at every kink and, turned up to react faster, noisy at standstill. Waiting
a few poses removes that dilemma: the smoother sees the kink from both sides. Its latency is
explicit in the stamp.

Jerk density: the acceleration may change by up to ``da`` within one pose period ``T``; for this
model Bar-Shalom's guideline is ``sqrt(q T)`` in [0.5, 1] ``da``. With the path follower's
acceleration cap da = 0.5 m/s^2 (and 0.5 rad/s^2), T = 0.04 s and the factor 0.5,
q = (0.25 m/s^2)^2 / 0.04 s = 1.56 m^2/s^5 (``jerk_noise``, ``angular_jerk_noise``).

A constant *body* twist follows a turn without lag (a constant map-frame velocity would lag by
v * wz); the twist rate also covers a holonomic robot that turns while driving straight (its
body velocity rotates at wz). Raw differencing of 25 Hz poses is as noisy as the belt speed
(4-5 cm/s RMS), hence the filter. Time is passed in (seconds); nothing here imports rospy.
"""
import math

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

DIM = 9
_POSE = slice(0, 3)
_TWIST = slice(3, 6)
_RATE = slice(6, 9)


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


class _TwistRateEKF(ExtendedKalmanFilter):
    def predict_x(self, u=0):
        self.x = _move(self.x, u)


def _midpoint(x, dt):
    """Heading and body velocity at the middle of a step of ``dt`` (the midpoint rule)."""
    yaw_mid = x[2, 0] + 0.5 * x[5, 0] * dt + 0.125 * x[8, 0] * dt * dt
    u = x[3:5, 0] + 0.5 * x[6:8, 0] * dt
    return yaw_mid, u


def _move(x, dt):
    """Propagate the state by ``dt`` s with a constant twist rate (body frame)."""
    yaw_mid, u = _midpoint(x, dt)
    c, s = math.cos(yaw_mid), math.sin(yaw_mid)
    x = x.copy()
    x[0, 0] += (c * u[0] - s * u[1]) * dt
    x[1, 0] += (s * u[0] + c * u[1]) * dt
    x[2, 0] += x[5, 0] * dt + 0.5 * x[8, 0] * dt * dt
    x[3:6, 0] += x[6:9, 0] * dt
    return x


def _jerk_block(q, dt):
    """Discrete covariance of (position, velocity, acceleration) under white jerk ``q``."""
    return q * np.array([[dt ** 5 / 20, dt ** 4 / 8, dt ** 3 / 6],
                         [dt ** 4 / 8, dt ** 3 / 3, dt ** 2 / 2],
                         [dt ** 3 / 6, dt ** 2 / 2, dt]])


def _positive(name, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ValueError(f'velocity_filter: {name} must be a finite number > 0, got {v!r}')
    return float(v)


class VelocityFilter:
    """Constant-body-acceleration filter over matched poses, with a fixed-lag smoother.

    :param jerk_noise: white-jerk spectral density of the linear body twist (m^2/s^5).
    :param angular_jerk_noise: same for yaw (rad^2/s^5).
    :param smoothing_lag_s: how far behind the newest pose :meth:`smoothed_velocity` estimates
        (s); 0 gives the filtered twist at the newest pose.
    :param gate_chi2: Mahalanobis gate (3 dof) above which a pose is refused as an outlier.
    :param max_rejections: consecutive refusals after which the filter restarts at the pose.
    :param max_gap_s: a gap between poses longer than this restarts the filter (the twist is
        kept, its rate zeroed).
    :param initial_velocity_std: std of the twist after a (re)start (m/s, rad/s).
    :param initial_accel_std: std of the twist rate after a (re)start (m/s^2, rad/s^2).
    """

    def __init__(self, jerk_noise=1.56, angular_jerk_noise=1.56, smoothing_lag_s=0.16,
                 gate_chi2=25.0, max_rejections=5, max_gap_s=1.0, initial_velocity_std=0.3,
                 initial_accel_std=0.5):
        self.q_lin = _positive('jerk_noise', jerk_noise)
        self.q_ang = _positive('angular_jerk_noise', angular_jerk_noise)
        self.gate = _positive('gate_chi2', gate_chi2)
        self.max_gap = _positive('max_gap_s', max_gap_s)
        self.v0_std = _positive('initial_velocity_std', initial_velocity_std)
        self.a0_std = _positive('initial_accel_std', initial_accel_std)
        if isinstance(smoothing_lag_s, bool) or not isinstance(smoothing_lag_s, (int, float)) \
                or not 0.0 <= smoothing_lag_s <= self.max_gap:
            raise ValueError('velocity_filter: smoothing_lag_s must be in [0, max_gap_s], got '
                             f'{smoothing_lag_s!r}')
        self.lag = float(smoothing_lag_s)
        if isinstance(max_rejections, bool) or not isinstance(max_rejections, int) \
                or max_rejections < 1:
            raise ValueError(f'velocity_filter: max_rejections must be an integer >= 1, got '
                             f'{max_rejections!r}')
        self.max_rejections = max_rejections
        self.kf = _TwistRateEKF(dim_x=DIM, dim_z=3)
        self._h = np.hstack([np.eye(3), np.zeros((3, DIM - 3))])
        # one entry per step since the last (re)start: (stamp, F into it, prior x, prior P,
        # posterior x, posterior P); the first entry has no F
        self._history = []
        self.stamp = None
        self.rejections = 0
        self.total_rejections = 0
        self.restarts = 0

    @property
    def initialised(self):
        return self.stamp is not None

    def reset(self, pose, stamp, covariance=None, velocity_body=None):
        """Restart at ``pose`` (x, y, yaw) with zero (or the given body) twist, zero twist rate."""
        self.kf.x = np.zeros((DIM, 1))
        self.kf.x[_POSE, 0] = pose
        if velocity_body is not None:
            self.kf.x[_TWIST, 0] = velocity_body
        p = np.zeros((DIM, DIM))
        p[_POSE, _POSE] = np.diag([0.01, 0.01, 0.01]) if covariance is None else covariance
        p[_TWIST, _TWIST] = np.eye(3) * self.v0_std ** 2
        p[_RATE, _RATE] = np.eye(3) * self.a0_std ** 2
        self.kf.P = p
        self.stamp = float(stamp)
        self.rejections = 0
        self._history = [(self.stamp, None, None, None, self.kf.x.copy(), p.copy())]

    def _matrices(self, dt):
        """Jacobian F of :func:`_move` and process noise Q for a step of ``dt``."""
        yaw_mid, u = _midpoint(self.kf.x, dt)
        c, s = math.cos(yaw_mid), math.sin(yaw_mid)
        rot = np.array([[c, -s], [s, c]])
        d_yaw = np.array([-(s * u[0] + c * u[1]) * dt,       # d(map displacement)/d(yaw_mid)
                          (c * u[0] - s * u[1]) * dt])
        f = np.eye(DIM)
        f[0:2, 2] = d_yaw
        f[0:2, 5] = d_yaw * dt / 2
        f[0:2, 8] = d_yaw * dt * dt / 8
        f[0:2, 3:5] = rot * dt
        f[0:2, 6:8] = rot * dt * dt / 2
        f[2, 5], f[2, 8] = dt, dt * dt / 2
        f[3, 6] = f[4, 7] = f[5, 8] = dt
        q = np.zeros((DIM, DIM))
        b = _jerk_block(self.q_lin, dt)
        # position is in map, velocity and rate in the body: rotate the cross terms
        q[0:2, 0:2] = np.eye(2) * b[0, 0]
        q[0:2, 3:5] = rot * b[0, 1]
        q[0:2, 6:8] = rot * b[0, 2]
        q[3:5, 3:5] = np.eye(2) * b[1, 1]
        q[3:5, 6:8] = np.eye(2) * b[1, 2]
        q[6:8, 6:8] = np.eye(2) * b[2, 2]
        q[3:5, 0:2] = q[0:2, 3:5].T
        q[6:8, 0:2] = q[0:2, 6:8].T
        q[6:8, 3:5] = q[3:5, 6:8].T
        yaw_idx = (2, 5, 8)
        q[np.ix_(yaw_idx, yaw_idx)] = _jerk_block(self.q_ang, dt)
        return f, q

    def predict_pose(self, stamp):
        """(pose (3,), covariance (3, 3)) predicted at ``stamp``, without changing the state."""
        dt = float(stamp) - self.stamp
        f, q = self._matrices(dt)
        x = _move(self.kf.x, dt)
        p = f @ self.kf.P @ f.T + q
        pose = x[_POSE, 0].copy()
        pose[2] = _wrap(pose[2])
        return pose, p[_POSE, _POSE]

    def update(self, pose, covariance, stamp):
        """Fuse a matched pose (x, y, yaw) with covariance (3, 3) taken at ``stamp``.

        Returns True if the pose was used, False if it was refused: not finite, older than the
        state, or gated out (the state is then carried to ``stamp`` by the model alone; the
        filter restarts at the pose after ``max_rejections`` refusals in a row).
        """
        pose = np.asarray(pose, dtype=float)
        r = np.asarray(covariance, dtype=float)
        if (pose.shape != (3,) or r.shape != (3, 3) or not np.all(np.isfinite(pose))
                or not np.all(np.isfinite(r))):
            return False
        if not self.initialised:
            self.reset(pose, stamp, r)
            return True
        dt = float(stamp) - self.stamp
        if dt < 0:
            return False
        if dt > self.max_gap:
            # a gap: restart the pose, keep the twist (a carried robot keeps moving)
            self.restarts += 1
            self.reset(pose, stamp, r, velocity_body=self.kf.x[_TWIST, 0].copy())
            return True
        f, self.kf.Q = self._matrices(dt)
        self.kf.F = f
        self.kf.predict(u=dt)
        self.stamp = float(stamp)
        prior = (self.kf.x.copy(), self.kf.P.copy())
        z = pose.copy()
        z[2] = self.kf.x[2, 0] + _wrap(z[2] - self.kf.x[2, 0])
        innov = z - self.kf.x[_POSE, 0]
        d2 = float(innov @ np.linalg.solve(self.kf.P[_POSE, _POSE] + r, innov))
        used = d2 <= self.gate
        if used:
            self.rejections = 0
            self.kf.update(z.reshape(3, 1), HJacobian=lambda _x: self._h, Hx=lambda x: x[_POSE],
                           R=r)
            self.kf.x[2, 0] = _wrap(self.kf.x[2, 0])
        else:
            self.rejections += 1
            self.total_rejections += 1
            if self.rejections >= self.max_rejections:
                self.restarts += 1
                self.reset(pose, stamp, r)
                return True
        self._history.append((self.stamp, f, *prior, self.kf.x.copy(), self.kf.P.copy()))
        self._trim_history()
        return used

    def _trim_history(self):
        """Keep the newest entry at or before ``stamp - lag`` and everything after it."""
        cutoff = self.stamp - self.lag
        first = 0
        for k, entry in enumerate(self._history):
            if entry[0] <= cutoff + 1e-9:
                first = k
        del self._history[:first]

    def velocity_body(self):
        """(vx, vy, wz) in base_footprint at the newest pose (filtered) and its 3x3 covariance."""
        return self.kf.x[_TWIST, 0].copy(), self.kf.P[_TWIST, _TWIST].copy()

    def acceleration_body(self):
        """(ax, ay, alpha), the rate of the body twist (filtered), and its 3x3 covariance."""
        return self.kf.x[_RATE, 0].copy(), self.kf.P[_RATE, _RATE].copy()

    def smoothed_velocity(self):
        """(stamp, (vx, vy, wz) in base_footprint, 3x3 covariance) smoothed over the poses up to
        the newest: at the newest pose stamp at least ``smoothing_lag_s`` behind it (after a
        (re)start, the oldest pose since). None before the first pose."""
        if not self._history:
            return None
        hist = self._history
        xs, ps = hist[-1][4], hist[-1][5]
        for k in range(len(hist) - 1, 0, -1):
            _, f, x_prior, p_prior, _, _ = hist[k]
            x_post, p_post = hist[k - 1][4], hist[k - 1][5]
            gain = np.linalg.solve(p_prior, f @ p_post).T        # P_post F^T P_prior^-1
            d = xs - x_prior
            d[2, 0] = _wrap(d[2, 0])
            xs = x_post + gain @ d
            ps = p_post + gain @ (ps - p_prior) @ gain.T
        ps = 0.5 * (ps + ps.T)
        return hist[0][0], xs[_TWIST, 0].copy(), ps[_TWIST, _TWIST].copy()

    def velocity_map(self):
        """(vx, vy, wz) in map at the newest pose (filtered) and its 3x3 covariance."""
        v, p = self.velocity_body()
        yaw = self.kf.x[2, 0]
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return rot @ v, rot @ p @ rot.T

    def pose(self):
        x = self.kf.x[_POSE, 0].copy()
        x[2] = _wrap(x[2])
        return x, self.kf.P[_POSE, _POSE].copy()
