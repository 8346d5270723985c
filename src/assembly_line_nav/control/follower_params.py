"""The path follower node's parameters, read through one strict typed reader.

:func:`read_config` is the only place that turns the node's ``~`` parameters into its
configuration (the node, and ``experiments/sensitivity.py`` on the yaml file and a scenario's
``path_follower:`` section). A value of the wrong type, out of its bounds or under a mistyped
name is a :class:`ConfigError` that names it.
"""
import math
from dataclasses import dataclass

from assembly_line_nav.control.car_goal import NEAREST, CarGoal
from assembly_line_nav.control.path_following import FollowerConfig, Path, PathError
from assembly_line_nav.ros.params import (
    DEFAULT_DIAGNOSTIC_PERIOD_S,
    ConfigError,
    coerce,
    read_diagnostic_period,
)

_POSITIVE = {'low': 0.0, 'low_inclusive': False}
_NON_NEGATIVE = {'low': 0.0}

#: FollowerConfig field -> (unit, bounds). Defaults are FollowerConfig's.
FOLLOWER_PARAMS = {
    'speed': ('m/s', _POSITIVE),
    'max_accel': ('m/s^2', _POSITIVE),
    'k_position': ('1/s', _NON_NEGATIVE),
    'k_yaw': ('1/s', _NON_NEGATIVE),
    'lookahead': ('m', _NON_NEGATIVE),
    'max_linear_speed': ('m/s', _POSITIVE),
    'max_angular_speed': ('rad/s', _POSITIVE),
    'goal_tolerance': ('m', _NON_NEGATIVE),
    'progress_window': ('m', _POSITIVE),
}

#: ``~pose_type`` -> what the pose topic carries.
POSE_TYPES = ('odometry', 'pose_with_covariance')

#: The on-board localization's output (launch/localization.launch); simulation launch files
#: set ``~pose_topic`` to the ground truth.
DEFAULT_POSE_TOPIC = '/localization/odom'

@dataclass(frozen=True)
class FollowerNodeConfig:
    """Everything the path follower node is configured with."""

    follower: FollowerConfig
    path: object                  # a Path from ~waypoints; None: it comes from ~path_topic
    path_topic: str               # '' = none
    pose_topic: str
    pose_type: str
    frame_id: str
    start_time: float             # s sim
    actual_path_period: float     # s sim
    actual_path_max_poses: int
    car_goal: object = None       # a CarGoal from ~car_goal; None: none (or from the topic)
    car_goal_topic: str = ''      # '' = none
    cars_topic: str = '/cars'
    car_timeout_s: float = 1.0    # s, a car not seen this long ends its goal's twists
    car_k_integral: float = 0.5   # 1/s^2, integral gain of the car goal's hold
    car_integral_zone_m: float = 0.05    # m, it integrates within this of the goal
    car_integral_max_mps: float = 0.05   # m/s, its bound
    car_lead_s: float = 0.04      # s, the base's lag behind a twist: the car's velocity fed
                                  # forward is the one this long after the pose
    car_accel_window_s: float = 0.2      # s, the car's acceleration from its velocities of this
    car_max_accel: float = 1.0    # m/s^2, its bound
    diagnostic_period_s: float = DEFAULT_DIAGNOSTIC_PERIOD_S   # s, /diagnostics


def read_waypoints(value):
    """A :class:`Path` from ``~waypoints`` ([[x_m, y_m, yaw_deg], ...]); ConfigError if bad."""
    if not isinstance(value, list) or not value:
        raise ConfigError(f'~waypoints must be a non-empty list of [x_m, y_m, yaw_deg], '
                          f'got {value!r}')
    rows = []
    for i, row in enumerate(value):
        if not isinstance(row, list) or len(row) != 3:
            raise ConfigError(f'~waypoints[{i}] must be [x_m, y_m, yaw_deg], got {row!r}')
        x, y, yaw = (coerce(f'waypoints[{i}][{k}]', v, float) for k, v in enumerate(row))
        rows.append([x, y, math.radians(yaw)])
    try:
        return Path(rows)
    except PathError as exc:
        raise ConfigError(f'~waypoints: {exc}') from None


