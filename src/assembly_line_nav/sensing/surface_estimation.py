"""Absolute surface velocity under each wheel from the optic-flow sensors (paper Sec. IV-A).

Pure core of the ``surface_velocity_estimator`` node: numpy arrays and floats in, time passed in,
no rospy. Frames: ``base_footprint`` (x forward, y left) for the robot, ``map`` for the line.

Per sensor measurement (velocity of the GROUND relative to the SENSOR, in the sensor's frame):

1. rotate it into base_footprint with the sensor's mounting rotation (vectors: rotation only);
2. eq. 2b with the rotation term: the sensor moves at ``v_robot + w x r_sensor``, so the
   absolute ground velocity at the sensor is ``v_abs = R v_rel + v_robot + w x r_sensor``
   (still expressed in base_footprint axes); its covariance adds the robot twist's covariance
   mapped to the sensor point;
3. place the sensor in map with the robot's pose and sort it: over the line (inside the line's
   rectangle shrunk by ``sensor_margin_m``), over the static floor (outside it grown by the
   margin), or on the edge band (ignored);
4. over the line, split ``v_abs`` into the component along the line's known direction of motion
   (the measurement of the belt speed: the belt is a rigid translating surface that can only
   move along its length, which the estimator uses as a constraint) and the component across
   it, which must be zero: a measurement whose cross component is more than ``cross_gate_sigma``
   standard deviations off is rejected as inconsistent and counted.

Every accepted along-line measurement goes to the CUSUM detector (line_state), which decides
whether the line moves. At each ``update(t)`` the measurements accepted since the last update are
fused into one (information-weighted) and the steady-state Kalman filter (surface_kalman) is
stepped; when the detector has decided a change, the filter
restarts at the detector's estimate of the speed since the change (zero when the line stopped),
so that the on/off steps of the line do not wait for the low pass. Each wheel whose contact
point (its steering axis) lies over the line, with hysteresis, gets the belt velocity (zero
while the line is at rest), the others zero with a small covariance. A wheel on the line is
``stale`` when neither an accepted measurement from a sensor over the line nor a sample of the
start/stop watch on the belt's displacement (below; it needs no separate velocity) is younger
than ``measurement_timeout_s`` (with a separate velocity source older than
``velocity_timeout_s`` no measurement can be used, and their age counts from now), and every
wheel is stale when the robot's pose is older than ``odom_timeout_s``: the controller then stops
the robot. While a detected ramp is followed on its model (below) no wheel goes stale for want of
new measurements.

The robot's velocity in eq. 2b normally comes with its pose (:meth:`add_robot_state`). With
``velocity_from_odom=False`` it comes from its own source instead (:meth:`add_robot_velocity`,
e.g. the scan matcher's absolute velocity) while the pose still comes from the odometry. Use it
whenever the pose source's twist is itself computed from this estimate, as the rectified
odometry (eq. 3) is: that closes an algebraic loop in which every wrong surface speed is
self-consistent, because the optic flow then measures exactly the error that the robot's
velocity carries. A separate velocity is often published late (the scan matcher's smoothed one
is stamped about 0.16 s back), so a measurement newer than the newest velocity waits
(``DEFERRED``) until a velocity at or after its stamp arrives, and is then used with the
velocity interpolated at its own stamp. Holding the old velocity instead would pair the flow
of one instant with the robot velocity of another: when the compensated controller changes the
robot's velocity, that mismatch reads as a change of the belt, which the controller answers,
and the loop oscillates. A measurement still waiting after ``velocity_timeout_s`` is lost
(``NO_ROBOT_STATE``).
"""
import bisect
import math
from dataclasses import dataclass, field, replace

import numpy as np

from assembly_line_nav.common.se2 import interpolate_pose, rotation_2d, wrap_angle
from assembly_line_nav.sensing.line_motion_model import (
    START,
    LineMotionConfig,
    RampTracker,
    catch_up_speed,
)
from assembly_line_nav.sensing.line_state import LineStateDetector
from assembly_line_nav.sensing.surface_kalman import (
    PAPER_MEASUREMENT_SIGMA_MPS,
    SteadyStateSurfaceFilter,
    SurfaceFilterConfig,
    fuse_measurements,
    quality_weight,
)

# reasons add_measurement gives back; every one but ACCEPTED / FLOOR loses the measurement
ACCEPTED = 'accepted'             # over the line, used for the belt speed
FLOOR = 'floor'                   # over the static floor: consistency check only
EDGE = 'edge'                     # too close to the line's edge to tell: ignored
OVER_LINE = 'over_line'           # classify_over_line: inside the line, away from its edge
NO_TRANSFORM = 'no_transform'     # the sensor's mounting pose is not known yet
NOT_FINITE = 'not_finite'         # NaN/inf velocity or covariance
LOW_QUALITY = 'low_quality'       # quality below quality_weight_zero_below
NO_ROBOT_STATE = 'no_robot_state'  # no robot pose/velocity near the measurement's stamp
DEFERRED = 'deferred'             # waits for the separate velocity source to reach its stamp
INCONSISTENT = 'inconsistent'     # the belt cannot move sideways: cross component too large
IMPLAUSIBLE = 'implausible'       # absolute surface speed above max_plausible_speed_mps
MAX_DEFERRED = 500                # measurements waiting for the velocity, at most
TIME_JUMP_BACK_S = 1.0            # update's time this far back resets the estimator
#: No floor moves faster than this (m/s): 5 times the fastest line of the project's scenarios
#: (0.20 m/s, config/scenarios/*.yaml; the world file carries no line speed). A measurement of
#: a faster absolute surface velocity is refused (IMPLAUSIBLE), so the published velocity never
#: exceeds it either: it is a weighted mean of accepted measurements.
DEFAULT_MAX_PLAUSIBLE_SPEED_MPS = 1.0
REJECT_REASONS = (NO_TRANSFORM, NOT_FINITE, LOW_QUALITY, NO_ROBOT_STATE, INCONSISTENT,
                  IMPLAUSIBLE)


