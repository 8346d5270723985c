"""The pose the rest of the stack uses: scan-matcher poses fused with rectified odometry.

An extended Kalman filter (filterpy ``ExtendedKalmanFilter``) on the pose ``(x, y, yaw)`` of
base_footprint in map. Prediction integrates a body twist; which one, in order of preference:

1. the rectified wheel odometry (eq. 3), while it is fresh and flagged rectified (the odometry
   had a surface velocity for it; :class:`RectifiedPairing` sets the flag from the odometry
   node's explicit ``odom_rectified_twist``, never from covariance values);
2. the nominal encoder odometry, but only while all four wheels stand on static floor (the
   paper's fallback; checked against the line polygon at the current estimate);
3. the scan matcher's absolute velocity (a constant-velocity prediction);
4. none: zero twist with a large process noise.

Scan-matcher poses are measurements. They arrive late (the match runs after the scan), so the
filter keeps a short history of its own poses and moves each measurement forward by the
motion estimated since its stamp before the update. The output twist combines the odometry
twist in use and the scan matcher's velocity by their information.

Time is passed in (seconds); nothing here imports rospy.
"""
import bisect
import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from assembly_line_nav.localization.stamped_history import StampedHistory
from assembly_line_nav.localization.wheel_odometry import TwistEstimate

SOURCE_RECTIFIED = 'rectified_odometry'
SOURCE_NOMINAL = 'nominal_odometry'
SOURCE_SCAN_VELOCITY = 'scan_velocity'
SOURCE_NONE = 'none'


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def _pose_residual(a, b):
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    d = d.reshape(-1).copy()
    d[2] = _wrap(d[2])
    return d.reshape(np.shape(a))


@dataclass(frozen=True)
class FusionConfig:
    """Parameters of :class:`PoseFusion` (seconds, metres, radians)."""

    max_odom_age_s: float = 0.2          # odometry older than this is not used for prediction
    max_scan_velocity_age_s: float = 0.5
    history_s: float = 2.0               # how far back a late scan pose may refer
    wheel_margin_m: float = 0.05         # a wheel this close to the line counts as on it
    no_source_std_mps: float = 0.5       # process noise when no twist source is available
    min_twist_std_mps: float = 0.002     # floor on the odometry twist's std
    min_twist_std_radps: float = 0.002
    gate_chi2: float = 50.0              # scan poses further off than this are refused ...
    max_rejections: int = 10             # ... until this many in a row: then re-initialise

    def __post_init__(self):
        for name in ('max_odom_age_s', 'max_scan_velocity_age_s', 'history_s',
                     'no_source_std_mps', 'gate_chi2'):
            if not getattr(self, name) > 0:
                raise ValueError(f'{name} must be > 0, got {getattr(self, name)}')


class RectifiedPairing:
    """Which odometry ticks are rectified: exactly those for which the odometry published a
    rectified twist with the same stamp (it does so only when eq. 3 could be applied).

    The tick (``odom``) and its rectified twist arrive on separate topics, in either order. A
    tick whose rectified twist has already arrived is ready at once, as rectified. Otherwise it
    waits: its rectified twist makes it ready as rectified; the next tick makes it ready as
    unrectified, whatever its covariance says (so an unrectified tick reaches the filter one
    tick late, a rectified one never waits for more than its own twist). Both methods return
    the ticks that became ready, oldest first, as ``(stamp, TwistEstimate)``. The rectified
    twists are kept in a bounded history (``history_s`` back, at most ``max_items``).
    """

    #: Stamps closer than this are the same tick (both messages carry the same ROS time).
    SAME_STAMP_S = 1e-6

    def __init__(self, history_s=1.0, max_items=200):
        self.history = StampedHistory(history_s, max_items)
        self.waiting = None        # (stamp, unrectified TwistEstimate) of the last tick

    def add_rectified(self, stamp, twist, covariance):
        """A rectified body twist (eq. 3) at ``stamp`` (s)."""
        est = TwistEstimate(np.asarray(twist, dtype=float), np.asarray(covariance, dtype=float),
                            0.0, True)
        if self.waiting is not None and abs(self.waiting[0] - stamp) <= self.SAME_STAMP_S:
            self.waiting = None
            return [(float(stamp), est)]
        self.history.add(stamp, est)
        return []

    def add_tick(self, stamp, twist, covariance):
        """An odometry tick at ``stamp`` with its own twist and covariance."""
        ready = [self.waiting] if self.waiting is not None else []
        self.waiting = None
        rectified = self.history.nearest(stamp, self.SAME_STAMP_S)
        if rectified is not None:
            ready.append((float(stamp), rectified))
        else:
            self.waiting = (float(stamp), TwistEstimate(
                np.asarray(twist, dtype=float), np.asarray(covariance, dtype=float), 0.0, False))
        return ready


