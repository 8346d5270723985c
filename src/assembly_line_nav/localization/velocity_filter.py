"""The robot's absolute velocity from matched poses: a manoeuvring-target Kalman filter with a
fixed-lag smoother.

State (9): the pose ``(x, y, yaw)`` in map, the body twist ``(vx, vy, wz)`` in base_footprint and
its rate ``(ax, ay, alpha)`` (the time derivative of the body twist). The twist rate is a
manoeuvre acceleration of Singer's model (R. A. Singer, "Estimating optimal tracking filter
performance for manned maneuvering targets", IEEE Trans. AES 6(4), 1970): a first-order
Gauss-Markov process with RMS ``maneuver_accel_std`` and correlation time ``maneuver_time_s``.
Over one pose period it acts as white jerk (a constant-acceleration model that follows a speed
ramp without lag); over a gap in the poses the acceleration decays, so the prediction falls back
to constant velocity instead of extrapolating a ramp. Each matched pose is a measurement with the
matcher's covariance (an extended Kalman filter; the process noise by Van Loan's method).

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

Defaults: the RMS manoeuvre acceleration is the path follower's acceleration cap, 0.5 m/s^2
(0.5 rad/s^2 for yaw), held for about the duration of one of its speed ramps, 0.6 s
(0.3 m/s at 0.5 m/s^2); the equivalent white-jerk density over a pose period,
2 sigma^2 / tau = 0.83 m^2/s^5, is within Bar-Shalom's guideline for a constant-acceleration
filter (sqrt(q T) of 0.5 to 1 times the acceleration change per period T = 0.04 s).

A constant *body* twist follows a turn without lag (a constant map-frame velocity would lag by
v * wz); the twist rate also covers a holonomic robot that turns while driving straight (its
body velocity rotates at wz). Raw differencing of 25 Hz poses is as noisy as the belt speed
(4-5 cm/s RMS), hence the filter. Time is passed in (seconds); nothing here imports rospy.
"""
import math

import numpy as np
from scipy.linalg import expm

DIM = 9
_POSE = slice(0, 3)
_TWIST = slice(3, 6)
_RATE = slice(6, 9)
_IDENTITY = np.eye(DIM)
_IDENTITY.setflags(write=False)


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def inverse_3x3(m):
    """Inverse of a 3x3 matrix by its adjugate in Python floats (numpy.linalg's per-call cost
    is several times that of the arithmetic at this size); numpy.linalg.inv's when the
    determinant is not a normal number (it raises on a singular matrix, as numpy does)."""
    (a, b, c), (d, e, f), (g, h, i) = m.tolist()
    co0, co1, co2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * co0 + b * co1 + c * co2
    if not (math.isfinite(det) and abs(det) > 1e-300):
        return np.linalg.inv(m)
    k = 1.0 / det
    return np.array(((co0 * k, (c * h - b * i) * k, (b * f - c * e) * k),
                     (co1 * k, (a * i - c * g) * k, (c * d - a * f) * k),
                     (co2 * k, (b * g - a * h) * k, (a * e - b * d) * k)))


def _gains(alpha, dt):
    """Singer-model integrals over ``dt``: decay of the acceleration, its effect on the
    velocity and on the position (dt^2 / 2 for a persistent acceleration)."""
    e = math.exp(-alpha * dt)
    g1 = (1.0 - e) / alpha
    g2 = (dt - g1) / alpha
    return e, g1, g2


def _step(x, dt, alpha):
    """The motion of a step of ``dt`` s from the state ``x`` (9,): (predicted state (9,),
    heading (cos, sin) at the step's midpoint, the two rows of the Jacobian of the map
    position). The body twist plus a decaying twist rate; the map displacement by the
    midpoint rule. In Python floats (numpy's per-call cost is most of a 9-vector's work)."""
    x0, x1, x2, x3, x4, x5, x6, x7, x8 = x.tolist()
    e, g1, g2 = _gains(alpha, dt)
    g2_half = _gains(alpha, 0.5 * dt)[2]
    yaw_mid = x2 + 0.5 * x5 * dt + x8 * g2_half
    c, s = math.cos(yaw_mid), math.sin(yaw_mid)
    u0, u1 = x3 * dt + x6 * g2, x4 * dt + x7 * g2          # body displacement
    moved = np.array((x0 + (c * u0 - s * u1), x1 + (s * u0 + c * u1), x2 + (x5 * dt + x8 * g2),
                      x3 + x6 * g1, x4 + x7 * g1, x5 + x8 * g1, x6 * e, x7 * e, x8 * e))
    dy0, dy1 = -(s * u0 + c * u1), c * u0 - s * u1          # d(map displacement)/d(yaw)
    rows = ((1.0, 0.0, dy0, c * dt, -s * dt, dy0 * dt / 2, c * g2, -s * g2, dy0 * g2_half),
            (0.0, 1.0, dy1, s * dt, c * dt, dy1 * dt / 2, s * g2, c * g2, dy1 * g2_half))
    return moved, (c, s), rows


