"""Path following for a holonomic base: the stand-in for the paper's off-the-shelf planner.

Pose and time in, body twist out. The path is a polyline of poses (x, y, yaw) in map. The robot's
position is projected onto the path (progress only moves forward through a window, so a path
that doubles back is not short-cut); the commanded velocity is

    v = v_s * tangent(s + lookahead) + k_position * (closest_point - position)

where ``v_s`` is the path speed, ramped up at ``max_accel`` from the start time and brought down
as ``k_position * remaining`` near the end. At the end of the path the projection clamps to the
goal, so the same law becomes a P loop on the goal position: a one-waypoint path is a pose hold.
Heading follows the waypoints' yaw interpolated along the path, ``wz = yaw_rate_ff +
k_yaw * wrap(yaw_ref - yaw)``. The gains are the same whichever controller runs underneath.
Pure numpy, no rospy.
"""
import math
from collections import deque
from dataclasses import dataclass, fields

import numpy as np

from assembly_line_nav.common.se2 import wrap_angle


class PathError(ValueError):
    """A path, a pose or a follower parameter is malformed; the message says what to fix."""


@dataclass
class FollowerConfig:
    """Follower gains and limits (SI units); the node reads them in control.follower_params."""

    speed: float = 0.3               # m/s, cruise speed along the path
    max_accel: float = 0.5           # m/s^2, ramp of the path speed at the start
    k_position: float = 1.5          # 1/s, cross-track and goal-position gain
    k_yaw: float = 1.5               # 1/s, heading gain
    lookahead: float = 0.2           # m, the direction of motion is taken this far ahead
    max_linear_speed: float = 0.6    # m/s, norm limit of the commanded (vx, vy)
    max_angular_speed: float = 0.6   # rad/s
    goal_tolerance: float = 0.01     # m, "goal reached" (reported only; holding never stops)
    progress_window: float = 1.0     # m, how far ahead of the last progress the search looks

    def validate(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if not (math.isfinite(value) and value >= 0):
                raise PathError(f'follower parameter {f.name} must be finite and >= 0, '
                                f'got {value}')
        for name in ('speed', 'max_accel', 'max_linear_speed', 'max_angular_speed',
                     'progress_window'):
            if not getattr(self, name) > 0:
                raise PathError(f'follower parameter {name} must be > 0')



class Path:
    """A polyline of poses (N, 3): x m, y m, yaw rad, in map."""

    def __init__(self, waypoints):
        wp = np.asarray(waypoints, dtype=float)
        if wp.ndim != 2 or wp.shape[1] != 3 or len(wp) < 1:
            raise PathError(f'a path is a list of [x, y, yaw] waypoints, got shape {wp.shape}')
        if not np.all(np.isfinite(wp)):
            raise PathError('path waypoints must be finite')
        # Drop repeated points (zero-length segments have no direction).
        keep = [0]
        for k in range(1, len(wp)):
            if np.hypot(*(wp[k, :2] - wp[keep[-1], :2])) > 1e-9:
                keep.append(k)
            else:
                keep[-1] = k    # the later yaw wins
        self.waypoints = wp[keep]
        self.points = self.waypoints[:, :2]
        seg = np.diff(self.points, axis=0)
        self.seg_len = np.hypot(seg[:, 0], seg[:, 1])
        self.seg_dir = seg / self.seg_len[:, None] if len(seg) else np.zeros((0, 2))
        self.s_nodes = np.concatenate([[0.0], np.cumsum(self.seg_len)])
        # Unwrapped yaw, so interpolation takes the short way between waypoints.
        yaw = self.waypoints[:, 2].copy()
        for k in range(1, len(yaw)):
            yaw[k] = yaw[k - 1] + wrap_angle(yaw[k] - yaw[k - 1])
        self.yaw_nodes = yaw

    @property
    def length(self):
        return float(self.s_nodes[-1])

    @property
    def goal(self):
        return self.waypoints[-1].copy()

    def _segment(self, s):
        if len(self.seg_len) == 0:
            return 0
        return int(np.clip(np.searchsorted(self.s_nodes, s, side='right') - 1, 0,
                           len(self.seg_len) - 1))

    def point_at(self, s):
        if len(self.seg_len) == 0:
            return self.points[0].copy()
        s = float(np.clip(s, 0.0, self.length))
        k = self._segment(s)
        return self.points[k] + (s - self.s_nodes[k]) * self.seg_dir[k]

    def tangent_at(self, s):
        if len(self.seg_len) == 0:
            return np.zeros(2)
        return self.seg_dir[self._segment(float(np.clip(s, 0.0, self.length)))].copy()

    def yaw_at(self, s):
        """(yaw, dyaw/ds) at arc length s."""
        if len(self.seg_len) == 0:
            return float(self.yaw_nodes[0]), 0.0
        s = float(np.clip(s, 0.0, self.length))
        k = self._segment(s)
        frac = (s - self.s_nodes[k]) / self.seg_len[k]
        dyaw = self.yaw_nodes[k + 1] - self.yaw_nodes[k]
        return wrap_angle(float(self.yaw_nodes[k] + frac * dyaw)), float(dyaw / self.seg_len[k])

    def project(self, xy, s_min=0.0, s_max=math.inf):
        """(s, closest point) of the path point nearest xy, searched within s_min..s_max."""
        xy = np.asarray(xy, dtype=float)
        if len(self.seg_len) == 0:
            return 0.0, self.points[0].copy()
        lo = np.clip(s_min - self.s_nodes[:-1], 0.0, self.seg_len)
        hi = np.clip(s_max - self.s_nodes[:-1], 0.0, self.seg_len)
        usable = (self.s_nodes[1:] >= s_min) & (self.s_nodes[:-1] <= s_max)
        if not usable.any():
            s = float(np.clip(s_min, 0.0, self.length))
            return s, self.point_at(s)
        along = np.einsum('ij,ij->i', xy - self.points[:-1], self.seg_dir)
        along = np.clip(along, lo, hi)
        foot = self.points[:-1] + along[:, None] * self.seg_dir
        dist = np.where(usable, np.hypot(*(xy - foot).T), np.inf)
        k = int(np.argmin(dist))
        return float(self.s_nodes[k] + along[k]), foot[k]

    def distance(self, points_xy):
        """(M,) distance of each point to the polyline (the deviation from the path)."""
        pts = np.atleast_2d(np.asarray(points_xy, dtype=float))
        if len(self.seg_len) == 0:
            return np.hypot(*(pts - self.points[0]).T)
        best = np.full(len(pts), np.inf)
        for k in range(len(self.seg_len)):
            rel = pts - self.points[k]
            along = np.clip(rel @ self.seg_dir[k], 0.0, self.seg_len[k])
            foot = self.points[k] + along[:, None] * self.seg_dir[k]
            best = np.minimum(best, np.hypot(*(pts - foot).T))
        return best


@dataclass
class FollowerOutput:
    twist: tuple             # (vx, vy, wz) in the body frame
    progress: float          # m along the path
    cross_track_error: float  # m, distance to the closest path point
    goal_reached: bool


class PathFollower:
    """Follows a :class:`Path` from ``start_time`` on, then holds its goal pose."""

    def __init__(self, path, config=None, start_time=0.0):
        self.config = config or FollowerConfig()
        self.config.validate()
        self.path = path
        self.start_time = float(start_time)
        self._s = 0.0

    def update(self, t, pose):
        """Body twist for the pose (x, y, yaw) at time t (s)."""
        c = self.config
        x, y, yaw = (float(v) for v in pose)
        if not all(math.isfinite(v) for v in (t, x, y, yaw)):
            raise PathError(f'non-finite pose or time: t={t}, pose={pose}')
        p = np.array([x, y])
        s, closest = self.path.project(p, self._s - 0.05, self._s + c.progress_window)
        self._s = max(self._s, s)
        remaining = self.path.length - s
        elapsed = t - self.start_time
        v_s = 0.0 if elapsed <= 0 else min(c.speed, c.max_accel * elapsed,
                                           c.k_position * remaining)
        error = closest - p
        v = v_s * self.path.tangent_at(s + c.lookahead) + c.k_position * error
        norm = float(np.hypot(*v))
        if norm > c.max_linear_speed:
            v *= c.max_linear_speed / norm
        yaw_ref, dyaw_ds = self.path.yaw_at(s)
        wz = dyaw_ds * v_s + c.k_yaw * wrap_angle(yaw_ref - yaw)
        wz = float(np.clip(wz, -c.max_angular_speed, c.max_angular_speed))
        cy, sy = math.cos(yaw), math.sin(yaw)
        vx = cy * v[0] + sy * v[1]
        vy = -sy * v[0] + cy * v[1]
        dist_goal = float(np.hypot(*(self.path.goal[:2] - p)))
        return FollowerOutput((float(vx), float(vy), wz), s, float(np.hypot(*error)),
                              dist_goal <= c.goal_tolerance)


class FollowingSession:
    """The follower node's decisions: which path is followed from when, refused poses.

    A path set without a start time (``~waypoints``) starts at max(``start_time``, the first
    pose's time); one from the path topic starts when it arrived. Time is passed in.
    """

    def __init__(self, config, start_time=0.0):
        self.config = config
        self.start_time = float(start_time)
        self.path = None
        self.follower = None
        self.last = None          # the newest FollowerOutput
        self.refused = 0
        self._pending_start = None

    def set_path(self, path, start_time=None):
        """Follow ``path`` from ``start_time`` (s; None: from the next pose, see above)."""
        self.path = path
        self._pending_start = start_time
        self.follower = None

    def update(self, t, pose):
        """FollowerOutput for the pose (x, y, yaw) at t, None without a path; a non-finite
        pose or time raises PathError and is counted in ``refused``."""
        if self.path is None:
            return None
        if self.follower is None:
            start = (max(self.start_time, t) if self._pending_start is None
                     else self._pending_start)
            self.follower = PathFollower(self.path, self.config, start)
        try:
            out = self.follower.update(t, pose)
        except PathError:
            self.refused += 1
            raise
        self.last = out
        return out


class DrivenPath:
    """The driven path shown in rviz: one pose every ``period`` s, the newest ``max_poses``.

    Bounded: at 0.5 s and 600 poses it holds the last 5 minutes. Time running backwards (a
    simulation restart, a bag loop) starts it afresh.
    """

    def __init__(self, period, max_poses):
        if not (period > 0 and max_poses >= 1):
            raise PathError(f'need period > 0 and max_poses >= 1, got {period}, {max_poses}')
        self.period = float(period)
        self.poses = deque(maxlen=int(max_poses))     # (t, x, y, yaw)
        self._last_t = -math.inf

    def add(self, t, pose):
        """Keep the pose (x, y, yaw) at t if ``period`` has passed; True when kept."""
        if t < self._last_t:
            self.poses.clear()
            self._last_t = -math.inf
        if t - self._last_t < self.period:
            return False
        self._last_t = t
        x, y, yaw = pose
        self.poses.append((float(t), float(x), float(y), float(yaw)))
        return True
