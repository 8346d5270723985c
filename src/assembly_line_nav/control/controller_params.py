"""The undercarriage controller node's parameters, read through one strict typed reader.

:func:`read_config` is the only place that turns the node's ``~`` parameters into its
configuration: the node calls it on :meth:`ParamReader.from_ros`, ``experiments/sensitivity.py``
on the same yaml file as a plain dict. Every parameter has a group, a unit and bounds
(:data:`CONTROLLER_PARAMS`); a value of the wrong type (``compensate: "false"``,
``limits/max_linear_speed: fast``), out of its bounds or under a mistyped name
(``limts/max_linear_speed``) is a :class:`ConfigError` that names it.
"""
import math
from dataclasses import dataclass

from assembly_line_nav.control.lockstep import LockstepConfig
from assembly_line_nav.control.undercarriage_controller import ControllerConfig
from assembly_line_nav.ros.params import ConfigError

_POSITIVE = {'low': 0.0, 'low_inclusive': False}
_NON_NEGATIVE = {'low': 0.0}

#: ControllerConfig field -> (parameter group, unit, bounds). Defaults are ControllerConfig's.
CONTROLLER_PARAMS = {
    'spring': ('steer_ctrl', '', _POSITIVE),
    'damp': ('steer_ctrl', '', _POSITIVE),
    'virt_mass': ('steer_ctrl', '', _POSITIVE),
    'd_phi_max': ('steer_ctrl', 'rad/s', _POSITIVE),
    'dd_phi_max': ('steer_ctrl', 'rad/s^2', _POSITIVE),
    'steer_feedforward_max': ('steer_ctrl', 'rad/s', _NON_NEGATIVE),
    'flip_weight_measured': ('steer_ctrl', '', _NON_NEGATIVE),
    'flip_weight_previous': ('steer_ctrl', '', _NON_NEGATIVE),
    'max_linear_speed': ('limits', 'm/s', _POSITIVE),
    'max_angular_speed': ('limits', 'rad/s', _POSITIVE),
    'max_linear_accel': ('limits', 'm/s^2', _POSITIVE),
    'max_angular_accel': ('limits', 'rad/s^2', _POSITIVE),
    'max_wheel_accel': ('limits', 'm/s^2', _POSITIVE),
    'max_surface_speed': ('limits', 'm/s', _POSITIVE),
    'align_full_speed_error': ('limits', 'rad', {'low': 0.0, 'high': math.pi}),
    'align_zero_speed_error': ('limits', 'rad', {'low': 0.0, 'high': math.pi}),
    'align_weight_speed': ('limits', 'm/s', _NON_NEGATIVE),
    'wheel_deadband': ('limits', 'm/s', _NON_NEGATIVE),
    'wheel_start_speed': ('limits', 'm/s', _NON_NEGATIVE),
    'start_align_error': ('limits', 'rad', {'low': 0.0, 'high': math.pi}),
    'twist_deadband': ('limits', 'm/s or rad/s', _NON_NEGATIVE),
    'cmd_timeout_s': ('safety', 's', _POSITIVE),
    'surface_timeout_s': ('safety', 's', _POSITIVE),
    'stale_hold_s': ('safety', 's', _NON_NEGATIVE),
    'max_dt': ('safety', 's', _POSITIVE),
}

#: s, no joint states for this long -> zero wheel commands (the node's watchdog).
DEFAULT_JOINT_STATE_TIMEOUT = 0.2


@dataclass(frozen=True)
class ControllerNodeConfig:
    """Everything the controller node is configured with."""

    controller: ControllerConfig
    compensate: bool
    joint_state_timeout_s: float          # s
    lockstep: LockstepConfig


def parameter_name(field):
    """'group/field' of a ControllerConfig field (KeyError for an unknown one)."""
    return f'{CONTROLLER_PARAMS[field][0]}/{field}'


def _read_controller(params):
    defaults = ControllerConfig()
    values = {}
    for field, (group, unit, bounds) in CONTROLLER_PARAMS.items():
        values[field] = params.get(f'{group}/{field}', getattr(defaults, field), float,
                                   unit=unit, **bounds)
    if not values['align_full_speed_error'] < values['align_zero_speed_error']:
        raise ConfigError(
            f'~{parameter_name("align_full_speed_error")} must be < '
            f'~{parameter_name("align_zero_speed_error")} '
            f'({values["align_zero_speed_error"]} rad), got {values["align_full_speed_error"]}')
    if not values['wheel_start_speed'] >= values['wheel_deadband']:
        raise ConfigError(
            f'~{parameter_name("wheel_start_speed")} must be >= '
            f'~{parameter_name("wheel_deadband")} ({values["wheel_deadband"]} m/s), '
            f'got {values["wheel_start_speed"]}')
    return ControllerConfig(**values).validate()


def _read_lockstep(params):
    defaults = LockstepConfig()
    return LockstepConfig(
        command=params.get('lockstep/command', defaults.command, bool),
        surface=params.get('lockstep/surface', defaults.surface, bool),
        timeout=params.get('lockstep/timeout', defaults.timeout, float, unit='s wall',
                           **_POSITIVE))


def read_config(params):
    """:class:`ControllerNodeConfig` from a :class:`ParamReader` of the node's ``~`` namespace.

    Reads every parameter the node has, then checks that nothing else was set (typos);
    raises :class:`ConfigError` naming the parameter, the value and what is allowed.
    """
    config = ControllerNodeConfig(
        controller=_read_controller(params),
        compensate=params.get('compensate', True, bool),
        joint_state_timeout_s=params.get('safety/joint_state_timeout_s',
                                       DEFAULT_JOINT_STATE_TIMEOUT, float, unit='s',
                                       **_POSITIVE),
        lockstep=_read_lockstep(params))
    params.check_unknown()
    return config