@dataclass(frozen=True)
class EstimatorConfig:
    """Parameters of :class:`SurfaceVelocityEstimator` (SI units; see the node's docstring)."""

    filter: SurfaceFilterConfig = field(default_factory=SurfaceFilterConfig)
    motion: LineMotionConfig = field(default_factory=LineMotionConfig)
    detect_speed_mps: float = 0.05
    detect_threshold: float = 16.0
    bidirectional: bool = True
    measurement_timeout_s: float = 0.3
    odom_timeout_s: float = 0.2
    default_measurement_sigma_mps: float = PAPER_MEASUREMENT_SIGMA_MPS   # one home: 0.03
    min_measurement_sigma_mps: float = 0.005
    quality_weight_zero_below: int = 0
    quality_weight_full_at: int = 0
    wheel_hysteresis_m: float = 0.02
    # The wheels' on-line flags (and velocities) are those of their positions this far ahead
    # along the robot's motion: a wheel crossing an edge needs its steering turned by
    # atan(v_line / v_robot) (18 deg at 0.10 / 0.30 m/s: 0.18 s at the steering's 40 rad/s^2),
    # so its new floor is announced half of that, plus the pose's and the cycle's delay,
    # before it arrives. A base at rest is unaffected.
    wheel_lead_s: float = 0.12
    sensor_margin_m: float = 0.02
    cross_gate_sigma: float = 5.0
    cross_line_sigma_mps: float = 0.002
    off_line_sigma_mps: float = 0.001
    gate_output_by_line_state: bool = True
    reset_on_change: bool = True
    odom_history: int = 100
    velocity_from_odom: bool = True
    velocity_timeout_s: float = 0.4
    max_plausible_speed_mps: float = DEFAULT_MAX_PLAUSIBLE_SPEED_MPS

    def __post_init__(self):
        positive = ('detect_speed_mps', 'detect_threshold', 'measurement_timeout_s',
                    'odom_timeout_s', 'velocity_timeout_s', 'max_plausible_speed_mps',
                    'default_measurement_sigma_mps', 'min_measurement_sigma_mps',
                    'cross_gate_sigma', 'cross_line_sigma_mps', 'off_line_sigma_mps')
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
        for name in ('wheel_hysteresis_m', 'sensor_margin_m', 'wheel_lead_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f'{name} must be >= 0, got {value!r}')
        if not (0 <= self.quality_weight_zero_below <= 255
                and 0 <= self.quality_weight_full_at <= 255):
            raise ValueError('quality_weight_zero_below and quality_weight_full_at must lie in '
                             '0..255')
        if self.odom_history < 2:
            raise ValueError('odom_history must be >= 2')


@dataclass
class SensorStatus:
    """Running health of one optic-flow sensor, for /diagnostics."""

    name: str
    received: int = 0
    accepted: int = 0
    floor: int = 0
    edge: int = 0
    rejected: dict = field(default_factory=lambda: dict.fromkeys(REJECT_REASONS, 0))
    last_stamp: float = None          # s, last measurement received
    last_used_stamp: float = None     # s, last measurement accepted over the line
    last_quality: int = None
    last_sigma_mps: float = None      # sqrt of the largest eigenvalue of its covariance
    last_status: str = None
    last_abs_velocity: np.ndarray = None   # (2,) m/s in base_footprint
    over_line: bool = False
    mean_interval_s: float = None     # EMA of the time between measurements
    consistency: float = 1.0          # EMA of the normalised squared residual (1 when healthy)

    @property
    def rate_hz(self):
        if not self.mean_interval_s:
            return 0.0
        return 1.0 / self.mean_interval_s

    def age(self, t):
        return math.inf if self.last_stamp is None else t - self.last_stamp

    def snapshot(self):
        """A copy that later measurements do not change (for /diagnostics)."""
        return replace(self, rejected=dict(self.rejected))


@dataclass(frozen=True)
class SurfaceEstimate:
    """Output of :meth:`SurfaceVelocityEstimator.update`, arrays in wheel order."""

    stamp: float
    wheel_names: tuple
    velocity: np.ndarray        # (N, 2) m/s, absolute surface velocity in base_footprint
    covariance: np.ndarray      # (N, 2, 2) m^2/s^2
    on_line: np.ndarray         # (N,) bool
    line_moving: np.ndarray     # (N,) bool: on the line and the line is sensed as moving
    stale: np.ndarray           # (N,) bool
    line_state_moving: bool     # the detector's state
    line_speed: float           # m/s, filtered belt speed along its direction (unfiltered
    line_speed_var: float       # by the on/off gate), and its variance
    raw_speed: float            # m/s, the fused measurement of this update (nan if none)
    raw_speed_var: float
    line_direction: np.ndarray  # (2,) unit direction of the belt in base_footprint (nan if
    odom_fresh: bool            # no robot pose); a robot pose within odom_timeout_s
    line_fresh: bool            # an accepted over-line measurement, or a sample of the start/stop
    #                             watch, within measurement_timeout_s
    line_age_s: float           # age of the newest accepted over-line measurement (inf: never)


def absolute_surface_velocity(v_rel_base, sensor_xy, twist):
    """Eq. 2b with the rotation term, in base_footprint axes.

    :param v_rel_base: (2,) velocity of the ground relative to the sensor, base axes (m/s)
    :param sensor_xy: (2,) sensor position in base_footprint (m)
    :param twist: (vx, vy, wz) robot's absolute velocity in base_footprint (m/s, rad/s)
    :return: (2,) absolute ground velocity at the sensor, base axes (m/s)
    """
    vx, vy, wz = twist
    return np.array([v_rel_base[0] + vx - wz * sensor_xy[1],
                     v_rel_base[1] + vy + wz * sensor_xy[0]])


def relative_ground_velocity(v_surface_base, sensor_xy, twist):
    """Inverse of :func:`absolute_surface_velocity`: what a sensor at ``sensor_xy`` sees.

    :return: (2,) velocity of the ground relative to the sensor, base axes (m/s); rotate it with
        the sensor's mounting rotation transposed to get the sensor-frame reading.
    """
    vx, vy, wz = twist
    return np.array([v_surface_base[0] - vx + wz * sensor_xy[1],
                     v_surface_base[1] - vy - wz * sensor_xy[0]])


def is_plausible(v_abs, max_speed_mps):
    """Whether an absolute surface velocity (2,) is no faster than ``max_speed_mps``."""
    return math.hypot(float(v_abs[0]), float(v_abs[1])) <= max_speed_mps


def point_velocity_jacobian(point_xy):
    """(2, 3) Jacobian of the velocity of a body point with respect to (vx, vy, wz)."""
    return np.array([[1.0, 0.0, -point_xy[1]], [0.0, 1.0, point_xy[0]]])


def point_velocity_covariance(point_xy, twist_cov):
    """(2, 2) covariance of a body point's velocity from the (3, 3) twist covariance."""
    jac = point_velocity_jacobian(point_xy)
    return jac @ np.asarray(twist_cov, dtype=float) @ jac.T


def reading_covariance(cov, default_sigma_mps):
    """(2, 2) symmetric covariance of a sensor-frame reading, or None if not finite.

    Only the (x, y) block of ``cov`` is used. None, all zeros or a negative variance mean
    unknown: ``default_sigma_mps`` on both axes.
    """
    if cov is None:
        return np.eye(2) * default_sigma_mps ** 2
    c = np.asarray(cov, dtype=float)
    cxx, cxy, cyy = float(c[0, 0]), 0.5 * float(c[0, 1] + c[1, 0]), float(c[1, 1])
    if not (math.isfinite(cxx) and math.isfinite(cxy) and math.isfinite(cyy)):
        return None
    if cxx < 0 or cyy < 0 or (cxx == 0 and cyy == 0 and cxy == 0):
        return np.eye(2) * default_sigma_mps ** 2
    return np.array([[cxx, cxy], [cxy, cyy]])


def rotate_covariance(rotation, cov):
    """``R C R^T`` (symmetric) of a (2, 2) covariance under a (2, 2) rotation."""
    rotated = rotation @ cov @ rotation.T
    return 0.5 * (rotated + rotated.T)


def _eigenvalues_2x2(cov):
    """(smallest, largest) eigenvalue of a symmetric (2, 2) matrix (closed form)."""
    pxx, pxy, pyy = float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])
    half_tr, det = 0.5 * (pxx + pyy), pxx * pyy - pxy * pxy
    root = math.sqrt(max(0.0, half_tr * half_tr - det))
    return half_tr - root, half_tr + root


