"""The path follower node's parameters, read through one strict typed reader.

:func:`read_config` is the only place that turns the node's ``~`` parameters into its
configuration (the node, and ``experiments/sensitivity.py`` on the yaml file and a scenario's
``path_follower:`` section). A value of the wrong type, out of its bounds or under a mistyped
name is a :class:`ConfigError` that names it.
"""
import math
from dataclasses import dataclass

from assembly_line_nav.control.path_following import FollowerConfig, Path, PathError
from assembly_line_nav.ros.params import ConfigError, coerce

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

#: Parameters read by diagnostic_updater itself, not by the node.
IGNORED = ('diagnostic_period',)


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


def _read_follower(params):
    defaults = FollowerConfig()
    return FollowerConfig(**{
        name: params.get(name, getattr(defaults, name), float, unit=unit, **bounds)
        for name, (unit, bounds) in FOLLOWER_PARAMS.items()})


def read_config(params):
    """:class:`FollowerNodeConfig` from a :class:`ParamReader` of the node's ``~`` namespace
    (built with ``ignore=IGNORED``); then checks that nothing else was set (typos)."""
    waypoints = params.get('waypoints', None, list)
    path_topic = params.get('path_topic', '', str, allow_empty=True)
    if waypoints is None and not path_topic:
        raise ConfigError('set ~waypoints ([[x_m, y_m, yaw_deg], ...]) or ~path_topic')
    config = FollowerNodeConfig(
        follower=_read_follower(params),
        path=None if waypoints is None else read_waypoints(waypoints),
        path_topic=path_topic,
        pose_topic=params.get('pose_topic', DEFAULT_POSE_TOPIC, str),
        pose_type=params.get('pose_type', 'odometry', str, choices=POSE_TYPES),
        frame_id=params.get('frame_id', 'map', str),
        start_time=params.get('start_time', 0.0, float, unit='s'),
        actual_path_period=params.get('actual_path_period', 0.5, float, unit='s', **_POSITIVE),
        actual_path_max_poses=params.get('actual_path_max_poses', 600, int, low=1))
    params.check_unknown()
    return config
