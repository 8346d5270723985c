"""The surface_velocity_estimator's start-up configuration, read from a ParamReader (no rospy).

:func:`read_config` reads every ``~`` parameter of the node with its type, bounds and unit,
refuses names it does not know (:meth:`ParamReader.check_unknown`), loads ``~world_file`` and
parses ``robot_description``. Every problem is one :class:`ConfigError` line naming the
parameter, the value and what is allowed; the node turns it into exit status 2. The defaults
are those of :class:`EstimatorConfig` and :class:`SurfaceFilterConfig` (one home per number).
"""
from dataclasses import dataclass

import yaml

from assembly_line_nav.common.line_world import World, WorldConfigError
from assembly_line_nav.common.robot_geometry import OPTIC_NAMES, GeometryError, parse_urdf
from assembly_line_nav.ros.params import (
    DEFAULT_DIAGNOSTIC_PERIOD_S,
    REQUIRED,
    ConfigError,
    read_diagnostic_period,
)
from assembly_line_nav.sensing.line_motion_model import LineMotionConfig
from assembly_line_nav.sensing.surface_estimation import EstimatorConfig
from assembly_line_nav.sensing.surface_kalman import SurfaceFilterConfig

#: The on-board localization's outputs (launch/localization.launch, as launch/bringup.launch
#: wires them): the fused pose and, for eq. 2b, the scan matcher's absolute velocity (the fused
#: twist is the rectified odometry's, computed from this node's output). Simulation wiring
#: (ground truth) is set by launch/surface_sensing_sim.launch.
DEFAULT_ODOM_TOPIC = '/localization/odom'
DEFAULT_VELOCITY_TOPIC = '/scan_matcher/velocity'
#: The scan matcher's per-scan pose, for the line's starts and stops (line_motion_model).
DEFAULT_SCAN_POSE_TOPIC = '/scan_matcher/pose'
DEFAULT_BASE_FRAME = 'base_footprint'
DEFAULT_PUBLISH_RATE_HZ = 50.0
MAX_PUBLISH_RATE_HZ = 1000.0

_POSITIVE = {'low': 0.0, 'low_inclusive': False}
_NON_NEGATIVE = {'low': 0.0}
_QUALITY = {'low': 0, 'high': 255}

#: EstimatorConfig field -> (type, checks, unit) of its ``~`` parameter (same name).
ESTIMATOR_PARAMS = {
    'measurement_timeout_s': (float, _POSITIVE, 's'),
    'odom_timeout_s': (float, _POSITIVE, 's'),
    'velocity_timeout_s': (float, _POSITIVE, 's'),
    'default_measurement_sigma_mps': (float, _POSITIVE, 'm/s'),
    'min_measurement_sigma_mps': (float, _POSITIVE, 'm/s'),
    'detect_speed_mps': (float, _POSITIVE, 'm/s'),
    'detect_threshold': (float, _POSITIVE, 'nats'),
    'wheel_hysteresis_m': (float, _NON_NEGATIVE, 'm'),
    'wheel_lead_s': (float, _NON_NEGATIVE, 's'),
    'sensor_margin_m': (float, _NON_NEGATIVE, 'm'),
    'cross_gate_sigma': (float, _POSITIVE, 'sigma'),
    'max_plausible_speed_mps': (float, _POSITIVE, 'm/s'),
    'cross_line_sigma_mps': (float, _POSITIVE, 'm/s'),
    'off_line_sigma_mps': (float, _POSITIVE, 'm/s'),
    'bidirectional': (bool, {}, ''),
    'reset_on_change': (bool, {}, ''),
    'gate_output_by_line_state': (bool, {}, ''),
    'quality_weight_zero_below': (int, _QUALITY, ''),
    'quality_weight_full_at': (int, _QUALITY, ''),
}
#: ``~motion_<name>`` parameter -> LineMotionConfig field <name>, (type, checks, unit).
MOTION_PARAMS = {
    'enabled': (bool, {}, ''),
    'pose_sigma_m': (float, _POSITIVE, 'm'),
    'threshold': (float, _POSITIVE, 'nats'),
    'on_speed_mps': (float, _POSITIVE, 'm/s'),
    'ramp_s': (float, _POSITIVE, 's'),
    'settle_s': (float, _NON_NEGATIVE, 's'),
    'model_speed_sigma_mps': (float, _POSITIVE, 'm/s'),
    'catch_up_s': (float, _NON_NEGATIVE, 's'),
    'pose_delay_s': (float, _NON_NEGATIVE, 's'),
    'refit': (bool, {}, ''),
}
#: SurfaceFilterConfig field -> (type, checks, unit).
FILTER_PARAMS = {
    'process_sigma_mps': (float, _POSITIVE, 'm/s'),
    'process_period_s': (float, _POSITIVE, 's'),
    'measurement_sigma_mps': (float, _POSITIVE, 'm/s'),
}


@dataclass(frozen=True)
class EstimatorNodeConfig:
    """Everything the node needs, checked."""

    estimator: EstimatorConfig
    world: World
    geometry: object             # common.robot_geometry.RobotGeometry, root ``base_frame``
    sensors: tuple               # optic frame names, each a link of the URDF
    rate_hz: float
    odom_topic: str
    velocity_topic: str          # '' : eq. 2b on the odometry's own twist
    base_frame: str
    use_odom_covariance: bool
    scan_pose_topic: str = DEFAULT_SCAN_POSE_TOPIC   # '' : no start/stop test on the belt's
    #                                                  displacement
    line_edges_topic: str = ''   # '' : the map's line; else LineEdges (line_edge_estimator)
    diagnostic_period_s: float = DEFAULT_DIAGNOSTIC_PERIOD_S