def floored_covariance(cov, min_sigma_mps):
    """``cov`` raised so that its smallest standard deviation is at least ``min_sigma_mps``
    (the deficit is added to both variances, which keeps the principal axes)."""
    deficit = min_sigma_mps ** 2 - _eigenvalues_2x2(cov)[0]
    return cov + deficit * np.eye(2) if deficit > 0 else cov


def largest_sigma(cov):
    """Square root of the largest eigenvalue of a (2, 2) covariance (m/s for a velocity)."""
    return math.sqrt(max(0.0, _eigenvalues_2x2(cov)[1]))


def normalised_squared_error(v, cov):
    """``v^T cov^-1 v``, the squared Mahalanobis length of (2,) ``v`` under a (2, 2) ``cov``."""
    vx, vy = float(v[0]), float(v[1])
    pxx, pxy, pyy = float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])
    return (pyy * vx * vx - 2.0 * pxy * vx * vy + pxx * vy * vy) / (pxx * pyy - pxy * pxy)


def sensor_position_in_map(pose, sensor_xy):
    """(x, y) in map of a point at ``sensor_xy`` in base_footprint of a robot at ``pose``
    (x, y, yaw)."""
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    sx, sy = float(sensor_xy[0]), float(sensor_xy[1])
    return x + c * sx - s * sy, y + s * sx + c * sy


