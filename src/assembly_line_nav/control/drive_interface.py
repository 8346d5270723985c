"""Mapping of the controller's WheelCommands onto a ros_control joint-group command vector.

On a real Rob@Work 3 the eight joints are driven through ros_control (cob_canopen). Our
controller replaces cob's twist_controller; a ``velocity_controllers/JointGroupVelocityController``
over the eight joints takes its set-points as one Float64MultiArray in the group's joint order.
"""
import numpy as np

from assembly_line_nav.ros.params import ConfigError


class DriveInterfaceError(ValueError):
    """A wheel command does not name every joint of the group, or holds a non-finite value."""


def joint_order(value, name):
    """The group's joint order from parameter ``name``: a non-empty list of distinct,
    non-empty joint names; ConfigError naming the parameter otherwise."""
    if (not isinstance(value, list) or not value
            or not all(isinstance(j, str) and j for j in value)):
        raise ConfigError(f'{name} must be a non-empty list of joint names, got {value!r}')
    repeated = sorted({j for j in value if value.count(j) > 1})
    if repeated:
        raise ConfigError(f'{name} names joints {repeated} more than once')
    return list(value)


def _named(names, values, what):
    if len(names) != len(values):
        raise DriveInterfaceError(f'wheel command has {len(names)} {what} joint names but '
                                  f'{len(values)} velocities')
    return {name: values[i] for i, name in enumerate(names)}


def group_velocity_vector(joint_order, steer_names, steer_velocity, drive_names,
                          drive_velocity):
    """Velocities (len(joint_order),) in the group's order, matched by joint name."""
    values = _named(steer_names, steer_velocity, 'steering')
    values.update(_named(drive_names, drive_velocity, 'drive'))
    missing = [j for j in joint_order if j not in values]
    if missing:
        raise DriveInterfaceError(f'wheel command lacks joints {missing}')
    out = np.array([values[j] for j in joint_order], dtype=float)
    if not np.all(np.isfinite(out)):
        raise DriveInterfaceError('wheel command holds a non-finite velocity')
    return out


class CommandWatchdog:
    """Commands stopped: true once ``timeout`` (s) passed since the last one. Time passed in;
    before the first command nothing has stopped."""

    def __init__(self, timeout):
        if not timeout > 0:
            raise ValueError(f'watchdog timeout must be > 0, got {timeout}')
        self.timeout = float(timeout)
        self._last = None

    def feed(self, now):
        self._last = float(now)

    def expired(self, now):
        return self._last is not None and now - self._last > self.timeout