def read_car_goal(value):
    """A :class:`CarGoal` from ``~car_goal`` ({car: id or nearest, x_m, y_m, yaw_deg});
    ConfigError naming the key."""
    if not isinstance(value, dict):
        raise ConfigError(f'~car_goal must be a mapping {{car, x_m, y_m, yaw_deg}}, got {value!r}')
    unknown = sorted(set(value) - {'car', 'x_m', 'y_m', 'yaw_deg'})
    if unknown:
        raise ConfigError(f'unknown parameter ~car_goal/{unknown[0]} (known: car, x_m, y_m, '
                          'yaw_deg)')
    car = value.get('car', NEAREST)
    if isinstance(car, bool) or not (isinstance(car, int) and car >= 0
                                     or car == NEAREST or str(car).isdigit()):
        raise ConfigError(f'~car_goal/car must be a car id (an integer >= 0) or {NEAREST!r}, '
                          f'got {car!r}')
    x, y, yaw = (coerce(f'car_goal/{k}', value.get(k, 0.0), float)
                 for k in ('x_m', 'y_m', 'yaw_deg'))
    return CarGoal(str(car), x, y, math.radians(yaw))


def _read_follower(params):
    defaults = FollowerConfig()
    return FollowerConfig(**{
        name: params.get(name, getattr(defaults, name), float, unit=unit, **bounds)
        for name, (unit, bounds) in FOLLOWER_PARAMS.items()})


def read_config(params):
    """:class:`FollowerNodeConfig` from a :class:`ParamReader` of the node's ``~`` namespace;
    then checks that nothing else was set (typos)."""
    waypoints = params.get('waypoints', None, list)
    path_topic = params.get('path_topic', '', str, allow_empty=True)
    car_goal = params.get('car_goal', None, dict)
    car_goal_topic = params.get('car_goal_topic', '', str, allow_empty=True)
    if waypoints is None and not path_topic and car_goal is None and not car_goal_topic:
        raise ConfigError('set ~waypoints ([[x_m, y_m, yaw_deg], ...]), ~path_topic, '
                          '~car_goal or ~car_goal_topic')
    config = FollowerNodeConfig(
        follower=_read_follower(params),
        path=None if waypoints is None else read_waypoints(waypoints),
        path_topic=path_topic,
        pose_topic=params.get('pose_topic', DEFAULT_POSE_TOPIC, str),
        pose_type=params.get('pose_type', 'odometry', str, choices=POSE_TYPES),
        frame_id=params.get('frame_id', 'map', str),
        start_time=params.get('start_time', 0.0, float, unit='s'),
        actual_path_period=params.get('actual_path_period', 0.5, float, unit='s', **_POSITIVE),
        actual_path_max_poses=params.get('actual_path_max_poses', 600, int, low=1),
        car_goal=None if car_goal is None else read_car_goal(car_goal),
        car_goal_topic=car_goal_topic,
        cars_topic=params.get('cars_topic', '/cars', str),
        car_timeout_s=params.get('car_timeout_s', 1.0, float, unit='s', **_POSITIVE),
        car_k_integral=params.get('car_k_integral', 0.5, float, unit='1/s^2', **_NON_NEGATIVE),
        car_integral_zone_m=params.get('car_integral_zone_m', 0.05, float, unit='m',
                                       **_NON_NEGATIVE),
        car_integral_max_mps=params.get('car_integral_max_mps', 0.05, float, unit='m/s',
                                        **_NON_NEGATIVE),
        car_lead_s=params.get('car_lead_s', 0.04, float, unit='s', **_NON_NEGATIVE),
        car_accel_window_s=params.get('car_accel_window_s', 0.2, float, unit='s', **_POSITIVE),
        car_max_accel=params.get('car_max_accel', 1.0, float, unit='m/s^2', **_NON_NEGATIVE),
        diagnostic_period_s=read_diagnostic_period(params))
    params.check_unknown()
    return config
