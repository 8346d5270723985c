"""The controller node's inputs as arrays: which joint is which, which wheel is which.

Pure functions and small classes over plain lists (the node passes message fields in), so that
the checks on names and sizes are unit-tested without ROS.
"""
import numpy as np


class InputError(ValueError):
    """An input message does not fit the robot (missing joints or wheels, short arrays)."""


class SteeringAngles:
    """The steering angles (N,) out of a joint_states message, by joint name.

    The index of each steering joint is looked up once per list of names (a driver publishes
    the same list every time) and again whenever the list changes.
    """

    def __init__(self, steer_joints):
        self.steer_joints = list(steer_joints)
        self._names = None
        self._index = None

    def __call__(self, names, positions):
        """Angles (N,) in the order of ``steer_joints``; InputError if some are missing."""
        if names != self._names:
            self._names = None
            try:
                self._index = [names.index(j) for j in self.steer_joints]
            except ValueError:
                raise InputError(f'joint_states lacks steering joints {self.steer_joints}') \
                    from None
            self._names = list(names)
        try:
            return np.array([positions[i] for i in self._index], dtype=float)
        except IndexError:
            raise InputError('joint_states has fewer positions than names') from None


def surface_arrays(wheel_names, wheels):
    """Per-wheel arrays from a surface velocity message.

    :param wheel_names: the robot's wheels, in wheel order
    :param wheels: (name, vx, vy, on_line, stale) per entry of the message
    :returns: velocity (N, 2), on_line (N,), stale (N,), and the names that are not the robot's
        (ignored, for the caller to report)
    :raises InputError: when a wheel of the robot is missing from the message
    """
    index = {name: i for i, name in enumerate(wheel_names)}
    n = len(index)
    velocity = np.zeros((n, 2))
    on_line = np.zeros(n, dtype=bool)
    stale = np.ones(n, dtype=bool)
    seen = np.zeros(n, dtype=bool)
    unknown = []
    for name, vx, vy, wheel_on_line, wheel_stale in wheels:
        i = index.get(name)
        if i is None:
            unknown.append(name)
            continue
        velocity[i] = (vx, vy)
        on_line[i], stale[i], seen[i] = wheel_on_line, wheel_stale, True
    if not seen.all():
        missing = [name for name, i in index.items() if not seen[i]]
        raise InputError(f'surface velocity message lacks wheels {missing}')
    return velocity, on_line, stale, unknown


class JointStateWatchdog:
    """Joint states stopped: silent once ``timeout`` (s) passed since the last one. Time is
    passed in (wall time, or sim time in a lock-stepped simulation)."""

    def __init__(self, timeout):
        self.timeout = float(timeout)
        self._last = None
        self.stopped = False      # the controller was reset for this silence

    def feed(self, now):
        self._last = now
        self.stopped = False

    def check(self, now):
        """(silent, newly stopped): newly stopped is True once per silence, when the caller
        resets the controller; while silent the caller sends zero commands."""
        silent = self._last is not None and now - self._last > self.timeout
        newly = silent and not self.stopped
        if newly:
            self.stopped = True
        return silent, newly
