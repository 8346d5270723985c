"""line_sim's parameters: plain dicts (as rospy returns ~params) to checked settings.

Every value is validated here, once, at start-up; a bad one raises :class:`SimParamError` with a
message naming the parameter and what it should be, and unknown keys are refused (they are
usually typos). No rospy: the node passes ``rospy.get_param('~', {})`` in.
"""
import math
import os
from dataclasses import dataclass, field, replace

from .encoder_model import EncoderSpec
from .lidar import ScanSpec
from .line_simulation import DRIVE_COUNTS_PER_REV, STEER_COUNTS_PER_REV, SimConfig
from .mjcf_builder import ModelOptions


class SimParamError(ValueError):
    """A line_sim parameter is missing or malformed; the message says which and what to fix."""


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

    def texture_quality_at(self, x, y):
        for p in self.texture_patches:
            if p.contains(x, y):
                return p.quality
        return self.texture_quality


_TOP_KEYS = {
    'world', 'line_speed', 'cars', 'start_pose', 'seed', 'control_period', 'timestep',
    'settle_time', 'real_time_factor', 'lockstep', 'command_timeout', 'startup_timeout',
    'wait_for_controller', 'wait_for_subscribers', 'wait_for_messages', 'message_timeout',
    'command_hold_time', 'max_waiting_misses',
    'motors', 'encoders', 'scan', 'belt', 'surface_velocity_covariance',
    'publish_ground_truth_tf', 'publish_markers', 'marker_rate', 'px4flow_devices',
    'encoder_device', 'device_dir', 'texture_quality', 'texture_patches', 'device_faults',
    'robot_description_param'}
_MOTOR_KEYS = {'steer_kv', 'drive_kv', 'steer_accel_limit', 'drive_accel_limit',
               'steer_armature', 'drive_armature', 'steer_damping', 'drive_damping',
               'friction', 'wheel_solref'}
_ENCODER_KEYS = {'steer_counts_per_rev', 'drive_counts_per_rev', 'steer_position_noise',
                 'drive_position_noise', 'steer_velocity_noise', 'drive_velocity_noise',
                 'steer_velocity_resolution', 'drive_velocity_resolution'}
_SCAN_KEYS = {'rate', 'beams', 'fov_deg', 'range_min', 'range_max', 'range_noise'}
_BELT_KEYS = {'mass', 'kv', 'wrap', 'floor_gap', 'wall_height', 'floor_margin'}


def _check_keys(section, cfg, allowed):
    if not isinstance(cfg, dict):
        raise SimParamError(f'~{section} must be a dictionary, got {cfg!r}')
    unknown = set(cfg) - allowed
    if unknown:
        raise SimParamError(f'~{section}: unknown keys {sorted(unknown)}; known: {sorted(allowed)}')


def _num(cfg, key, default, what, minimum=None, positive=False):
    value = cfg.get(key, default)
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise SimParamError(f'~{what}{key} must be a number, got {value!r}') from None
    if not math.isfinite(value):
        raise SimParamError(f'~{what}{key} must be finite, got {value}')
    if positive and not value > 0:
        raise SimParamError(f'~{what}{key} must be > 0, got {value}')
    if minimum is not None and value < minimum:
        raise SimParamError(f'~{what}{key} must be >= {minimum}, got {value}')
    return value


def _bool(cfg, key, default):
    value = cfg.get(key, default)
    if not isinstance(value, bool):
        raise SimParamError(f'~{key} must be true or false, got {value!r}')
    return value


def resolve_path(path, package_dir):
    """Absolute paths stay; relative ones are taken from the package directory."""
    if os.path.isabs(path):
        return path
    return os.path.join(package_dir, path)


