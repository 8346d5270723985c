"""The scan matcher node's configuration, read from a ros.params.ParamReader (no master needed).

Every parameter is typed and checked (bool/number confusion, NaN, empty strings, bounds); the
groups ``~map``, ``~grid``, ``~matcher``, ``~recovery``, ``~map_update`` and
``~velocity_filter`` are read key
by key after their defaults, and :meth:`ParamReader.check_unknown` refuses any other name at any
depth. Errors are ros.params.ConfigError, one line naming the parameter.
"""
import inspect
import math
import os
from dataclasses import dataclass, fields

import numpy as np

from assembly_line_nav.localization.correlative_search import RecoveryConfig, RecoveryConfigError
from assembly_line_nav.localization.occupancy_grid import GridConfigError, GridUpdateModel
from assembly_line_nav.localization.scan_matching import (
    MODE_LOCALIZATION,
    MODE_MAPPING,
    MapUpdateGate,
    MatcherConfig,
    MatcherConfigError,
)
from assembly_line_nav.localization.velocity_filter import VelocityFilter
from assembly_line_nav.ros.params import ConfigError, coerce


@dataclass(frozen=True)
class GridShape:
    """``~map/*``: the mapping grid (localization mode takes extent and resolution from the map
    file, levels and blurs from here)."""

    resolution_m: float = 0.025
    levels: int = 3
    origin_xy: tuple = (-16.0, -9.0)
    size_xy: tuple = (32.0, 18.0)
    smoothing_sigma_cells: float = 0.0
    analysis_sigma_cells: float = 1.5


@dataclass(frozen=True)
class ScanMatcherConfig:
    mode: str
    map_file: str
    world_file: str
    line_edges_topic: str          # '' : the world's line; else LineEdges (line_edge_estimator)
    line_edges_sigmas: float       # each learnt edge grown outwards by this many sigma
    initial_pose: np.ndarray
    base_frame: str
    odom_frame: str
    odom_topic: str                # '' : odom -> base_frame from /tf; else nav_msgs/Odometry
    map_frame: str
    publish_tf: bool
    scan_topics: tuple
    scan_wait_s: float
    footprint_margin_m: float
    range_min_m: float
    tf_timeout_s: float
    map_publish_period_s: float
    save_map_path: str
    grid_shape: GridShape
    grid_model: GridUpdateModel
    matcher: MatcherConfig
    map_update: MapUpdateGate
    velocity_filter: dict          # keyword arguments of velocity_filter.VelocityFilter
    recovery: RecoveryConfig
    start_after_s: float           # s ROS time: scans stamped earlier are dropped (0: none)


#: List parameters whose length is free (one entry per map level).
FREE_LENGTH = frozenset({'matcher/iterations'})


def _typed(params, name, default):
    """``~name`` typed after its default (tuples are lists of numbers)."""
    if isinstance(default, tuple):
        values = params.get(name, list(default), list)
        if name in FREE_LENGTH and not values:
            raise ConfigError(f'~{name} must be a non-empty list, got {values!r}')
        if name not in FREE_LENGTH and len(values) != len(default):
            raise ConfigError(f'~{name} must be a list of {len(default)} numbers, got {values!r}')
        kind = int if all(isinstance(v, int) for v in default) else float
        return tuple(coerce(f'{name}[{i}]', v, kind) for i, v in enumerate(values))
    kind = type(default)
    return params.get(name, default, kind, allow_empty=False)


def read_group(params, group, defaults, build):
    """``build(**values)`` of the ``~group/*`` parameters typed after ``defaults``; the
    builder's own range checks become a ConfigError naming the group."""
    values = {name: _typed(params, f'{group}/{name}', d) for name, d in defaults.items()}
    try:
        return build(**values)
    except (GridConfigError, MatcherConfigError, RecoveryConfigError, ValueError) as exc:
        raise ConfigError(f'~{group}: {exc}') from None


def dataclass_defaults(cls):
    return {f.name: f.default for f in fields(cls)}


def velocity_filter_defaults():
    sig = inspect.signature(VelocityFilter.__init__)
    return {n: p.default for n, p in sig.parameters.items() if n != 'self'}