class _PoseEKF(ExtendedKalmanFilter):
    """EKF whose state transition is the midpoint integration of a body twist."""

    def predict_x(self, u=0):
        twist, dt = u
        yaw_mid = self.x[2, 0] + 0.5 * twist[2] * dt
        c, s = math.cos(yaw_mid), math.sin(yaw_mid)
        self.x = self.x + np.array([[(c * twist[0] - s * twist[1]) * dt],
                                    [(s * twist[0] + c * twist[1]) * dt],
                                    [twist[2] * dt]])
        self.x[2, 0] = _wrap(self.x[2, 0])


class PoseFusion:
    """Fusion core. Feed :meth:`add_odometry`, :meth:`add_scan_velocity`, :meth:`add_scan_pose`;
    read :meth:`estimate`.

    :param axes_xy: (N, 2) wheel contact (steering axis) positions in base_footprint.
    :param zones: moving-line zones, objects with ``contains(points_xy, margin)`` in map.
    """

    def __init__(self, axes_xy, zones=(), config=None):
        self.cfg = config or FusionConfig()
        self.axes = np.asarray(axes_xy, dtype=float).reshape(-1, 2)
        self.zones = tuple(zones)
        self.ekf = _PoseEKF(dim_x=3, dim_z=3)
        self.stamp = None
        self._hist_t, self._hist_x = [], []
        self._rectified = None     # (stamp, TwistEstimate-like: twist, covariance, rectified)
        self._nominal = None
        self._scan_vel = None      # (stamp, twist (3,), covariance (3, 3))
        self.source = SOURCE_NONE
        self.rejections = 0
        self.total_rejections = 0
        self.source_counts = {}

    @property
    def initialised(self):
        return self.stamp is not None

    def reset(self, pose, covariance, stamp):
        self.ekf.x = np.asarray(pose, dtype=float).reshape(3, 1).copy()
        self.ekf.P = np.asarray(covariance, dtype=float).copy()
        self.stamp = float(stamp)
        self._hist_t, self._hist_x = [self.stamp], [self.ekf.x[:, 0].copy()]
        self.rejections = 0

    # -- inputs ---------------------------------------------------------------------------
    def wheels_on_static_floor(self, pose=None):
        """True if no wheel (grown by ``wheel_margin_m``) is over a moving-line zone."""
        x, y, yaw = self.ekf.x[:, 0] if pose is None else pose
        c, s = math.cos(yaw), math.sin(yaw)
        wheels = self.axes @ np.array([[c, s], [-s, c]]) + np.array([x, y])
        return not any(bool(z.contains(wheels, margin=self.cfg.wheel_margin_m).any())
                       for z in self.zones)

    def add_scan_velocity(self, stamp, twist, covariance):
        """The scan matcher's absolute body velocity (base_footprint) and its covariance."""
        self._scan_vel = (float(stamp), np.asarray(twist, dtype=float),
                          np.asarray(covariance, dtype=float))

    def add_odometry(self, stamp, rectified=None, nominal=None):
        """Wheel odometry twists at ``stamp`` (``TwistEstimate`` from wheel_odometry): the
        rectified one (eq. 3) and the nominal encoder one. Advances the filter to ``stamp``."""
        if rectified is not None:
            self._rectified = (float(stamp), rectified)
        if nominal is not None:
            self._nominal = (float(stamp), nominal)
        if self.initialised and stamp > self.stamp:
            self._predict_to(float(stamp))

    def _choose_twist(self, stamp):
        cfg = self.cfg
        if self._rectified is not None and stamp - self._rectified[0] <= cfg.max_odom_age_s:
            est = self._rectified[1]
            if est.rectified:
                return SOURCE_RECTIFIED, est.twist, est.covariance
        if (self._nominal is not None and stamp - self._nominal[0] <= cfg.max_odom_age_s
                and self.wheels_on_static_floor()):
            return SOURCE_NOMINAL, self._nominal[1].twist, self._nominal[1].covariance
        if self._scan_vel is not None and stamp - self._scan_vel[0] <= cfg.max_scan_velocity_age_s:
            return SOURCE_SCAN_VELOCITY, self._scan_vel[1], self._scan_vel[2]
        q = cfg.no_source_std_mps ** 2
        return SOURCE_NONE, np.zeros(3), np.diag([q, q, q])

    def _predict_to(self, stamp):
        dt = stamp - self.stamp
        if dt <= 0:
            return
        source, twist, cov = self._choose_twist(stamp)
        self.source = source
        self.source_counts[source] = self.source_counts.get(source, 0) + 1
        cov = np.asarray(cov, dtype=float) + np.diag([self.cfg.min_twist_std_mps ** 2] * 2
                                                     + [self.cfg.min_twist_std_radps ** 2])
        yaw_mid = self.ekf.x[2, 0] + 0.5 * twist[2] * dt
        c, s = math.cos(yaw_mid), math.sin(yaw_mid)
        dx = (c * twist[0] - s * twist[1]) * dt
        dy = (s * twist[0] + c * twist[1]) * dt
        self.ekf.F = np.array([[1.0, 0.0, -dy], [0.0, 1.0, dx], [0.0, 0.0, 1.0]])
        g = np.array([[c * dt, -s * dt, 0.0], [s * dt, c * dt, 0.0], [0.0, 0.0, dt]])
        self.ekf.Q = g @ cov @ g.T
        self.ekf.predict(u=(twist, dt))
        self.stamp = stamp
        self._hist_t.append(stamp)
        self._hist_x.append(self.ekf.x[:, 0].copy())
        while self._hist_t and self._hist_t[0] < stamp - self.cfg.history_s:
            self._hist_t.pop(0)
            self._hist_x.pop(0)

    def _pose_at(self, stamp):
        """The filter's own pose at a past stamp (linear interpolation of its history)."""
        i = bisect.bisect_left(self._hist_t, stamp)
        if i <= 0:
            return self._hist_x[0] if self._hist_t and stamp >= self._hist_t[0] - 1e-9 else None
        if i >= len(self._hist_t):
            return self._hist_x[-1]
        t0, t1 = self._hist_t[i - 1], self._hist_t[i]
        a = (stamp - t0) / max(t1 - t0, 1e-9)
        x0, x1 = self._hist_x[i - 1], self._hist_x[i]
        return np.array([x0[0] + a * (x1[0] - x0[0]), x0[1] + a * (x1[1] - x0[1]),
                         _wrap(x0[2] + a * _wrap(x1[2] - x0[2]))])

    def add_scan_pose(self, stamp, pose, covariance):
        """A matched pose (map) with covariance at ``stamp``. Returns True if it was used."""
        stamp = float(stamp)
        pose = np.asarray(pose, dtype=float)
        cov = np.asarray(covariance, dtype=float)
        if not self.initialised:
            self.reset(pose, cov, stamp)
            return True
        if stamp > self.stamp:
            self._predict_to(stamp)
        past = self._pose_at(stamp)
        if past is None:
            return False
        # move the measurement forward by the filter's own motion since its stamp
        now = self.ekf.x[:, 0]
        c0, s0 = math.cos(past[2]), math.sin(past[2])
        dxl = c0 * (now[0] - past[0]) + s0 * (now[1] - past[1])
        dyl = -s0 * (now[0] - past[0]) + c0 * (now[1] - past[1])
        dyaw = _wrap(now[2] - past[2])
        c, s = math.cos(pose[2]), math.sin(pose[2])
        z = np.array([pose[0] + c * dxl - s * dyl, pose[1] + s * dxl + c * dyl,
                      _wrap(pose[2] + dyaw)])
        innov = _pose_residual(z, now)
        s_mat = self.ekf.P + cov
        d2 = float(innov @ np.linalg.solve(s_mat, innov))
        if d2 > self.cfg.gate_chi2:
            self.rejections += 1
            self.total_rejections += 1
            if self.rejections >= self.cfg.max_rejections:
                self.reset(z, cov, self.stamp)
                return True
            return False
        self.rejections = 0
        self.ekf.update(z.reshape(3, 1), HJacobian=lambda _x: np.eye(3), Hx=lambda x: x, R=cov,
                        residual=_pose_residual)
        self.ekf.x[2, 0] = _wrap(self.ekf.x[2, 0])
        self._hist_x[-1] = self.ekf.x[:, 0].copy()
        return True

    # -- output ---------------------------------------------------------------------------
    def estimate(self):
        """(pose (3,), pose covariance (3, 3), body twist (3,), twist covariance (3, 3),
        source name)."""
        twists = []
        if self.source in (SOURCE_RECTIFIED, SOURCE_NOMINAL):
            est = (self._rectified if self.source == SOURCE_RECTIFIED else self._nominal)[1]
            twists.append((est.twist, est.covariance))
        if (self._scan_vel is not None
                and self.stamp - self._scan_vel[0] <= self.cfg.max_scan_velocity_age_s):
            twists.append((self._scan_vel[1], self._scan_vel[2]))
        if twists:
            info = sum(np.linalg.inv(c + 1e-12 * np.eye(3)) for _, c in twists)
            tcov = np.linalg.inv(info)
            twist = tcov @ sum(np.linalg.inv(c + 1e-12 * np.eye(3)) @ t for t, c in twists)
        else:
            q = self.cfg.no_source_std_mps ** 2
            twist, tcov = np.zeros(3), np.diag([q, q, q])
        pose = self.ekf.x[:, 0].copy()
        return pose, self.ekf.P.copy(), twist, tcov, self.source