def settings_from_params(params, package_dir=''):
    """:class:`NodeSettings` from the node's private parameter dictionary."""
    _check_keys('', params, _TOP_KEYS)
    world = params.get('world', 'config/worlds/assembly_hall.yaml')
    world_path, world_inline = '', None
    if isinstance(world, str):
        world_path = resolve_path(world, package_dir)
        if not os.path.isfile(world_path):
            raise SimParamError(f'~world: file {world_path} does not exist')
    elif isinstance(world, dict):
        world_inline = world
    else:
        raise SimParamError(f'~world must be a file path or a world dictionary, got {world!r}')

    line_speed = params.get('line_speed', {'on_speed': 0.0})
    if not isinstance(line_speed, dict) or 'on_speed' not in line_speed:
        raise SimParamError('~line_speed must be a dictionary with at least on_speed (m/s), '
                            'e.g. {on_speed: 0.1, ramp_time: 1.0, schedule: [[0.0, on]]}')

    cars = params.get('cars')
    if cars is not None:
        try:
            cars = tuple(tuple(float(v) for v in c) for c in cars)
        except (TypeError, ValueError):
            raise SimParamError(f'~cars must be a list of [x_along, length, width, height], '
                                f'got {cars!r}') from None
        if any(len(c) != 4 for c in cars):
            raise SimParamError(f'~cars entries are [x_along, length, width, height]: {cars}')

    pose = params.get('start_pose', [0.0, 0.0, 0.0])
    try:
        x, y, yaw_deg = (float(v) for v in pose)
    except (TypeError, ValueError):
        raise SimParamError(f'~start_pose must be [x_m, y_m, yaw_deg], got {pose!r}') from None
    if not all(math.isfinite(v) for v in (x, y, yaw_deg)):
        raise SimParamError(f'~start_pose must be finite, got {pose!r}')

    motors = params.get('motors', {})
    _check_keys('motors', motors, _MOTOR_KEYS)
    encoders = params.get('encoders', {})
    _check_keys('encoders', encoders, _ENCODER_KEYS)
    scan = params.get('scan', {})
    _check_keys('scan', scan, _SCAN_KEYS)
    belt = params.get('belt', {})
    _check_keys('belt', belt, _BELT_KEYS)

    base = ModelOptions()
    solref = motors.get('wheel_solref', list(base.wheel_solref))
    try:
        solref = tuple(float(v) for v in solref)
    except (TypeError, ValueError):
        raise SimParamError(f'~motors/wheel_solref must be [time_constant, damping], '
                            f'got {solref!r}') from None
    model = replace(
        base,
        timestep=_num(params, 'timestep', base.timestep, '', positive=True),
        steer_kv=_num(motors, 'steer_kv', base.steer_kv, 'motors/', positive=True),
        drive_kv=_num(motors, 'drive_kv', base.drive_kv, 'motors/', positive=True),
        steer_armature=_num(motors, 'steer_armature', base.steer_armature, 'motors/', 0.0),
        drive_armature=_num(motors, 'drive_armature', base.drive_armature, 'motors/', 0.0),
        steer_damping=_num(motors, 'steer_damping', base.steer_damping, 'motors/', 0.0),
        drive_damping=_num(motors, 'drive_damping', base.drive_damping, 'motors/', 0.0),
        friction=_num(motors, 'friction', base.friction, 'motors/', positive=True),
        wheel_solref=solref,
        belt_mass=_num(belt, 'mass', base.belt_mass, 'belt/', positive=True),
        belt_kv=_num(belt, 'kv', base.belt_kv, 'belt/', positive=True),
        belt_wrap=_num(belt, 'wrap', base.belt_wrap, 'belt/', positive=True),
        floor_gap=_num(belt, 'floor_gap', base.floor_gap, 'belt/', 0.0),
        floor_margin=_num(belt, 'floor_margin', base.floor_margin, 'belt/', positive=True),
        wall_height=_num(belt, 'wall_height', base.wall_height, 'belt/', positive=True))

    def enc(prefix, counts):
        return EncoderSpec(
            counts_per_rev=_num(encoders, f'{prefix}_counts_per_rev', counts, 'encoders/', 0.0),
            position_noise=_num(encoders, f'{prefix}_position_noise', 0.0, 'encoders/', 0.0),
            velocity_noise=_num(encoders, f'{prefix}_velocity_noise',
                                0.002 if prefix == 'steer' else 0.005, 'encoders/', 0.0),
            velocity_resolution=_num(encoders, f'{prefix}_velocity_resolution', 0.0,
                                     'encoders/', 0.0))

    scan_spec = ScanSpec(
        beams=int(_num(scan, 'beams', 541, 'scan/', 2)),
        fov=math.radians(_num(scan, 'fov_deg', 270.0, 'scan/', positive=True)),
        range_min=_num(scan, 'range_min', 0.05, 'scan/', 0.0),
        range_max=_num(scan, 'range_max', 29.0, 'scan/', positive=True),
        range_noise=_num(scan, 'range_noise', 0.01, 'scan/', 0.0),
        rate=_num(scan, 'rate', 25.0, 'scan/', positive=True))
    base_sim = SimConfig()
    sim = SimConfig(
        control_period=_num(params, 'control_period', base_sim.control_period, '',
                            positive=True),
        settle_time=_num(params, 'settle_time', base_sim.settle_time, '', 0.0),
        steer_accel_limit=_num(motors, 'steer_accel_limit', base_sim.steer_accel_limit,
                               'motors/', positive=True),
        drive_accel_limit=_num(motors, 'drive_accel_limit', base_sim.drive_accel_limit,
                               'motors/', positive=True),
        steer_encoder=enc('steer', STEER_COUNTS_PER_REV),
        drive_encoder=enc('drive', DRIVE_COUNTS_PER_REV),
        scan=scan_spec, model=model)
    try:
        sim.validate()
    except ValueError as exc:
        raise SimParamError(str(exc)) from None

    subs = {}
    for entry in params.get('wait_for_subscribers', []) or []:
        ok = (isinstance(entry, (list, tuple)) and len(entry) == 2
              and isinstance(entry[0], str) and isinstance(entry[1], int) and entry[1] >= 0)
        if not ok:
            raise SimParamError('~wait_for_subscribers must be a list of [topic, count] pairs, '
                                f'got entry {entry!r}')
        subs[entry[0]] = entry[1]
    sync = params.get('wait_for_messages', []) or []
    if not isinstance(sync, list) or not all(isinstance(t, str) and t for t in sync):
        raise SimParamError(f'~wait_for_messages must be a list of topic names, got {sync!r}')
    patches = []
    for p in params.get('texture_patches', []) or []:
        try:
            patch = TexturePatch(*(float(v) for v in p))
        except (TypeError, ValueError):
            raise SimParamError(f'~texture_patches entries are [x_min, y_min, x_max, y_max, '
                                f'quality], got {p!r}') from None
        if not 0 <= patch.quality <= 1:
            raise SimParamError(f'~texture_patches quality must be within 0..1, got {p!r}')
        patches.append(patch)
    faults = tuple(_device_fault(f) for f in params.get('device_faults', []) or [])
    for fault in faults:
        needs = 'encoder_device' if fault.device == 'surface_encoder' else 'px4flow_devices'
        if not params.get(needs, False):
            raise SimParamError(f'~device_faults on {fault.device} needs ~{needs}: true')
    quality = _num(params, 'texture_quality', 1.0, '', 0.0)
    if quality > 1:
        raise SimParamError(f'~texture_quality must be within 0..1, got {quality}')
    seed = params.get('seed', 0)
    if not isinstance(seed, int) or seed < 0:
        raise SimParamError(f'~seed must be an integer >= 0, got {seed!r}')
    misses = params.get('max_waiting_misses', 10)
    if not isinstance(misses, int) or misses < 1:
        raise SimParamError(f'~max_waiting_misses must be an integer >= 1, got {misses!r}')
    return NodeSettings(
        world_path=world_path, world=world_inline, line_speed=line_speed, cars=cars,
        start_pose=(x, y, math.radians(yaw_deg)), seed=seed, sim=sim,
        real_time_factor=_num(params, 'real_time_factor', 1.0, '', 0.0),
        lockstep=_bool(params, 'lockstep', True),
        command_timeout=_num(params, 'command_timeout', 0.5, '', positive=True),
        startup_timeout=_num(params, 'startup_timeout', 30.0, '', 0.0),
        wait_for_controller=_bool(params, 'wait_for_controller', True),
        wait_for_subscribers=dict(subs),
        wait_for_messages=tuple(sync),
        message_timeout=_num(params, 'message_timeout', 0.2, '', positive=True),
        command_hold_time=_num(params, 'command_hold_time', 0.1, '', 0.0),
        max_waiting_misses=misses,
        surface_velocity_covariance=_num(params, 'surface_velocity_covariance', 1e-6, '', 0.0),
        publish_ground_truth_tf=_bool(params, 'publish_ground_truth_tf', True),
        publish_markers=_bool(params, 'publish_markers', True),
        marker_rate=_num(params, 'marker_rate', 10.0, '', positive=True),
        px4flow_devices=_bool(params, 'px4flow_devices', False),
        encoder_device=_bool(params, 'encoder_device', False),
        device_dir=str(params.get('device_dir', '/tmp/assembly_line_nav_devices')),
        texture_quality=quality, texture_patches=tuple(patches), device_faults=faults)


def _device_fault(entry):
    """One ``~device_faults`` entry, [device, start_s, end_s, kind], checked."""
    usage = (f'~device_faults entries are [device, start_s, end_s, kind] with device one of '
             f'{list(FAULT_DEVICES)} and kind one of {list(FAULT_KINDS)}, got {entry!r}')
    if not isinstance(entry, (list, tuple)) or len(entry) != 4:
        raise SimParamError(usage)
    device, start, end, kind = entry
    if device not in FAULT_DEVICES or kind not in FAULT_KINDS:
        raise SimParamError(usage)
    if kind == FAULT_CORRUPT and not device.startswith('optic_'):
        raise SimParamError(f'~device_faults: {kind!r} is for the optic_* sensors, got {entry!r}')
    try:
        start, end = float(start), float(end)
    except (TypeError, ValueError):
        raise SimParamError(usage) from None
    if not (math.isfinite(start) and math.isfinite(end) and 0 <= start < end):
        raise SimParamError(f'~device_faults: need 0 <= start_s < end_s, got {entry!r}')
    return DeviceFault(device, start, end, kind)