def _read_fields(params, table, dataclass_type):
    values = {}
    for name, (kind, checks, unit) in table.items():
        values[name] = params.get(name, getattr(dataclass_type, name), kind, unit=unit,
                                  **checks)
    return values


def _read_motion(params):
    values = {}
    for name, (kind, checks, unit) in MOTION_PARAMS.items():
        values[name] = params.get(f'motion_{name}', getattr(LineMotionConfig, name), kind,
                                  unit=unit, **checks)
    return values


def _one_line(exc):
    return ' '.join(str(exc).split())


def load_world(path):
    """The World of ``~world_file``; ConfigError (one line) if unreadable, not YAML or not a
    world description."""
    what = f'~world_file must be a readable world YAML (config/worlds/*.yaml), got {path!r}'
    try:
        return World.load(path)
    except OSError as exc:
        raise ConfigError(f'{what}: {exc.strerror or _one_line(exc)}') from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f'{what}: not text: {_one_line(exc)}') from None
    except yaml.YAMLError as exc:
        raise ConfigError(f'{what}: not YAML: {_one_line(exc)}') from None
    except WorldConfigError as exc:
        raise ConfigError(f'{what}: {_one_line(exc)}') from None


def read_sensors(params):
    """``~sensors``: a non-empty list of distinct frame names without a leading slash."""
    sensors = params.get('sensors', list(OPTIC_NAMES), list)
    if (not sensors or len(set(map(repr, sensors))) != len(sensors)
            or not all(isinstance(s, str) and s and not s.startswith('/') for s in sensors)):
        raise ConfigError(f'~sensors must be a non-empty list of distinct frame names without '
                          f'a leading slash, got {sensors!r}')
    return tuple(sensors)


def read_geometry(robot_description, base_frame, sensors, lookup_frames=None):
    """The RobotGeometry of the URDF text, rooted at ``base_frame``, with every sensor frame:
    those the URDF lacks (cob's has none) from ``lookup_frames(names, base_frame) -> {name:
    FramePose}`` (tf: launch/optic_frames.launch) when given."""
    if not robot_description:
        raise ConfigError('robot_description is not set: include launch/description.launch')
    try:
        geometry = parse_urdf(robot_description, root_frame=base_frame)
    except GeometryError as exc:
        raise ConfigError(f'robot_description (with ~base_frame {base_frame!r}): '
                          f'{_one_line(exc)}') from None
    missing = [s for s in sensors if s not in geometry.frames]
    if missing and lookup_frames is not None:
        try:
            return geometry.with_frames(lookup_frames(missing, base_frame))
        except GeometryError as exc:
            raise ConfigError(f'~sensors: {_one_line(exc)}') from None
    if missing:
        raise ConfigError(f'~sensors must be links of robot_description, got {missing!r} '
                          f'(not below {base_frame!r})')
    return geometry


def read_config(params, robot_description, lookup_frames=None):
    """The node's configuration from ``params`` (a ParamReader of its ``~`` namespace) and the
    ``robot_description`` URDF text (None if unset), sensor frames it lacks from
    ``lookup_frames`` (see :func:`read_geometry`); raises ConfigError."""
    world_file = params.get('world_file', REQUIRED, str)
    sensors = read_sensors(params)
    est_values = _read_fields(params, ESTIMATOR_PARAMS, EstimatorConfig)
    filter_values = _read_fields(params, FILTER_PARAMS, SurfaceFilterConfig)
    motion_values = _read_motion(params)
    scan_pose_topic = params.get('scan_pose_topic', DEFAULT_SCAN_POSE_TOPIC, str,
                                 allow_empty=True)
    rate = params.get('publish_rate_hz', DEFAULT_PUBLISH_RATE_HZ, float, unit='Hz', low=0.0,
                      low_inclusive=False, high=MAX_PUBLISH_RATE_HZ)
    odom_topic = params.get('odom_topic', DEFAULT_ODOM_TOPIC, str)
    velocity_topic = params.get('velocity_topic', DEFAULT_VELOCITY_TOPIC, str, allow_empty=True)
    base_frame = params.get('base_frame', DEFAULT_BASE_FRAME, str)
    use_odom_covariance = params.get('use_odom_covariance', True, bool)
    line_edges_topic = params.get('line_edges_topic', '', str, allow_empty=True)
    diagnostic_period_s = read_diagnostic_period(params)
    params.check_unknown()
    try:
        estimator = EstimatorConfig(filter=SurfaceFilterConfig(**filter_values),
                                    motion=LineMotionConfig(**motion_values),
                                    velocity_from_odom=not velocity_topic, **est_values)
    except ValueError as exc:        # a combination the single checks cannot see
        raise ConfigError(_one_line(exc)) from None
    return EstimatorNodeConfig(
        estimator=estimator, world=load_world(world_file),
        geometry=read_geometry(robot_description, base_frame, sensors, lookup_frames),
        sensors=sensors,
        rate_hz=rate, odom_topic=odom_topic, velocity_topic=velocity_topic,
        base_frame=base_frame, use_odom_covariance=use_odom_covariance,
        scan_pose_topic=scan_pose_topic,
        line_edges_topic=line_edges_topic, diagnostic_period_s=diagnostic_period_s)
