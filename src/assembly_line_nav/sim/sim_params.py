"""line_sim's parameters: plain dicts (as rospy returns ~params) to checked settings.

Every value is read once, at start-up, through one ParamReader (strict types: no bool for a
number or a number for a bool, no NaN or infinity, bounds), and
:func:`settings_from_params` ends with its ``check_unknown()``, so that a mistyped name at any
depth (``motors/drive_kw``, ``line_speed/ramp``) stops the node. A bad value raises
:class:`~assembly_line_nav.ros.params.ConfigError` with one line naming the parameter, the value
and what is allowed. No rospy: the node passes ``rospy.get_param('~', {})`` in.
"""
import math
import os
from dataclasses import dataclass, field, fields, replace

from assembly_line_nav.common.robot_geometry import OPTIC_NAMES
from assembly_line_nav.ros.params import (
    DEFAULT_DIAGNOSTIC_PERIOD_S,
    REQUIRED,
    ConfigError,
    ParamReader,
    coerce,
    read_diagnostic_period,
)
from assembly_line_nav.sensing.surface_kalman import PAPER_MEASUREMENT_SIGMA_MPS

from .encoder_model import EncoderSpec
from .line_simulation import SimConfig
from .mjcf_builder import ModelOptions

#: ~world when it is not set (relative to the package).
DEFAULT_WORLD = 'config/worlds/assembly_hall.yaml'


@dataclass(frozen=True)
class TexturePatch:
    """A floor rectangle (map, axis-aligned) where optic flow sees poor texture (quality 0..1)."""

    x_min: float
    y_min: float
    x_max: float
    y_max: float
    quality: float

    def contains(self, x, y):
        return self.x_min <= x <= self.x_max and self.y_min <= y <= self.y_max


FAULT_UNPLUG = 'unplug'     # the device disappears (pty closed, link removed), then comes back
FAULT_SILENT = 'silent'     # the port stays open but nothing is sent
FAULT_CORRUPT = 'corrupt'   # every frame is sent with a broken checksum
FAULT_KINDS = (FAULT_UNPLUG, FAULT_SILENT, FAULT_CORRUPT)
FAULT_DEVICES = ('optic_fl', 'optic_bl', 'optic_br', 'optic_fr', 'surface_encoder')


@dataclass(frozen=True)
class DeviceFault:
    """A simulated serial device misbehaving from ``start_s`` to ``end_s`` (sim time)."""

    device: str
    start_s: float
    end_s: float
    kind: str

    def active(self, t):
        return self.start_s <= t < self.end_s


@dataclass(frozen=True)
class NodeSettings:
    """Everything the line_sim node needs besides the robot description."""

    world_path: str = ''
    world: dict = None                          # inline world (instead of world_path)
    line_speed: dict = field(default_factory=lambda: {'on_speed': 0.0})
    cars: tuple = None                          # None: the world's cars
    start_pose: tuple = (0.0, 0.0, 0.0)         # x m, y m, yaw rad
    seed: int = 0
    sim: SimConfig = field(default_factory=SimConfig)
    real_time_factor: float = 1.0               # 0 = as fast as possible
    lockstep: bool = True
    command_timeout: float = 0.5                # s wall, wait for the matching WheelCommands
    startup_timeout: float = 30.0               # s wall, wait for the controller and subscribers
    wait_for_controller: bool = True
    wait_for_subscribers: dict = field(default_factory=dict)   # topic -> subscriber count
    wait_for_messages: tuple = ()               # topics answering each cycle's ground truth
    message_timeout: float = 0.2                # s wall
    command_hold_time: float = 0.1              # s sim, reuse of the last command after a miss
    max_waiting_misses: int = 10                # consecutive misses before waiting stops
    surface_velocity_covariance: float = 1e-6   # m^2/s^2 on the diagonal
    publish_ground_truth_tf: bool = True
    publish_markers: bool = True
    marker_rate: float = 10.0                   # Hz, sim time
    px4flow_devices: bool = False
    encoder_device: bool = False
    device_dir: str = '/tmp/assembly_line_nav_devices'
    texture_quality: float = 1.0
    texture_patches: tuple = ()
    device_faults: tuple = ()                   # DeviceFault, in the order given
    px4flow_noise_sigma_mps: float = PAPER_MEASUREMENT_SIGMA_MPS   # m/s, at full texture
    px4flow_rate_hz: float = 10.0               # Hz, each sensor's BFLOW_RATE at boot
    # {optic name: value}; a name left out is 0 (an ideal sensor). The node does not know them.
    px4flow_scale_error: dict = field(default_factory=dict)     # e.g. 0.095: reads 9.5 % high
    px4flow_board_yaw_deg: dict = field(default_factory=dict)   # deg, board about its z axis
    robot_description_param: str = 'robot_description'
    diagnostic_period_s: float = DEFAULT_DIAGNOSTIC_PERIOD_S   # s, /diagnostics

    def texture_quality_at(self, x, y):
        for p in self.texture_patches:
            if p.contains(x, y):
                return p.quality
        return self.texture_quality