def read_pose(params, name, default=(0.0, 0.0, 0.0)):
    """``~name`` as [x m, y m, yaw rad] of finite numbers."""
    raw = params.get(name, list(default), object)
    ok = isinstance(raw, (list, tuple)) and len(raw) == 3 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        for v in raw)
    if not ok:
        raise ConfigError(f'~{name} must be [x m, y m, yaw rad] (three finite numbers), '
                          f'got {raw!r}')
    return np.array([float(v) for v in raw])


def read_scan_topics(params):
    topics = params.get('scan_topics', ['scan_front', 'scan_rear'], list)
    if not topics:
        raise ConfigError('~scan_topics must list at least one LaserScan topic, got []')
    return tuple(coerce(f'scan_topics[{i}]', t, str) for i, t in enumerate(topics))


def read_groups(params):
    """The parameter groups as (GridShape, GridUpdateModel, MatcherConfig, MapUpdateGate,
    VelocityFilter keyword arguments, RecoveryConfig)."""
    shape = read_group(params, 'map', dataclass_defaults(GridShape), GridShape)
    if not 1 <= shape.levels <= 6 or not shape.resolution_m > 0:
        raise ConfigError(f'~map: levels must be 1..6 and resolution_m > 0, got {shape.levels}'
                          f' and {shape.resolution_m}')
    model = read_group(params, 'grid', dataclass_defaults(GridUpdateModel), GridUpdateModel)
    matcher = read_group(params, 'matcher', dataclass_defaults(MatcherConfig), MatcherConfig)
    gate = read_group(params, 'map_update', dataclass_defaults(MapUpdateGate), MapUpdateGate)
    vf_kwargs = read_group(params, 'velocity_filter', velocity_filter_defaults(), dict)
    _check_velocity_filter(vf_kwargs)
    recovery = read_group(params, 'recovery', dataclass_defaults(RecoveryConfig),
                          RecoveryConfig)
    return shape, model, matcher, gate, vf_kwargs, recovery


def _check_velocity_filter(kwargs):
    try:
        VelocityFilter(**kwargs)
    except ValueError as exc:
        raise ConfigError(f'~velocity_filter: {exc}') from None


def read_config(params):
    """ScanMatcherConfig from a ParamReader; ConfigError (one line) on any bad value."""
    mode = params.get('mode', MODE_LOCALIZATION, str, choices=(MODE_MAPPING, MODE_LOCALIZATION))
    map_file = params.get('map_file', '', str, allow_empty=True)
    if mode == MODE_LOCALIZATION and not map_file:
        raise ConfigError("~map_file is required in localization mode (a map_server YAML)")

    def number(name, default, unit, low=0.0, strict=True):
        return params.get(name, default, float, low=low, low_inclusive=not strict, unit=unit)
    shape, model, matcher, gate, vf_kwargs, recovery = read_groups(params)
    cfg = ScanMatcherConfig(
        mode=mode, map_file=map_file,
        world_file=params.get('world_file', '', str, allow_empty=True),
        line_edges_topic=params.get('line_edges_topic', '', str, allow_empty=True),
        line_edges_sigmas=number('line_edges_sigmas', 3.0, 'sigma', strict=False),
        initial_pose=read_pose(params, 'initial_pose'),
        base_frame=params.get('base_frame', 'base_footprint', str),
        odom_frame=params.get('odom_frame', 'odom', str),
        odom_topic=params.get('odom_topic', '', str, allow_empty=True),
        map_frame=params.get('map_frame', 'map', str),
        publish_tf=params.get('publish_map_odom_tf', True, bool),
        scan_topics=read_scan_topics(params),
        scan_wait_s=number('scan_wait_s', 0.06, 's'),
        footprint_margin_m=number('footprint_margin_m', 0.05, 'm', strict=False),
        range_min_m=number('range_min_m', 0.05, 'm', strict=False),
        tf_timeout_s=number('tf_timeout_s', 0.1, 's'),
        map_publish_period_s=number('map_publish_period_s', 2.0, 's'),
        save_map_path=os.path.expanduser(
            params.get('save_map_path', '~/.ros/scan_matcher_map.yaml', str)),
        grid_shape=shape, grid_model=model, matcher=matcher, map_update=gate,
        velocity_filter=vf_kwargs, recovery=recovery,
        start_after_s=number('start_after_s', 0.0, 's', strict=False))
    params.check_unknown()
    if cfg.line_edges_topic and not cfg.world_file:
        raise ConfigError('~line_edges_topic needs ~world_file (the line the edges refer to)')
    return cfg