def _axis_noise(alpha, sigma, dt):
    """Discrete process noise of (position, velocity, acceleration) of one axis of Singer's
    model (acceleration RMS ``sigma``, decay rate ``alpha``), by Van Loan's method."""
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -alpha]])
    qc = np.zeros((3, 3))
    qc[2, 2] = 2.0 * alpha * sigma ** 2
    m = np.zeros((6, 6))
    m[:3, :3], m[:3, 3:], m[3:, 3:] = -a, qc, a.T
    v = expm(m * dt)
    phi = v[3:, 3:].T
    q = phi @ v[:3, 3:]
    return 0.5 * (q + q.T)


def _positive(name, v):
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
        raise ValueError(f'velocity_filter: {name} must be a finite number > 0, got {v!r}')
    return float(v)


class VelocityFilter:
    """Manoeuvring-target filter over matched poses, with a fixed-lag smoother.

    :param maneuver_accel_std: RMS of the body twist rate, linear (m/s^2).
    :param angular_maneuver_accel_std: same for yaw (rad/s^2).
    :param maneuver_time_s: correlation time of the twist rate (s).
    :param smoothing_lag_s: how far behind the newest pose :meth:`smoothed_velocity` estimates
        (s); 0 gives the filtered twist at the newest pose.
    :param gate_chi2: Mahalanobis gate (3 dof) above which a pose is refused as an outlier.
    :param robust_chi2: Mahalanobis bound (3 dof; default its 95 % quantile) above which a pose
        is taken with its covariance inflated by ``d2 / robust_chi2`` (Huber): a pose that a
        partial match (one scanner, a car in view) put off by a centimetre moves the twist
        little, and the smoother recovers it if the next poses agree.
    :param max_rejections: consecutive refusals after which the filter restarts at the pose.
    :param max_gap_s: a gap between poses longer than this restarts the filter (the twist is
        kept, its rate zeroed).
    :param initial_velocity_std: std of the twist after a (re)start (m/s, rad/s).
    """

    def __init__(self, maneuver_accel_std=0.5, angular_maneuver_accel_std=0.5,
                 maneuver_time_s=0.6, smoothing_lag_s=0.16, gate_chi2=25.0, max_rejections=5,
                 max_gap_s=1.0, initial_velocity_std=0.3, robust_chi2=7.81):
        self.sigma_lin = _positive('maneuver_accel_std', maneuver_accel_std)
        self.sigma_ang = _positive('angular_maneuver_accel_std', angular_maneuver_accel_std)
        self.alpha = 1.0 / _positive('maneuver_time_s', maneuver_time_s)
        self.gate = _positive('gate_chi2', gate_chi2)
        self.robust = _positive('robust_chi2', robust_chi2)
        self.max_gap = _positive('max_gap_s', max_gap_s)
        self.v0_std = _positive('initial_velocity_std', initial_velocity_std)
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
        self.x = np.zeros(DIM)
        self.P = np.eye(DIM)
        self._noise_cache = {}
        self._template_cache = {}
        self._prediction = None       # (dt, x, P, F) of the last _predict of this state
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
        """Restart at ``pose`` (x, y, yaw). Without ``velocity_body`` the twist restarts at zero
        (std ``initial_velocity_std``) and its rate at zero with its stationary spread. With it
        (the twist carried over a gap or an odometry prior), the twist and its rate are the
        model's prediction at ``stamp`` with the predicted covariance, so that a restart does
        not make the twist suddenly free to follow the next poses' noise."""
        stamp = float(stamp)
        x = np.zeros(DIM)
        p = np.zeros((DIM, DIM))
        if velocity_body is not None and self.initialised and stamp >= self.stamp:
            x_pred, p_pred, _ = self._predict(stamp - self.stamp)
            x[3:], p[3:, 3:] = x_pred[3:], p_pred[3:, 3:]
            x[_TWIST] = velocity_body
        else:
            if velocity_body is not None:
                x[_TWIST] = velocity_body
            p[_TWIST, _TWIST] = np.eye(3) * self.v0_std ** 2
            p[_RATE, _RATE] = np.diag([self.sigma_lin ** 2] * 2 + [self.sigma_ang ** 2])
        x[_POSE] = pose
        p[_POSE, _POSE] = np.diag([0.01, 0.01, 0.01]) if covariance is None else covariance
        self.x, self.P = x, p
        self.stamp = stamp
        self.rejections = 0
        self._prediction = None
        self._history = [(self.stamp, None, None, None, self.x.copy(), p.copy(), None)]

    def _body_noise(self, dt):
        """Process noise Q (9, 9) of a step of ``dt`` with the position block in the body
        frame at the step's mid-heading (:meth:`_transition` rotates it into map); cached per
        dt (the scans come at a few fixed periods)."""
        key = round(dt, 6)
        if key not in self._noise_cache:
            if len(self._noise_cache) > 64:
                self._noise_cache.clear()
            b = _axis_noise(self.alpha, self.sigma_lin, dt)
            ba = _axis_noise(self.alpha, self.sigma_ang, dt)
            q = np.zeros((DIM, DIM))
            for i in range(3):                 # (position, twist, rate) of each axis
                for j in range(3):
                    q[3 * i, 3 * j] = q[3 * i + 1, 3 * j + 1] = b[i, j]     # x and y
                    q[3 * i + 2, 3 * j + 2] = ba[i, j]                      # yaw
            q.setflags(write=False)
            self._noise_cache[key] = q
        return self._noise_cache[key]

    def _jacobian_template(self, dt):
        """F (9, 9) of a step of ``dt`` with the rows that depend on dt alone (heading, twist
        and rate; the position rows are the identity's), cached per dt itself (stamps from one
        clock repeat a few periods exactly)."""
        f = self._template_cache.get(dt)
        if f is None:
            if len(self._template_cache) > 64:
                self._template_cache.clear()
            e, g1, g2 = _gains(self.alpha, dt)
            f = np.eye(DIM)
            f[2, 5], f[2, 8] = dt, g2
            f[3, 6] = f[4, 7] = f[5, 8] = g1
            f[6, 6] = f[7, 7] = f[8, 8] = e
            f.setflags(write=False)
            self._template_cache[dt] = f
        return f

    def _transition(self, dt):
        """(predicted state, its Jacobian F (:func:`_step`), process noise Q) of a step of
        ``dt``."""
        x, (c, s), rows = _step(self.x, dt, self.alpha)
        f = self._jacobian_template(dt).copy()
        f[0:2] = rows
        # position is in map, velocity and rate in the body: rotate the position rows and
        # columns (its own block is isotropic, the cross terms turn with the heading)
        rot = np.array(((c, -s), (s, c)))
        q = self._body_noise(dt).copy()
        q[0:2] = rot @ q[0:2]
        q[:, 0:2] = q[:, 0:2] @ rot.T
        return x, f, q

    def _predict(self, dt):
        """(x, P, F) predicted ``dt`` ahead of the state; the last one is kept, since a match
        asks for its prior and then updates at the same stamp."""
        cached = self._prediction
        if cached is not None and cached[0] == dt:
            return cached[1].copy(), cached[2].copy(), cached[3]
        x, p, f = self._fresh_prediction(dt)
        self._prediction = (dt, x, p, f)
        return x.copy(), p.copy(), f

    def _fresh_prediction(self, dt):
        """(x, P, F) of a step of ``dt`` from the state, computed (no cache)."""
        x, f, q = self._transition(dt)
        return x, f @ self.P @ f.T + q, f

    def _take_prediction(self, dt):
        """:meth:`_predict` for the update that consumes it: the kept arrays themselves (the
        update drops them from the cache and owns them)."""
        cached = self._prediction
        if cached is not None and cached[0] == dt:
            self._prediction = None
            return cached[1], cached[2], cached[3]
        return self._fresh_prediction(dt)

    def predict_pose(self, stamp):
        """(pose (3,), covariance (3, 3)) predicted at ``stamp``, without changing the state."""
        x, p, _ = self._predict(float(stamp) - self.stamp)
        pose = x[_POSE].copy()
        pose[2] = _wrap(pose[2])
        return pose, p[_POSE, _POSE].copy()

    def update(self, pose, covariance, stamp):
        """Fuse a matched pose (x, y, yaw) with covariance (3, 3) taken at ``stamp``.

        Returns True if the pose was used, False if it was refused: not finite, older than the
        state, or gated out (the state is then carried to ``stamp`` by the model alone; the
        filter restarts at the pose after ``max_rejections`` refusals in a row).
        """
        pose = np.asarray(pose, dtype=float)
        r = np.asarray(covariance, dtype=float)
        if (pose.shape != (3,) or r.shape != (3, 3) or not np.isfinite(pose).all()
                or not np.isfinite(r).all()):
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
            self.reset(pose, stamp, r, velocity_body=self.x[_TWIST].copy())
            return True
        x, p, f = self._take_prediction(dt)
        self.stamp = float(stamp)
        innov = pose - x[_POSE]
        innov[2] = _wrap(innov[2])
        p_pose = p[_POSE, _POSE]
        s_inv = inverse_3x3(p_pose + r)
        d2 = float(innov @ s_inv @ innov)
        used = d2 <= self.gate
        if used:
            self.rejections = 0
            if d2 > self.robust:
                # Huber: beyond the robust bound the pose counts with its influence capped
                r = r * (d2 / self.robust)
                s_inv = inverse_3x3(p_pose + r)
            gain = (s_inv @ p[_POSE, :]).T                     # P H^T S^-1
            x_post = x + gain @ innov
            x_post[2] = _wrap(x_post[2])
            ikh = _IDENTITY.copy()
            ikh[:, _POSE] -= gain
            p_post = ikh @ p @ ikh.T + gain @ r @ gain.T       # Joseph form
        else:
            self.rejections += 1
            self.total_rejections += 1
            if self.rejections >= self.max_rejections:
                self.restarts += 1
                self.reset(pose, stamp, r)
                return True
            x_post, p_post = x.copy(), p.copy()
        x[2] = _wrap(x[2])
        # the smoother's gain into this step, P_post(k-1) F^T P_prior(k)^-1, fixed from now on
        gain = np.linalg.solve(p, f @ self._history[-1][5]).T
        self._history.append((self.stamp, f, x, p, x_post, p_post, gain))
        self.x, self.P = x_post, p_post
        self._prediction = None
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
        return self.x[_TWIST].copy(), self.P[_TWIST, _TWIST].copy()

    def acceleration_body(self):
        """(ax, ay, alpha), the rate of the body twist (filtered), and its 3x3 covariance."""
        return self.x[_RATE].copy(), self.P[_RATE, _RATE].copy()

    def smoothed_velocity(self):
        """(stamp, (vx, vy, wz) in base_footprint, 3x3 covariance) smoothed over the poses up to
        the newest: at the newest pose stamp at least ``smoothing_lag_s`` behind it (after a
        (re)start, the oldest pose since). None before the first pose."""
        if not self._history:
            return None
        hist = self._history
        xs, ps = hist[-1][4], hist[-1][5]
        for k in range(len(hist) - 1, 0, -1):
            _, _, x_prior, p_prior, _, _, gain = hist[k]
            x_post, p_post = hist[k - 1][4], hist[k - 1][5]
            d = xs - x_prior
            d[2] = _wrap(d[2])
            xs = x_post + gain @ d
            ps = p_post + gain @ (ps - p_prior) @ gain.T
        ps = 0.5 * (ps + ps.T)
        return hist[0][0], xs[_TWIST].copy(), ps[_TWIST, _TWIST].copy()

    def velocity_map(self):
        """(vx, vy, wz) in map at the newest pose (filtered) and its 3x3 covariance."""
        v, p = self.velocity_body()
        c, s = math.cos(self.x[2]), math.sin(self.x[2])
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return rot @ v, rot @ p @ rot.T

    def pose(self):
        """(x, y, yaw) in map at the newest pose (filtered) and its 3x3 covariance."""
        x = self.x[_POSE].copy()
        x[2] = _wrap(x[2])
        return x, self.P[_POSE, _POSE].copy()