#: Bounds for ParamReader.get / coerce.
POSITIVE = {'low': 0.0, 'low_inclusive': False}
NON_NEGATIVE = {'low': 0.0}
UNIT_INTERVAL = {'low': 0.0, 'high': 1.0}


def resolve_path(path, package_dir):
    """Absolute paths stay; relative ones are taken from the package directory."""
    if os.path.isabs(path):
        return path
    return os.path.join(package_dir, path)


def _numbers(name, value, count, what):
    """``count`` finite numbers (a list of them); ConfigError naming ``~name``."""
    if not isinstance(value, (list, tuple)) or len(value) != count:
        raise ConfigError(f'~{name} must be {what}, got {value!r}')
    return tuple(coerce(f'{name}[{k}]', v, float) for k, v in enumerate(value))


def _entries(reader, name):
    """The list ``~name`` (empty when unset)."""
    value = reader.get(name, None, list)
    return [] if value is None else value


def settings_from_params(params, package_dir=''):
    """:class:`NodeSettings` from the node's private parameter dictionary; ConfigError on a bad
    value or a name that is not a parameter (at any depth)."""
    reader = ParamReader(params)
    d = NodeSettings()
    world_path, world_inline = _read_world(reader, params, package_dir)
    sim = _read_sim_config(reader)
    faults = _read_device_faults(reader)
    values = dict(
        world_path=world_path, world=world_inline, line_speed=_read_line_speed(reader, params),
        cars=_read_cars(reader), start_pose=_read_start_pose(reader),
        seed=reader.get('seed', d.seed, int, **NON_NEGATIVE), sim=sim,
        wait_for_subscribers=_read_subscribers(reader),
        wait_for_messages=tuple(_read_topics(reader)),
        texture_patches=tuple(_read_texture_patches(reader)), device_faults=faults,
        px4flow_scale_error=_read_per_optic(reader, 'px4flow_scale_error',
                                            dict(low=-0.5, high=0.5)),
        px4flow_board_yaw_deg=_read_per_optic(reader, 'px4flow_board_yaw_deg',
                                              dict(low=-360.0, high=360.0, unit='deg')))
    values.update(_read_scalars(reader, d))
    values['diagnostic_period_s'] = read_diagnostic_period(reader)
    for fault in faults:
        needs = 'encoder_device' if fault.device == 'surface_encoder' else 'px4flow_devices'
        if not values[needs]:
            raise ConfigError(f'~device_faults on {fault.device} needs ~{needs}: true')
    reader.check_unknown()
    return NodeSettings(**values)


#: The scalar parameters: name -> (kind, bounds), defaults from NodeSettings.
_SCALARS = {
    'real_time_factor': (float, NON_NEGATIVE), 'lockstep': (bool, {}),
    'command_timeout': (float, POSITIVE), 'startup_timeout': (float, NON_NEGATIVE),
    'wait_for_controller': (bool, {}), 'message_timeout': (float, POSITIVE),
    'command_hold_time': (float, NON_NEGATIVE), 'max_waiting_misses': (int, {'low': 1}),
    'surface_velocity_covariance': (float, NON_NEGATIVE),
    'publish_ground_truth_tf': (bool, {}), 'publish_markers': (bool, {}),
    'marker_rate': (float, POSITIVE), 'px4flow_devices': (bool, {}),
    'encoder_device': (bool, {}), 'device_dir': (str, {}),
    'texture_quality': (float, UNIT_INTERVAL),
    'px4flow_noise_sigma_mps': (float, dict(NON_NEGATIVE, unit='m/s')),
    'robot_description_param': (str, {}),
    'px4flow_rate_hz': (float, dict(low=0.0, low_inclusive=False, high=400.0, unit='Hz')),
}