def classify_over_line(line, point_map, margin):
    """Where a sensor looks: OVER_LINE (inside the line shrunk by ``margin``), FLOOR (outside it
    grown by ``margin``) or EDGE (the band between, where it cannot tell).

    :param line: line_world.LineGeometry
    :param point_map: (2,) sensor position in map (m)
    :param margin: half width of the edge band (m), >= 0
    """
    c, s = math.cos(line.yaw), math.sin(line.yaw)
    rx, ry = point_map[0] - float(line.center[0]), point_map[1] - float(line.center[1])
    along, across = abs(rx * c + ry * s), abs(-rx * s + ry * c)
    hl, hw = 0.5 * line.length, 0.5 * line.width
    if along <= hl - margin and across <= hw - margin:
        return OVER_LINE
    if along <= hl + margin and across <= hw + margin:
        return EDGE
    return FLOOR


def split_along_line(v_abs, cov, yaw, line):
    """Components of an absolute surface velocity along and across the line.

    :param v_abs: (2,) absolute surface velocity in base_footprint axes (m/s)
    :param cov: its (2, 2) covariance
    :param yaw: the robot's yaw in map (rad)
    :param line: line_world.LineGeometry
    :return: ``(along, across, var_along, var_across)``, m/s and m^2/s^2
    """
    # the line's direction and normal in base axes: R(yaw)^T d, R(yaw)^T n
    c, s = math.cos(line.yaw - yaw), math.sin(line.yaw - yaw)
    ax, ay = float(v_abs[0]), float(v_abs[1])
    pxx, pxy, pyy = float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])
    along, across = c * ax + s * ay, -s * ax + c * ay
    var_along = c * c * pxx + 2.0 * c * s * pxy + s * s * pyy
    var_across = s * s * pxx - 2.0 * c * s * pxy + c * c * pyy
    return along, across, var_along, var_across


def _valid_cov(cov):
    """A (3, 3) twist covariance, or None if absent, non-finite or with a negative variance."""
    if cov is None:
        return None
    cov = np.asarray(cov, dtype=float).reshape(3, 3)
    if not np.all(np.isfinite(cov)) or np.any(np.diag(cov) < 0):
        return None
    return cov


def pose_ahead(state, dt):
    """(x, y, yaw) of ``state`` (x, y, yaw, vx, vy, wz: map pose, body twist) moved on by its
    twist for ``dt`` s (straight, at the start heading: the steps here are a fraction of a s)."""
    x, y, yaw, vx, vy, wz = state
    dxy = rotation_2d(yaw) @ np.array([vx, vy]) * dt
    return x + dxy[0], y + dxy[1], wrap_angle(yaw + wz * dt)


