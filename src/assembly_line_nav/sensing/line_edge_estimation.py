"""Where the belt really is: online estimation of the line's two long edges (issue 12 part 2).

Pure core of the ``line_edge_estimator`` node: numpy arrays and floats in, time passed in, no
rospy. The map's line (line_world.LineGeometry) gives the reference frame: ``along`` its
direction of motion from its centre, ``lateral`` along its normal (left of the motion). Each
long edge of the belt (``left`` at +width/2, ``right`` at -width/2 in the map) is a small
Kalman filter over ``[offset, slope]``: the edge's lateral offset at ``along = 0`` and its
change per metre along (the edge's yaw against the map's, for small angles), starting from the
map with ``prior_sigma_m`` / ``prior_slope_sigma``.

Observations. A downward optic-flow sensor made absolute (eq. 2b: its relative flow rotated into
base_footprint, plus the robot's velocity at the sensor) reads zero over the static floor and
the belt's speed over the belt. Per sensor, the component of that absolute flow along the line
is watched by a change detector: over the floor a generalized likelihood ratio for a step to an
unknown level of at least ``min_line_speed_mps`` (the belt, whose speed the detector needs not
know), over the belt a likelihood ratio for a step back to zero from the belt level measured
since it entered. Once either ratio exceeds ``detect_threshold`` (nats), the change lies between
the last sample of the old level and the first of the new one; the instant is interpolated from
that first sample (a frame integrates the flow over its period, so its value says which share
of the period was spent on the new floor). The sensor's lateral position at that instant (the
robot's pose interpolated, with the pose's covariance mapped to it, plus the timing variance
times the sensor's lateral speed squared) is an observation of the edge nearest to it. It is
used only when the sensor moved across that edge in the right direction (into the belt for a
step up, out of it for a step down) at ``min_crossing_speed_mps`` or faster: a line starting or
stopping under a robot standing or riding on it changes the flow too, but no sensor crossed an
edge. Each observation is gated by its Mahalanobis distance to the edge's prediction
(``gate_sigma``). While the line is known to rest (``add_line_speed``) nothing is observed.

Samples are processed in time order per sensor once a robot pose and velocity at or after their
stamp are known (the scan matcher's velocity is stamped about 0.16 s back); a sample still
waiting after ``state_timeout_s`` is dropped.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from assembly_line_nav.common.line_world import LineGeometry
from assembly_line_nav.common.se2 import wrap_angle

LEFT, RIGHT = 'left', 'right'
EDGE_NAMES = (LEFT, RIGHT)
FLOOR, BELT = 'floor', 'belt'

# what became of a detected switch (counted per edge or in ``unassigned``)
ACCEPTED = 'accepted'               # fused into the edge's filter
GATED = 'gated'                     # Mahalanobis distance above gate_sigma: an outlier
SLOW = 'slow'                       # the sensor hardly moved across the line: no edge crossing
WRONG_DIRECTION = 'wrong_direction'  # a step up while leaving the belt, or down while entering
FAR = 'far'                         # further than max_edge_distance_m from both edges
OFF_LINE_END = 'off_line_end'       # beyond the line's ends
LINE_AT_REST = 'line_at_rest'       # the line is known to rest: no observation
NO_POSE = 'no_pose'                 # no robot pose at the switch
OUTCOMES = (ACCEPTED, GATED, SLOW, WRONG_DIRECTION, FAR, OFF_LINE_END, LINE_AT_REST, NO_POSE)
# add_flow's answers
QUEUED = 'queued'
NOT_FINITE = 'not_finite'
NO_MOUNT = 'no_mount'
HISTORY_ITEMS = 400                 # robot poses / velocities kept (4 s at 100 Hz)
MAX_PENDING = 400                   # flow samples per sensor waiting for the robot state


@dataclass(frozen=True)
class EdgeEstimatorConfig:
    """Parameters of :class:`LineEdgeEstimator` (SI units; see the node's docstring)."""

    prior_sigma_m: float = 0.05           # m, the map's edge offsets are this uncertain
    prior_slope_sigma: float = 0.005      # m/m (rad), the map's edge yaw; 0: offset only
    process_sigma_m: float = 1e-4         # m per sqrt(s), random walk of a fixed edge
    gate_sigma: float = 4.0               # Mahalanobis gate of an observation
    min_line_speed_mps: float = 0.05      # smallest belt speed a switch is detected at
    detect_threshold: float = 16.0        # nats, of the change detectors
    default_flow_sigma_mps: float = 0.03  # a flow sample without covariance
    min_flow_sigma_mps: float = 0.01      # covariance floor of a flow sample's along component
    max_sample_gap_s: float = 0.05        # a longer gap between samples restarts the detector
    min_state_samples: int = 8            # samples of one level before a switch can follow
    detect_window_s: float = 0.5          # candidate change points searched this far back
    min_crossing_speed_mps: float = 0.03  # the sensor's lateral speed at a switch, at least
    max_edge_distance_m: float = 0.15     # an observation this far from both edges: FAR
    line_end_margin_m: float = 0.5        # no observation this close to the line's ends
    observation_floor_sigma_m: float = 0.003  # the sensor's footprint on the floor
    flow_delay_s: float = 0.0             # s, a flow's stamp lags the end of its frame by this
    state_timeout_s: float = 0.5          # a sample waits this long for the robot state
    default_pose_sigma_m: float = 0.01    # a pose without covariance
    default_yaw_sigma_rad: float = 0.005
    rest_sigma_mps: float = 0.02          # line speed this certain below min: known at rest

    def __post_init__(self):
        non_negative = ('prior_slope_sigma', 'process_sigma_m', 'observation_floor_sigma_m',
                        'line_end_margin_m')
        signed = ('flow_delay_s',)
        for name, value in vars(self).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ValueError(f'{name} must be a number, got {value!r}')
            if not math.isfinite(value):
                raise ValueError(f'{name} must be finite, got {value!r}')
            if name in signed:
                if abs(value) > 1.0:
                    raise ValueError(f'{name} must lie within [-1, 1] s, got {value!r}')
            elif value < 0 or (value == 0 and name not in non_negative):
                raise ValueError(f'{name} must be > 0, got {value!r}')
        if self.min_state_samples < 1 or int(self.min_state_samples) != self.min_state_samples:
            raise ValueError('min_state_samples must be an integer >= 1')


@dataclass(frozen=True)
class FlowSample:
    """One absolute flow sample of one sensor, in line coordinates."""

    t: float            # s, the stamp the floor was seen at (flow_delay_s applied)
    z: float            # m/s, absolute flow along the line's direction
    var: float          # m^2/s^2, its variance
    weight: float       # 1 / var


@dataclass(frozen=True)
class Switch:
    """A detected change of one sensor's floor: between ``t_before`` and ``t_after``."""

    sensor: str
    t: float            # s, interpolated instant
    var_t: float        # s^2, its variance
    entering: bool      # floor -> belt
    level: float        # m/s, the belt's level seen by the sensor


@dataclass(frozen=True)
class EdgeObservation:
    """What one switch gave: the sensor's lateral position, and what became of it."""

    sensor: str
    t: float
    edge: str           # LEFT, RIGHT or '' (unassigned)
    lateral: float      # m, sensor's offset across the map's line
    along: float        # m, along it
    var: float          # m^2
    outcome: str
    nis: float = math.nan


@dataclass(frozen=True)
class EdgeState:
    """One edge's estimate."""

    name: str
    map_offset: float         # m, the map's value (prior)
    offset: float             # m, at along = 0
    slope: float              # m/m
    covariance: np.ndarray    # (2, 2) of (offset, slope)
    observations: int
    rejected: int
    last_observation_t: float

    @property
    def sigma(self):
        return math.sqrt(max(0.0, float(self.covariance[0, 0])))

    def offset_at(self, along):
        return self.offset + self.slope * along


class EdgeFilter:
    """Kalman filter of one edge: state ``[offset at along 0, slope]`` (m, m/m)."""

    def __init__(self, name, map_offset, config):
        self.name = name
        self.map_offset = float(map_offset)
        self.cfg = config
        self.x = np.array([self.map_offset, 0.0])
        self.P = np.diag([config.prior_sigma_m ** 2, config.prior_slope_sigma ** 2])
        self.t = None
        self.observations = 0
        self.rejected = 0
        self.last_observation_t = math.nan

    def predict(self, t):
        if self.t is not None and t > self.t:
            self.P[0, 0] += self.cfg.process_sigma_m ** 2 * (t - self.t)
        self.t = t if self.t is None else max(self.t, t)

    def update(self, t, along, z, r):
        """Fuse lateral position ``z`` (m, variance ``r``) seen at ``along``; returns
        ``(accepted, nis)``."""
        self.predict(t)
        h = np.array([1.0, along])
        nu = z - float(h @ self.x)
        s = float(h @ self.P @ h) + r
        nis = nu * nu / s
        if nis > self.cfg.gate_sigma ** 2:
            self.rejected += 1
            return False, nis
        k = self.P @ h / s
        self.x = self.x + k * nu
        ikh = np.eye(2) - np.outer(k, h)
        self.P = ikh @ self.P @ ikh.T + r * np.outer(k, k)   # Joseph form
        self.observations += 1
        self.last_observation_t = t
        return True, nis

    def state(self):
        return EdgeState(self.name, self.map_offset, float(self.x[0]), float(self.x[1]),
                         self.P.copy(), self.observations, self.rejected,
                         self.last_observation_t)


def _reverse_sums(weights, values):
    """Sums from each index to the end: ``W_k = sum w[k:]``, ``S_k = sum (w z)[k:]``."""
    return np.cumsum(weights[::-1])[::-1], np.cumsum((weights * values)[::-1])[::-1]


class SwitchDetector:
    """Floor/belt change detector on one sensor's along-line absolute flow."""

    def __init__(self, name, config):
        self.name = name
        self.cfg = config
        self.switches = 0
        self.reset()

    def reset(self):
        self.state = None
        # the current state's samples (and the undecided start): stamps, values, variances,
        # weights
        self._t, self._z, self._var, self._w = [], [], [], []
        self.level = 0.0         # the current state's level (m/s)

    def _drop_before(self, index):
        del self._t[:index], self._z[:index], self._var[:index], self._w[:index]

    def feed(self, sample):
        """One sample (time order); returns a :class:`Switch` or None."""
        cfg = self.cfg
        if self._t and not 0.0 < sample.t - self._t[-1] <= cfg.max_sample_gap_s:
            self.reset()
        self._t.append(sample.t)
        self._z.append(sample.z)
        self._var.append(sample.var)
        self._w.append(sample.weight)
        keep = cfg.detect_window_s + 2.0
        if self._t[-1] - self._t[0] > keep:
            self._drop_before(bisect.bisect_left(self._t, sample.t - keep))
        if self.state is None:
            self._decide_initial()
            return None
        if self.state == BELT:
            self._update_belt_level()
        return self._watch()

    def _decide_initial(self):
        """The first state: the newest min_state_samples agree on the floor or the belt."""
        n = self.cfg.min_state_samples
        if len(self._t) < n:
            return
        w = np.array(self._w[-n:])
        mean = float(np.dot(w, self._z[-n:]) / w.sum())
        sigma = 1.0 / math.sqrt(w.sum())
        lo = self.cfg.min_line_speed_mps
        if abs(mean) + 2.0 * sigma < 0.5 * lo:
            self.state, self.level = FLOOR, 0.0
        elif abs(mean) - 2.0 * sigma > lo:
            self.state, self.level = BELT, mean
        else:
            return
        self._drop_before(len(self._t) - n)

    def _update_belt_level(self):
        """The belt level: the mean of the state's samples before the search window."""
        cut = bisect.bisect_left(self._t, self._t[-1] - self.cfg.detect_window_s)
        cut = cut if cut > 0 else len(self._t)
        w = np.array(self._w[:cut])
        self.level = float(np.dot(w, self._z[:cut]) / w.sum())
        if abs(self.level) < self.cfg.min_line_speed_mps:
            self.reset()           # the belt slowed below what can be told from the floor

    def _watch(self):
        cfg = self.cfg
        if self.state is None:
            return None
        first = max(cfg.min_state_samples,
                    bisect.bisect_left(self._t, self._t[-1] - cfg.detect_window_s))
        if first >= len(self._t):
            return None
        w = np.array(self._w[first:])
        z = np.array(self._z[first:])
        big_w, big_s = _reverse_sums(w, z)
        if self.state == FLOOR:
            mu_hat = big_s / big_w
            mu = np.sign(mu_hat) * np.maximum(np.abs(mu_hat), cfg.min_line_speed_mps)
            llr = mu * big_s - 0.5 * mu * mu * big_w
        else:
            mu = np.zeros_like(z)
            llr = 0.5 * self.level ** 2 * big_w - self.level * big_s
        k = int(np.argmax(llr))
        if llr[k] <= cfg.detect_threshold:
            return None
        return self._switch(first + k, float(mu[k]))

    def _switch(self, index, new_level):
        """The change lies between samples index - 1 and index: interpolate, change state."""
        t_before, t_after = self._t[index - 1], self._t[index]
        z_after, var_after = self._z[index], self._var[index]
        old_level = self.level
        step = old_level - new_level
        phi = min(1.0, max(0.0, (z_after - new_level) / step))
        dt = t_after - t_before
        var_t = dt * dt * min(1.0 / 12.0, var_after / (step * step))
        entering = self.state == FLOOR
        self.state = BELT if entering else FLOOR
        self.level = new_level
        self._drop_before(index)
        self.switches += 1
        return Switch(self.name, t_before + phi * dt, var_t, entering,
                      new_level if entering else old_level)


class _Track:
    """Stamped rows (ascending), linearly interpolated; column ``angle_col`` is an angle."""

    def __init__(self, angle_col=None):
        self.t, self.rows = [], []
        self.angle_col = angle_col

    def add(self, t, row):
        if self.t and t <= self.t[-1]:
            if t < self.t[-1] - 1.0:       # time jumped back: start over
                self.t, self.rows = [], []
            else:
                return
        self.t.append(t)
        self.rows.append(row)
        if len(self.t) > HISTORY_ITEMS:
            del self.t[0], self.rows[0]

    @property
    def newest(self):
        return self.t[-1] if self.t else -math.inf

    def at(self, t, max_gap):
        """The row interpolated at t, or None outside the history (beyond ``max_gap``)."""
        if not self.t or t > self.t[-1] + 1e-9 or t < self.t[0] - max_gap:
            return None
        i = bisect.bisect_left(self.t, t)
        if i == 0 or self.t[i] == t:
            return self.rows[i]
        t0, t1 = self.t[i - 1], self.t[i]
        if t1 - t0 > max_gap:
            return None
        a = (t - t0) / (t1 - t0)
        r0, r1 = self.rows[i - 1], self.rows[i]
        out = [v0 + a * (v1 - v0) if isinstance(v0, float) else v1 for v0, v1 in zip(r0, r1)]
        if self.angle_col is not None:
            c = self.angle_col
            out[c] = wrap_angle(r0[c] + a * wrap_angle(r1[c] - r0[c]))
        return out


def line_from_edges(map_line, left_offset, right_offset, left_slope=0.0, right_slope=0.0):
    """The LineGeometry whose long edges lie at these lateral offsets (m, at along 0) and
    slopes (m/m) in the map line's frame; same length as the map's."""
    mid0 = 0.5 * (left_offset + right_offset)
    mid1 = 0.5 * (left_slope + right_slope)
    dyaw = math.atan(mid1)
    width = (left_offset - right_offset) * math.cos(dyaw)
    if not width > 0:
        raise ValueError(f'edges cross: left {left_offset} <= right {right_offset}')
    center = np.asarray(map_line.center, dtype=float) + mid0 * map_line.normal
    return LineGeometry(center=center, length=map_line.length, width=float(width),
                        yaw=wrap_angle(map_line.yaw + dyaw))


def _finite(*values):
    return all(math.isfinite(float(v)) for v in values)


def _pose_cov(cov, cfg):
    """(3, 3) covariance of (x, y, yaw), the defaults when absent, zero or not finite."""
    if cov is not None:
        c = np.asarray(cov, dtype=float).reshape(3, 3)
        if np.all(np.isfinite(c)) and np.all(np.diag(c) >= 0) and np.any(np.diag(c) > 0):
            return c
    return np.diag([cfg.default_pose_sigma_m ** 2] * 2 + [cfg.default_yaw_sigma_rad ** 2])


@dataclass
class SensorCounts:
    """Per sensor, for /diagnostics."""

    received: int = 0
    processed: int = 0
    dropped: int = 0            # not finite, out of order, or waited too long
    switches: int = 0
    last_state: str = ''
    outcomes: dict = field(default_factory=lambda: dict.fromkeys(OUTCOMES, 0))


class LineEdgeEstimator:
    """Both edges of the line from optic-flow switches.

    :param map_line: line_world.LineGeometry of the map (the prior and the reference frame)
    :param config: :class:`EdgeEstimatorConfig`
    """

    def __init__(self, map_line, config=None):
        self.cfg = config or EdgeEstimatorConfig()
        self.map_line = map_line
        half = 0.5 * map_line.width
        self.edges = {LEFT: EdgeFilter(LEFT, half, self.cfg),
                      RIGHT: EdgeFilter(RIGHT, -half, self.cfg)}
        self._mounts = {}          # sensor -> (R2 (2, 2), xy (2,))
        self._detectors = {}
        self._pending = {}         # sensor -> [(t, v (2,), cov (2, 2))]
        self.counts = {}
        self._pose = _Track(angle_col=2)     # x, y, yaw, cov (3, 3)
        self._velocity = _Track()            # vx, vy, wz, cov (3, 3) or None
        self._line_speed = _Track()          # speed, var
        self.unassigned = dict.fromkeys(OUTCOMES, 0)
        self.history = []                    # EdgeObservation, newest last (bounded)

    # ------------------------------------------------------------------ inputs
    def set_sensor_mount(self, name, rotation, position):
        """Sensor ``name``'s mount in base_footprint: rotation (3, 3) or (2, 2), position."""
        rot = np.asarray(rotation, dtype=float)
        pos = np.asarray(position, dtype=float).reshape(-1)
        if not (np.all(np.isfinite(rot)) and np.all(np.isfinite(pos))):
            raise ValueError(f'sensor {name}: mount not finite')
        self._mounts[name] = (rot[:2, :2].copy(), pos[:2].copy())
        self._detectors[name] = SwitchDetector(name, self.cfg)
        self._pending.setdefault(name, [])
        self.counts.setdefault(name, SensorCounts())

    def add_pose(self, t, pose, cov=None):
        """Robot pose (x, y, yaw) in map at t, (3, 3) covariance; False for non-finite."""
        if not _finite(t, *pose):
            return False
        self._pose.add(float(t), [float(pose[0]), float(pose[1]), float(pose[2]),
                                  _pose_cov(cov, self.cfg)])
        return True

    def add_velocity(self, t, twist, cov=None):
        """Robot's absolute twist (vx, vy, wz) in base_footprint at t; False if not finite."""
        if not _finite(t, *twist):
            return False
        c = None if cov is None else np.asarray(cov, dtype=float).reshape(3, 3)
        if c is not None and not (np.all(np.isfinite(c)) and np.any(c)):
            c = None
        self._velocity.add(float(t), [float(twist[0]), float(twist[1]), float(twist[2]), c])
        return True

    def add_line_speed(self, t, speed, var):
        """The line's (estimated) speed along its direction at t (m/s) and its variance."""
        if not _finite(t, speed, var) or var < 0:
            return False
        self._line_speed.add(float(t), [float(speed), float(var)])
        return True

    def add_flow(self, name, t, v_rel, cov=None):
        """One optic-flow twist: ground velocity relative to sensor ``name`` in its frame
        (m/s, (2,) or more), its covariance ((2, 2) or larger) or None. Queued until the robot
        state at its stamp is known; returns QUEUED, NOT_FINITE or NO_MOUNT."""
        counts = self.counts.setdefault(name, SensorCounts())
        counts.received += 1
        if name not in self._mounts:
            counts.dropped += 1
            return NO_MOUNT
        v = np.asarray(v_rel, dtype=float).reshape(-1)[:2]
        c = None if cov is None else np.asarray(cov, dtype=float)[:2, :2]
        if not (math.isfinite(float(t)) and np.all(np.isfinite(v))
                and (c is None or np.all(np.isfinite(c)))):
            counts.dropped += 1
            return NOT_FINITE
        pending = self._pending[name]
        pending.append((float(t) - self.cfg.flow_delay_s, v, c))
        if len(pending) > MAX_PENDING:
            pending.pop(0)
            counts.dropped += 1
        return QUEUED

    # ------------------------------------------------------------------ processing
    def process(self):
        """Process every queued sample whose robot state is known (or drop it once it waited
        ``state_timeout_s``); returns the new :class:`EdgeObservation` list."""
        ready_t = min(self._pose.newest, self._velocity.newest)
        newest = max(self._pose.newest, self._velocity.newest)
        out = []
        for name, pending in self._pending.items():
            if not pending:
                continue
            pending.sort(key=lambda m: m[0])
            keep = []
            for item in pending:
                if item[0] <= ready_t:
                    obs = self._process_sample(name, *item)
                    if obs is not None:
                        out.append(obs)
                elif newest - item[0] > self.cfg.state_timeout_s:
                    self.counts[name].dropped += 1
                else:
                    keep.append(item)
            self._pending[name] = keep
        return out

    def _robot_at(self, t):
        gap = self.cfg.state_timeout_s
        pose, vel = self._pose.at(t, gap), self._velocity.at(t, gap)
        return None if pose is None or vel is None else (pose, vel)

    def _process_sample(self, name, t, v_rel, cov):
        counts = self.counts[name]
        robot = self._robot_at(t)
        if robot is None:
            counts.dropped += 1
            return None
        sample = self._sample(name, t, v_rel, cov, robot)
        counts.processed += 1
        det = self._detectors[name]
        switch = det.feed(sample)
        counts.last_state = det.state or ''
        if switch is None:
            return None
        counts.switches += 1
        return self._observe(switch)

    def _sample(self, name, t, v_rel, cov, robot):
        """The along-line absolute flow (eq. 2b) of one reading as a FlowSample."""
        rot, r = self._mounts[name]
        (x, y, yaw, _), (vx, vy, wz, tw_cov) = robot
        v_abs = rot @ v_rel + np.array([vx - wz * r[1], vy + wz * r[0]])
        a = self.map_line.yaw - yaw
        d = np.array([math.cos(a), math.sin(a)])          # line direction in base axes
        c = np.eye(2) * self.cfg.default_flow_sigma_mps ** 2
        if cov is not None and cov[0, 0] > 0 and cov[1, 1] > 0:
            c = 0.5 * (cov + cov.T)
        var = float(d @ rot @ c @ rot.T @ d)
        if tw_cov is not None:
            jac = np.array([[1.0, 0.0, -r[1]], [0.0, 1.0, r[0]]])
            var += float(d @ jac @ tw_cov @ jac.T @ d)
        var = max(var, self.cfg.min_flow_sigma_mps ** 2)
        return FlowSample(t, float(d @ v_abs), var, 1.0 / var)

    def _line_at_rest(self, t):
        row = self._line_speed.at(t, 1.0)
        if row is None and self._line_speed.t and t > self._line_speed.newest:
            row = self._line_speed.rows[-1] if t - self._line_speed.newest < 1.0 else None
        if row is None:
            return False
        speed, var = row
        return abs(speed) < self.cfg.min_line_speed_mps and var < self.cfg.rest_sigma_mps ** 2

    def _sensor_geometry(self, sensor, t):
        """(lateral, along, var of lateral, lateral speed) of a sensor at t, or None."""
        robot = self._robot_at(t)
        if robot is None:
            return None
        (x, y, yaw, pcov), (vx, vy, wz, _) = robot
        r = self._mounts[sensor][1]
        c, s = math.cos(yaw), math.sin(yaw)
        p = np.array([x + c * r[0] - s * r[1], y + s * r[0] + c * r[1]])
        rel = p - self.map_line.center
        n, d = self.map_line.normal, self.map_line.direction
        dp_dyaw = np.array([-s * r[0] - c * r[1], c * r[0] - s * r[1]])
        jac = np.array([n[0], n[1], float(n @ dp_dyaw)])
        v_map = np.array([[c, -s], [s, c]]) @ np.array([vx - wz * r[1], vy + wz * r[0]])
        return float(n @ rel), float(d @ rel), float(jac @ pcov @ jac), float(n @ v_map)

    def _observe(self, switch):
        """A switch as an observation of the edge it crossed (or why not)."""
        cfg = self.cfg
        geo = self._sensor_geometry(switch.sensor, switch.t)
        if geo is None:
            return self._record(switch, '', math.nan, math.nan, math.nan, NO_POSE)
        lateral, along, var_pose, lat_speed = geo
        var = var_pose + lat_speed ** 2 * switch.var_t + cfg.observation_floor_sigma_m ** 2
        edge = min(EDGE_NAMES, key=lambda e: abs(lateral - self._offset(e, along)))
        inward = -1.0 if edge == LEFT else 1.0      # lateral direction into the belt
        crossing = lat_speed * inward * (1.0 if switch.entering else -1.0)
        if self._line_at_rest(switch.t):
            outcome = LINE_AT_REST
        elif abs(along) > 0.5 * self.map_line.length - cfg.line_end_margin_m:
            outcome = OFF_LINE_END
        elif abs(lateral - self._offset(edge, along)) > cfg.max_edge_distance_m:
            outcome = FAR
        elif abs(lat_speed) < cfg.min_crossing_speed_mps:
            outcome = SLOW
        elif crossing < cfg.min_crossing_speed_mps:
            outcome = WRONG_DIRECTION
        else:
            ok, nis = self.edges[edge].update(switch.t, along, lateral, var)
            return self._record(switch, edge, lateral, along, var,
                                ACCEPTED if ok else GATED, nis)
        return self._record(switch, edge, lateral, along, var, outcome)

    def _offset(self, edge, along):
        f = self.edges[edge]
        return float(f.x[0] + f.x[1] * along)

    def _record(self, switch, edge, lateral, along, var, outcome, nis=math.nan):
        obs = EdgeObservation(switch.sensor, switch.t, edge, lateral, along, var, outcome, nis)
        self.counts[switch.sensor].outcomes[outcome] += 1
        if not edge or outcome not in (ACCEPTED, GATED):
            self.unassigned[outcome] += 1
        self.history.append(obs)
        del self.history[:-200]
        return obs

    # ------------------------------------------------------------------ output
    def estimate(self):
        """``{edge name: EdgeState}``."""
        return {name: f.state() for name, f in self.edges.items()}

    def line(self):
        """The estimated line as a LineGeometry (the map's length)."""
        left, right = self.edges[LEFT].x, self.edges[RIGHT].x
        return line_from_edges(self.map_line, float(left[0]), float(right[0]),
                               float(left[1]), float(right[1]))


def line_from_edge_fields(center_xy, yaw, length, width, names, offsets, slopes):
    """The line of a LineEdges message's fields: the reference line's centre (m), yaw (rad),
    length (m), the map's width (m, only for edges the message lacks) and per edge name its
    offset (m) and slope (m/m). ValueError when a value is not finite or the edges cross."""
    ref = LineGeometry(center=np.asarray(center_xy, dtype=float).reshape(2),
                       length=float(length), width=float(width), yaw=float(yaw))
    edges = {LEFT: (0.5 * ref.width, 0.0), RIGHT: (-0.5 * ref.width, 0.0)}
    for name, offset, slope in zip(names, offsets, slopes):
        if name in edges:
            edges[name] = (float(offset), float(slope))
    values = [*ref.center, ref.yaw, ref.length, *edges[LEFT], *edges[RIGHT]]
    if not (_finite(*values) and ref.length > 0):
        raise ValueError(f'line edges not finite: {values}')
    return line_from_edges(ref, edges[LEFT][0], edges[RIGHT][0], edges[LEFT][1],
                           edges[RIGHT][1])