def _read_per_optic(reader, name, checks):
    """``~name`` as {optic name: float} (unset: {}); names other than the optic frames are
    refused."""
    values = reader.get(name, {}, dict)
    out = {}
    for key, value in values.items():
        optic = coerce(f'{name} key', key, str, choices=OPTIC_NAMES)
        out[optic] = coerce(f'{name}/{optic}', value, float, **checks)
    return out


def _read_scalars(reader, defaults):
    return {name: reader.get(name, getattr(defaults, name), kind, **checks)
            for name, (kind, checks) in _SCALARS.items()}


def _read_world(reader, params, package_dir):
    """(world_path, None) for a world file, ('', dict) for an inline world."""
    world = params.get('world', DEFAULT_WORLD)
    if isinstance(world, dict):
        # read leaf by leaf, so that a mistyped key is refused; World.from_dict checks values
        for name in ('frame_id', 'line/center', 'line/length', 'line/width', 'line/yaw_deg',
                     'walls', 'obstacles', 'cars'):
            reader.get(f'world/{name}', None, object)
        return '', world
    path = resolve_path(reader.get('world', DEFAULT_WORLD, str), package_dir)
    if not os.path.isfile(path):
        raise ConfigError(f'~world: file {path} does not exist (a world file, absolute or '
                          'relative to the package, or an inline world dictionary)')
    return path, None


def _read_line_speed(reader, params):
    """~line_speed checked key by key (SpeedProfile.from_dict builds it); unset: line off."""
    if 'line_speed' not in params:
        return dict(NodeSettings().line_speed)
    if not isinstance(params['line_speed'], dict):
        raise ConfigError('~line_speed must be a dictionary with at least on_speed (m/s), e.g. '
                          f'{{on_speed: 0.1, ramp_time: 1.0}}, got {params["line_speed"]!r}')
    out = {'on_speed': reader.get('line_speed/on_speed', REQUIRED, float, unit='m/s')}
    for key, checks in (('ramp_time', NON_NEGATIVE), ('variation', {'low': 0.0, 'high': 0.1}),
                        ('variation_period', POSITIVE)):
        value = reader.get(f'line_speed/{key}', None, float, **checks)
        if value is not None:
            out[key] = value
    schedule = reader.get('line_speed/schedule', None, list)
    if schedule is not None:
        out['schedule'] = [_switch(k, entry) for k, entry in enumerate(schedule)]
    return out


def _switch(k, entry):
    """One ``~line_speed/schedule`` entry [t_s, on|off]."""
    name = f'line_speed/schedule[{k}]'
    if not isinstance(entry, (list, tuple)) or len(entry) != 2:
        raise ConfigError(f'~{name} must be [t_s, on|off], got {entry!r}')
    t = coerce(name + '[0]', entry[0], float, low=0.0, unit='s')
    state = entry[1]
    if isinstance(state, str) and state.lower() in ('on', 'off'):
        return [t, state.lower()]
    return [t, coerce(name + '[1]', state, bool)]


def _read_cars(reader):
    cars = reader.get('cars', None, list)
    if cars is None:
        return None
    return tuple(_numbers(f'cars[{k}]', c, 4, '[x_along_m, length_m, width_m, height_m]')
                 for k, c in enumerate(cars))


def _read_start_pose(reader):
    pose = reader.get('start_pose', [0.0, 0.0, 0.0], list)
    x, y, yaw_deg = _numbers('start_pose', pose, 3, '[x_m, y_m, yaw_deg]')
    return x, y, math.radians(yaw_deg)


#: ~motors and ~belt keys of ModelOptions fields: key -> (field, bounds).
_MODEL_KEYS = {
    'motors/steer_kv': ('steer_kv', POSITIVE), 'motors/drive_kv': ('drive_kv', POSITIVE),
    'motors/steer_armature': ('steer_armature', NON_NEGATIVE),
    'motors/drive_armature': ('drive_armature', NON_NEGATIVE),
    'motors/steer_damping': ('steer_damping', NON_NEGATIVE),
    'motors/drive_damping': ('drive_damping', NON_NEGATIVE),
    'motors/friction': ('friction', POSITIVE),
    'belt/mass': ('belt_mass', POSITIVE), 'belt/kv': ('belt_kv', POSITIVE),
    'belt/wrap': ('belt_wrap', POSITIVE), 'belt/floor_gap': ('floor_gap', NON_NEGATIVE),
    'belt/floor_margin': ('floor_margin', POSITIVE),
    'belt/wall_height': ('wall_height', POSITIVE),
}