class SurfaceVelocityEstimator:
    """Per-wheel absolute surface velocity, on-line flags, line state and staleness.

    :param wheel_names: names in output order (RobotGeometry.wheel_names)
    :param wheel_xy: (N, 2) wheel contact points (steering axes) in base_footprint (m)
    :param line: line_world.LineGeometry of the moving line, in map
    :param config: :class:`EstimatorConfig`
    """

    def __init__(self, wheel_names, wheel_xy, line, config=None):
        self.config = config or EstimatorConfig()
        self.wheel_names = tuple(wheel_names)
        self.wheel_xy = np.asarray(wheel_xy, dtype=float).reshape(len(self.wheel_names), 2)
        self.line = line
        self._line_center = (float(line.center[0]), float(line.center[1]))
        self._line_dir = tuple(float(v) for v in line.direction)
        self._line_normal = tuple(float(v) for v in line.normal)
        self.filter = SteadyStateSurfaceFilter(self.config.filter)
        self.detector = LineStateDetector(self.config.detect_speed_mps,
                                          self.config.detect_threshold,
                                          self.config.bidirectional)
        self.sensors = {}            # name -> SensorStatus
        self._mounts = {}            # name -> (R (3, 3), xy (2,))
        self._pending = []           # (t, along, r_along) accepted since the last update
        self._odom_t = []            # ascending stamps
        self._odom = []              # (x, y, yaw, vx, vy, wz, twist_cov (3, 3) or None)
        self._vel_t = []             # ascending stamps of the separate velocity source
        self._vel = []               # (vx, vy, wz, twist_cov (3, 3) or None)
        self._deferred = []          # add_measurement arguments waiting for the velocity
        self._on_line = np.zeros(len(self.wheel_names), dtype=bool)
        self._last_used_t = None
        self._changed = False        # the detector changed state since the last update
        self._last_update_t = None
        self.updates = 0
        self.time_resets = 0         # resets because update's time jumped backwards
        self.tracker = RampTracker(self.config.motion)
        self._cusum_hold_until = -math.inf   # s, the detector is fed later stamps only
        self.scan_poses = 0
        self.motion_events = []      # (t, 'detected' | 'settled', Ramp), the node logs them
        self._published = []         # (t, published belt speed) of the last updates

    # ----------------------------------------------------------------------------- inputs
    def set_sensor_pose(self, name, rotation, position):
        """Mounting pose of sensor ``name`` in base_footprint: rotation (3, 3), position (3,)."""
        rotation = np.asarray(rotation, dtype=float).reshape(3, 3)
        position = np.asarray(position, dtype=float).reshape(3)
        if not (np.all(np.isfinite(rotation)) and np.all(np.isfinite(position))):
            raise ValueError(f'sensor {name}: mounting pose is not finite')
        if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-6):
            raise ValueError(f'sensor {name}: mounting rotation is not orthonormal')
        self._mounts[name] = (rotation, position[:2].copy())
        self.sensors.setdefault(name, SensorStatus(name))

    def has_sensor_pose(self, name):
        return name in self._mounts

    def set_line(self, line):
        """Replace the line's geometry (line_world.LineGeometry), e.g. by the edges estimated
        online (sensing/line_edge_estimation): which wheels and sensors stand on the line is
        decided on it from the next measurement and update on."""
        self.line = line
        self._line_center = (float(line.center[0]), float(line.center[1]))
        self._line_dir = tuple(float(v) for v in line.direction)
        self._line_normal = tuple(float(v) for v in line.normal)

    def reset(self):
        """Forget every measurement, robot state, the filter and the detector; keep the config
        and the mounting poses (for a clock that jumped backwards)."""
        mounts, resets = self._mounts, self.time_resets
        self.__init__(self.wheel_names, self.wheel_xy, self.line, self.config)
        self._mounts, self.time_resets = mounts, resets
        for name in mounts:
            self.sensors[name] = SensorStatus(name)

    def add_robot_state(self, t, pose, twist, twist_cov=None):
        """Robot pose (x, y, yaw) in map and absolute twist (vx, vy, wz) in base_footprint at t.

        ``twist_cov`` is the (3, 3) covariance of (vx, vy, wz), or None. Returns False (and
        keeps nothing) for non-finite input. With ``velocity_from_odom=False`` the twist only
        extrapolates the pose; eq. 2b takes the one given to :meth:`add_robot_velocity`.
        """
        values = (float(t), *map(float, pose), *map(float, twist))
        if not all(math.isfinite(v) for v in values):
            return False
        self._insert(self._odom_t, self._odom, values[0], (*values[1:], _valid_cov(twist_cov)))
        return True

    def add_robot_velocity(self, t, twist, twist_cov=None):
        """Absolute twist (vx, vy, wz) in base_footprint at t from the separate velocity
        source (``velocity_from_odom=False``). Returns False (keeping nothing) for non-finite
        input."""
        values = (float(t), *map(float, twist))
        if not all(math.isfinite(v) for v in values):
            return False
        self._insert(self._vel_t, self._vel, values[0], (*values[1:], _valid_cov(twist_cov)))
        if self._deferred:
            newest = self._vel_t[-1]
            ready = [m for m in self._deferred if m[1] <= newest]
            self._deferred = [m for m in self._deferred if m[1] > newest]
            for args in ready:
                self._use_measurement(*args)
        return True

    def _insert(self, stamps, samples, t, sample):
        """Keep ``sample`` at stamp t in the ascending history, at most odom_history long."""
        i = bisect.bisect_left(stamps, t)
        if i < len(stamps) and stamps[i] == t:
            samples[i] = sample
        else:
            stamps.insert(i, t)
            samples.insert(i, sample)
        excess = len(stamps) - self.config.odom_history
        if excess > 0:
            del stamps[:excess]
            del samples[:excess]

    def _velocity_at(self, t):
        """Separate-source twist interpolated at t (held, not extrapolated, beyond the ends
        for up to velocity_timeout_s): ``(vx, vy, wz, twist_cov)`` or None."""
        stamps, samples = self._vel_t, self._vel
        if not stamps:
            return None
        i = bisect.bisect_left(stamps, t)
        if i == len(stamps) or i == 0 or stamps[i] == t:
            j = min(i, len(stamps) - 1)
            return samples[j] if abs(t - stamps[j]) <= self.config.velocity_timeout_s else None
        t0, t1 = stamps[i - 1], stamps[i]
        a = (t - t0) / (t1 - t0)
        s0, s1 = samples[i - 1], samples[i]
        cov = s1[3] if s1[3] is not None else s0[3]
        return (*(s0[k] + a * (s1[k] - s0[k]) for k in range(3)), cov)

    def robot_state_at(self, t):
        """Interpolated (or briefly extrapolated) robot state at t, or None.

        :return: ``(x, y, yaw, vx, vy, wz, twist_cov)`` or None when no pose lies within
            ``odom_timeout_s`` of t (or, with ``velocity_from_odom=False``, no separate
            velocity within ``velocity_timeout_s``).
        """
        state = self._odom_state_at(t)
        if state is None or self.config.velocity_from_odom:
            return state
        velocity = self._velocity_at(t)
        return None if velocity is None else (*state[:3], *velocity)

    @staticmethod
    def _output_state(pose, separate):
        """The robot state the output is placed with (``pose``: ``_odom_state_at(t)``;
        ``separate``: ``_velocity_at(t)``, None when late or unused), or None without a pose.
        The twist only moves the wheels ahead by ``wheel_lead_s``: the separate velocity while it
        is fresh, else the pose source's own twist (eq. 2b alone needs the separate one)."""
        if pose is None or separate is None:
            return pose
        return (*pose[:3], *separate)

    def _odom_state_at(self, t):
        """Odometry state (pose and its twist) interpolated or briefly extrapolated at t."""
        if not self._odom_t:
            return None
        max_age = self.config.odom_timeout_s
        i = bisect.bisect_left(self._odom_t, t)
        if i == len(self._odom_t):
            t0 = self._odom_t[-1]
            if t - t0 > max_age:
                return None
            state = self._odom[-1]
            return (*pose_ahead(state[:6], t - t0), *state[3:])
        if i == 0 or self._odom_t[i] == t:
            if self._odom_t[i] - t > max_age:
                return None
            return self._odom[i]
        t0, t1 = self._odom_t[i - 1], self._odom_t[i]
        a = (t - t0) / (t1 - t0)
        s0, s1 = self._odom[i - 1], self._odom[i]
        x, y, yaw = interpolate_pose(s0, s1, a).tolist()
        vx, vy, wz = (s0[k] + a * (s1[k] - s0[k]) for k in (3, 4, 5))
        cov = s1[6] if s1[6] is not None else s0[6]
        return (x, y, yaw, vx, vy, wz, cov)

    def add_measurement(self, name, t, v_rel, cov=None, quality=None):
        """One optic-flow measurement.

        :param name: sensor (frame) name, e.g. ``optic_fl``
        :param t: stamp (s)
        :param v_rel: (2,) or (3,) velocity of the ground relative to the sensor, sensor frame
            (the z component is ignored: the flow measures the floor plane)
        :param cov: (2, 2) or larger covariance of v_rel in the sensor frame (m^2/s^2); None,
            all zeros or a negative diagonal mean unknown: ``default_measurement_sigma_mps``
        :param quality: sensor quality 0..255, or None if unknown
        :return: one of the status strings of this module (ACCEPTED, FLOOR, EDGE, DEFERRED or a
            reason)
        """
        status = self.sensors.get(name)
        if status is None:
            status = self.sensors[name] = SensorStatus(name)
        status.received += 1
        if status.last_stamp is not None and t > status.last_stamp:
            dt = t - status.last_stamp
            status.mean_interval_s = (dt if status.mean_interval_s is None
                                      else 0.9 * status.mean_interval_s + 0.1 * dt)
        status.last_stamp = t if status.last_stamp is None else max(status.last_stamp, t)
        status.last_quality = quality
        if self.config.motion.enabled:
            self._feed_flow(name, t, v_rel, cov, quality)
        if not self.config.velocity_from_odom and (not self._vel_t or t > self._vel_t[-1]):
            if len(self._deferred) >= MAX_DEFERRED:
                dropped = self._deferred.pop(0)
                self._reject(self.sensors[dropped[0]], NO_ROBOT_STATE)
            self._deferred.append((name, t, v_rel, cov, quality))
            status.last_status = DEFERRED
            return DEFERRED
        return self._use_measurement(name, t, v_rel, cov, quality)

    def _feed_flow(self, name, t, v_rel, cov, quality):
        """The relative flow along the line in map, for the belt's displacement (no robot
        velocity needed: it does not wait). Its variance is floored and down-weighted as in
        :meth:`_reading_in_base`."""
        cfg = self.config
        mount = self._mounts.get(name)
        pose = self._odom_state_at(t) if mount is not None else None
        weight = quality_weight(quality, cfg.quality_weight_zero_below,
                                cfg.quality_weight_full_at)
        cov_sensor = reading_covariance(cov, cfg.default_measurement_sigma_mps)
        if pose is None or weight <= 0.0 or cov_sensor is None:
            return
        # the line's direction in the sensor's frame: R_mount^T R(yaw)^T d
        c, s = math.cos(self.line.yaw - pose[2]), math.sin(self.line.yaw - pose[2])
        u = mount[0][:2, :2].T @ np.array([c, s])
        along = float(u[0] * float(v_rel[0]) + u[1] * float(v_rel[1]))
        var = max(float(u @ cov_sensor @ u), cfg.min_measurement_sigma_mps ** 2) / weight
        if math.isfinite(along) and math.isfinite(t):
            self.tracker.belt.add_flow(name, t, along, var)

    def add_scan_pose(self, t, pose):
        """The scan matcher's pose (x, y, yaw) in map at t, one per scan, for the belt's
        displacement (line_motion_model). Returns False (keeping nothing) for non-finite input.
        """
        values = (float(t), *map(float, pose))
        if not all(math.isfinite(v) for v in values):
            return False
        d = self.line.direction
        positions = {}
        for name, (_, sensor_xy) in self._mounts.items():
            p = sensor_position_in_map(values[1:], sensor_xy)
            if classify_over_line(self.line, p, self.config.sensor_margin_m) == OVER_LINE:
                positions[name] = p[0] * float(d[0]) + p[1] * float(d[1])
        self.tracker.belt.add_pose(values[0] - self.config.motion.pose_delay_s, positions)
        self.scan_poses += 1
        return True

    @staticmethod
    def _reject(status, reason):
        status.rejected[reason] += 1
        status.last_status = reason
        return reason

    def _use_measurement(self, name, t, v_rel, cov, quality):
        """The rest of :meth:`add_measurement`, once the robot state at t can be known."""
        status = self.sensors[name]
        reading = self._reading_in_base(name, t, v_rel, cov, quality)
        if isinstance(reading, str):
            return self._reject(status, reading)
        v_base, cov_base, sensor_xy = reading
        robot = self.robot_state_at(t)
        if robot is None:
            return self._reject(status, NO_ROBOT_STATE)
        x, y, yaw, vx, vy, wz, twist_cov = robot
        v_abs = absolute_surface_velocity(v_base, sensor_xy, (vx, vy, wz))
        if twist_cov is not None:
            cov_base = cov_base + point_velocity_covariance(sensor_xy, twist_cov)
        status.last_abs_velocity = v_abs
        status.last_sigma_mps = largest_sigma(cov_base)
        if not is_plausible(v_abs, self.config.max_plausible_speed_mps):
            return self._reject(status, IMPLAUSIBLE)
        place = classify_over_line(self.line, sensor_position_in_map((x, y, yaw), sensor_xy),
                                   self.config.sensor_margin_m)
        status.over_line = place == OVER_LINE
        if place == EDGE:
            status.edge += 1
            status.last_status = EDGE
            return EDGE
        if place == FLOOR:
            # static floor: the absolute velocity must be zero (checks the robot's velocity)
            # (per degree of freedom: 1 when healthy)
            nis = normalised_squared_error(v_abs, cov_base) / 2.0
            status.consistency = 0.98 * status.consistency + 0.02 * nis
            status.floor += 1
            status.last_status = FLOOR
            return FLOOR
        return self._use_over_line(status, t, v_abs, cov_base, yaw)

    def _reading_in_base(self, name, t, v_rel, cov, quality):
        """A sensor-frame reading as ``(v (2,), cov (2, 2), sensor_xy (2,))`` in base axes
        (covariance defaulted, floored and down-weighted by quality), or a reject reason."""
        cfg = self.config
        mount = self._mounts.get(name)
        if mount is None:
            return NO_TRANSFORM
        ux, uy = float(v_rel[0]), float(v_rel[1])
        if not (math.isfinite(t) and math.isfinite(ux) and math.isfinite(uy)):
            return NOT_FINITE
        weight = quality_weight(quality, cfg.quality_weight_zero_below,
                                cfg.quality_weight_full_at)
        if weight <= 0.0:
            return LOW_QUALITY
        cov_sensor = reading_covariance(cov, cfg.default_measurement_sigma_mps)
        if cov_sensor is None:
            return NOT_FINITE
        rot, sensor_xy = mount
        # rotation only for vectors; the z row of the flow is zero
        rot2 = rot[:2, :2]
        cov_base = floored_covariance(rotate_covariance(rot2, cov_sensor),
                                      cfg.min_measurement_sigma_mps) / weight
        return rot2 @ np.array([ux, uy]), cov_base, sensor_xy

    def _use_over_line(self, status, t, v_abs, cov, yaw):
        """A measurement over the line: gated on its cross component, then to the detector and
        to the next update's fused batch."""
        along, cross, r_along, r_cross = split_along_line(v_abs, cov, yaw, self.line)
        nis_cross = cross * cross / r_cross
        status.consistency = 0.98 * status.consistency + 0.02 * nis_cross
        if nis_cross > self.config.cross_gate_sigma ** 2:
            return self._reject(status, INCONSISTENT)
        self._pending.append((t, along, r_along))
        # the detector sees every measurement (the same evidence as the fused batch, but a
        # change point to the measurement, not to the update period), except those taken
        # during a ramp the belt's displacement detected (their velocity lags it)
        if t >= self._cusum_hold_until and self.detector.update(t, along, r_along):
            self._changed = True
        status.accepted += 1
        status.last_used_stamp = t
        status.last_status = ACCEPTED
        if self._last_used_t is None or t > self._last_used_t:
            self._last_used_t = t
        return ACCEPTED

    # ----------------------------------------------------------------------------- output
    def update(self, t):
        """Step the filter and the detector to time t and compute the per-wheel output.

        A time more than TIME_JUMP_BACK_S before the previous update's (a restarted simulation,
        a bag played again) first resets the estimator (:meth:`reset`, counted in
        ``time_resets``).
        """
        cfg = self.config
        if self._last_update_t is not None and t < self._last_update_t - TIME_JUMP_BACK_S:
            self.reset()
            self.time_resets += 1
        self._last_update_t = t
        self._expire_deferred(t)
        raw, raw_var = self._step_filter(t)
        self._step_motion(t)
        self.updates += 1
        moving = self.detector.moving
        ramp = self.tracker.ramp
        if ramp is not None:
            # following the detected ramp: its model, with the model's (larger) variance
            line_speed = ramp.speed(t)
            speed = line_speed + self._catch_up(t, ramp)
            speed_var = cfg.motion.model_speed_sigma_mps ** 2
        else:
            line_speed, speed_var = self.filter.speed, self.filter.variance(t)
            speed = line_speed if (moving or not cfg.gate_output_by_line_state) else 0.0
        pose = self._odom_state_at(t)
        separate = None if cfg.velocity_from_odom else self._velocity_at(t)
        # measurements wait for the separate velocity: while it is fresh their age counts from
        # its newest stamp; without it none can be used and the line's information ages from t
        ref_t = t if separate is None else min(t, self._vel_t[-1])
        line_age = math.inf if self._last_used_t is None else ref_t - self._last_used_t
        # the start/stop watch on the belt's displacement needs no separate velocity: while it
        # has a recent sample the line's state is known (a change would be detected)
        line_fresh = min(line_age, self._watch_age(t)) <= cfg.measurement_timeout_s
        self._remember_published(t, speed)
        robot = self._output_state(pose, separate)
        velocity, covariance, direction = self._wheel_output(robot, speed, speed_var)
        if robot is None:
            stale = np.ones(len(self.wheel_names), dtype=bool)
        else:
            # a detected ramp is followed on its model (learned size and ramp time), which needs
            # no new measurement until it hands over: late inputs during it stale nothing
            stale = self._on_line & (not line_fresh) & (ramp is None)
        on_line = self._on_line.copy()
        return SurfaceEstimate(
            stamp=t, wheel_names=self.wheel_names, velocity=velocity, covariance=covariance,
            on_line=on_line, line_moving=on_line & moving, stale=stale,
            line_state_moving=moving, line_speed=line_speed, line_speed_var=speed_var,
            raw_speed=raw, raw_speed_var=raw_var, line_direction=direction,
            odom_fresh=pose is not None, line_fresh=line_fresh, line_age_s=line_age)

    def _watch_age(self, t):
        """Age (s) of the newest sample of the belt's displacement (inf: none, or the
        start/stop test is off)."""
        samples = self.tracker.belt.t if self.config.motion.enabled else ()
        return t - samples[-1] if samples else math.inf

    def _remember_published(self, t, speed):
        """Keep the published belt speed of the last 3 s (the catch-up's integral)."""
        hist = self._published
        if hist and t <= hist[-1][0]:
            return
        hist.append((t, speed))
        if hist[0][0] < t - 3.0:
            del hist[:bisect.bisect_left(hist, (t - 3.0,))]

    def _catch_up(self, t, ramp):
        """The followed ramp's catch-up speed: its displacement since shortly before its onset
        less what the published speed has integrated since (line_motion_model)."""
        hist = self._published
        t_a = ramp.t0 - 0.05
        i = bisect.bisect_left(hist, (t_a,))
        if i == 0 or i >= len(hist):
            return 0.0
        # each published speed held until the next update
        published = sum(hist[k][1] * (hist[k + 1][0] - hist[k][0])
                        for k in range(i, len(hist) - 1))
        published += hist[i - 1][1] * (hist[i][0] - t_a) + hist[-1][1] * (t - hist[-1][0])
        return catch_up_speed(ramp.displacement(t_a, t) - published, self.config.motion)

    def _expire_deferred(self, t):
        """Measurements that waited longer than velocity_timeout_s are lost (NO_ROBOT_STATE)."""
        if not self._deferred:
            return
        oldest = t - self.config.velocity_timeout_s
        for name, stamp, *_ in self._deferred:
            if stamp < oldest:
                self._reject(self.sensors[name], NO_ROBOT_STATE)
        self._deferred = [m for m in self._deferred if m[1] >= oldest]

    def _step_filter(self, t):
        """Fuse the measurements accepted since the last update and step the filter to t;
        returns the fused measurement and its variance (nan, nan without one)."""
        if not self._pending:
            self.filter.step(t)
            return math.nan, math.nan
        values = [m[1] for m in self._pending]
        variances = [m[2] for m in self._pending]
        self._pending = []
        z, r = fuse_measurements(values, variances)
        self.filter.step(t, z, r)
        if self._changed and self.config.reset_on_change:
            # a detected change restarts the low pass: at the mean since the change point
            # when the line starts, at zero when it has stopped
            det = self.detector
            self.filter.reset(det.change_mean if det.moving and det.change_mean is not None
                              else 0.0)
        if self._changed:
            self.tracker.restart(self.detector.t_change)
        self._changed = False
        return z, r

    def _step_motion(self, t):
        """New samples of the belt's displacement: the start/stop test, or the refit of the
        ramp being followed; a settled ramp hands over to the filter."""
        if not self.config.motion.enabled:
            return
        tracker, det = self.tracker, self.detector
        if tracker.belt.process(t):
            if tracker.ramp is None:
                ramp = tracker.test(det.moving, self.filter.speed if det.moving else 0.0)
                if ramp is not None:
                    self.motion_events.append((t, 'detected', ramp))
                    toward = ramp.dv if ramp.kind == START else ramp.v_from
                    det.set_state(t, True, 1 if toward >= 0 else -1)
                    self._cusum_hold_until = math.inf
            elif self.config.motion.refit:
                tracker.refit()
        ramp = tracker.ramp
        if ramp is not None and ramp.settled(t, self.config.motion.settle_s):
            ramp = tracker.finish()
            self.motion_events.append((t, 'settled', ramp))
            self.filter.reset(ramp.v_to if ramp.kind == START else 0.0)
            if ramp.kind == START:
                det.set_state(t, True, 1 if ramp.v_to >= 0 else -1)
            else:
                det.set_state(t, False)
            self._cusum_hold_until = t

    def _wheel_output(self, robot, speed, speed_var):
        """Per-wheel velocity (N, 2), covariance (N, 2, 2) and the line's direction in base
        axes; updates the on-line flags (with hysteresis) when the robot's pose is known."""
        cfg = self.config
        n = len(self.wheel_names)
        velocity = np.zeros((n, 2))
        covariance = np.tile(np.eye(2) * cfg.off_line_sigma_mps ** 2, (n, 1, 1))
        if robot is None:
            return velocity, covariance, np.full(2, math.nan)
        rot_map = rotation_2d(robot[2])
        x, y, yaw = pose_ahead(robot[:6], cfg.wheel_lead_s)
        wheels_map = np.array([x, y]) + self.wheel_xy @ rotation_2d(yaw).T
        half = 0.5 * cfg.wheel_hysteresis_m
        enter = self.line.contains(wheels_map, margin=-half)
        stay = self.line.contains(wheels_map, margin=half)
        self._on_line = np.where(self._on_line, stay, enter)
        direction = rot_map.T @ self.line.direction
        normal = rot_map.T @ self.line.normal
        cov_on = (speed_var * np.outer(direction, direction)
                  + cfg.cross_line_sigma_mps ** 2 * np.outer(normal, normal))
        velocity[self._on_line] = speed * direction
        covariance[self._on_line] = cov_on
        return velocity, covariance, direction