def _read_model(reader):
    base = ModelOptions()
    values = {fld: reader.get(key, getattr(base, fld), float, **checks)
              for key, (fld, checks) in _MODEL_KEYS.items()}
    solref = reader.get('motors/wheel_solref', None, list)
    if solref is not None:
        values['wheel_solref'] = _numbers('motors/wheel_solref', solref, 2,
                                          '[time_constant_s, damping_ratio]')
    values['timestep'] = reader.get('timestep', base.timestep, float, **POSITIVE)
    return replace(base, **values)


def _read_encoder(reader, prefix, base):
    """EncoderSpec of ~encoders/<prefix>_* (defaults: SimConfig's)."""
    values = {f.name: reader.get(f'encoders/{prefix}_{f.name}', getattr(base, f.name), float,
                                 **NON_NEGATIVE)
              for f in fields(EncoderSpec)}
    return EncoderSpec(**values)


def _read_scan(reader, base):
    fov_deg = reader.get('scan/fov_deg', None, float, low=0.0, high=360.0, low_inclusive=False)
    return replace(
        base, beams=reader.get('scan/beams', base.beams, int, low=2),
        fov=base.fov if fov_deg is None else math.radians(fov_deg),
        range_min=reader.get('scan/range_min', base.range_min, float, **NON_NEGATIVE),
        range_max=reader.get('scan/range_max', base.range_max, float, **POSITIVE),
        range_noise=reader.get('scan/range_noise', base.range_noise, float, **NON_NEGATIVE),
        rate=reader.get('scan/rate', base.rate, float, **POSITIVE))


def _read_sim_config(reader):
    base = SimConfig()
    sim = SimConfig(
        control_period=reader.get('control_period', base.control_period, float, **POSITIVE),
        settle_time=reader.get('settle_time', base.settle_time, float, **NON_NEGATIVE),
        steer_accel_limit=reader.get('motors/steer_accel_limit', base.steer_accel_limit,
                                     float, **POSITIVE),
        drive_accel_limit=reader.get('motors/drive_accel_limit', base.drive_accel_limit,
                                     float, **POSITIVE),
        steer_encoder=_read_encoder(reader, 'steer', base.steer_encoder),
        drive_encoder=_read_encoder(reader, 'drive', base.drive_encoder),
        scan=_read_scan(reader, base.scan), model=_read_model(reader))
    try:
        sim.validate()
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return sim


def _read_subscribers(reader):
    subs = {}
    for k, entry in enumerate(_entries(reader, 'wait_for_subscribers')):
        name = f'wait_for_subscribers[{k}]'
        if not isinstance(entry, (list, tuple)) or len(entry) != 2:
            raise ConfigError(f'~{name} must be a [topic, count] pair, got {entry!r}')
        subs[coerce(name + '[0]', entry[0], str)] = coerce(name + '[1]', entry[1], int, low=0)
    return subs


def _read_topics(reader):
    return [coerce(f'wait_for_messages[{k}]', topic, str)
            for k, topic in enumerate(_entries(reader, 'wait_for_messages'))]


def _read_texture_patches(reader):
    patches = []
    for k, entry in enumerate(_entries(reader, 'texture_patches')):
        name = f'texture_patches[{k}]'
        patch = TexturePatch(*_numbers(name, entry, 5, '[x_min, y_min, x_max, y_max, quality]'))
        coerce(name + '[4] (quality)', patch.quality, float, **UNIT_INTERVAL)
        patches.append(patch)
    return patches


def _read_device_faults(reader):
    return tuple(_device_fault(k, entry)
                 for k, entry in enumerate(_entries(reader, 'device_faults')))


def _device_fault(k, entry):
    """One ``~device_faults`` entry, [device, start_s, end_s, kind], checked."""
    name = f'device_faults[{k}]'
    if not isinstance(entry, (list, tuple)) or len(entry) != 4:
        raise ConfigError(f'~{name} must be [device, start_s, end_s, kind], got {entry!r}')
    device = coerce(name + '[0] (device)', entry[0], str, choices=FAULT_DEVICES)
    kind = coerce(name + '[3] (kind)', entry[3], str, choices=FAULT_KINDS)
    if kind == FAULT_CORRUPT and not device.startswith('optic_'):
        raise ConfigError(f'~{name}: {kind!r} is for the optic_* sensors, got {entry!r}')
    start = coerce(name + '[1] (start_s)', entry[1], float, low=0.0, unit='s')
    end = coerce(name + '[2] (end_s)', entry[2], float, low=start, low_inclusive=False,
                 unit='s')
    return DeviceFault(device, start, end, kind)
