"""Line-aware stand-still halt: when the drives of a robot at rest may be halted, and when not.

cob's halt_detector halts the drives once no twist on ``twist_controller/command`` has had a
component above ``stop_threshold`` for ``stop_timeout`` (issue 11). A robot holding its position
on a moving line is exactly that, and halted it is carried away. This policy halts only a robot
that is quiet (no twist component above the threshold) *and* on a floor known to be static (no
wheel reports the line moving, no stale estimate, surface velocity fresh), both for
``stop_timeout`` s. Leaving that state (a twist above the threshold, the line moving under any
wheel, stale or missing surface data) asks for a recovery at once.

It is also the watchdog below the wheel command bridge: ros_canopen's joint-group velocity
controller keeps its last command for ever, so a bridge that dies would leave the wheels turning.
Once a wheel command has been seen, a gap longer than ``command_timeout_s`` halts the drives at
once, whatever the floor; such a halt is recovered only when commands flow again, and no halt
is recovered while they are missing.

Plain Python, time passed in (s, any clock; the node uses ROS time).
"""
import math

HALT = 'halt'
RECOVER = 'recover'


class HaltPolicy:
    """Decides ``HALT``/``RECOVER``/None from twists and per-wheel line state.

    The caller reports each action's outcome with :meth:`applied` (the drives are now halted
    or running) or :meth:`failed` (retry after ``retry_s``).
    """

    def __init__(self, stop_threshold=0.001, stop_timeout_s=10.0, surface_timeout_s=0.5,
                 retry_s=2.0, command_timeout_s=0.5):
        for name, value in (('stop_threshold', stop_threshold),
                            ('stop_timeout_s', stop_timeout_s),
                            ('surface_timeout_s', surface_timeout_s), ('retry_s', retry_s),
                            ('command_timeout_s', command_timeout_s)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
        self.stop_threshold = float(stop_threshold)
        self.stop_timeout = float(stop_timeout_s)
        self.surface_timeout_s = float(surface_timeout_s)
        self.retry = float(retry_s)
        self.command_timeout = float(command_timeout_s)
        self.halted = False
        #: why the last action was decided (for the log): 'stand still', 'motion',
        #: 'wheel commands lost', 'wheel commands back'
        self.reason = None
        self._halt_for_commands = False     # the drives are halted because commands stopped
        self._pending_for_commands = False  # the action last decided is such a halt
        self._last_command = None   # last wheel command sent to the drives' controller
        self._halted_at = None
        self._start = None          # first time seen: nothing is known before it
        self._last_motion = None    # last twist with a component above the threshold
        self._last_not_static = None  # last surface report of a moving line or stale data
        self._last_surface = None   # last surface report of any kind
        self._retry_at = None

    def _seen(self, now):
        if self._start is None:
            self._start = now

    def on_twist(self, now, components):
        """A twist command (its six, or three, components)."""
        self._seen(now)
        if any(not math.isfinite(c) or abs(c) > self.stop_threshold for c in components):
            self._last_motion = now

    def on_surface(self, now, line_moving, stale):
        """A surface velocity report: per wheel, the line moving under it / the estimate stale."""
        self._seen(now)
        self._last_surface = now
        if not line_moving or any(line_moving) or any(stale):
            self._last_not_static = now

    def on_wheel_command(self, now):
        """A wheel command reached the drives' controller (any values)."""
        self._seen(now)
        self._last_command = now

    def commands_lost(self, now):
        """Commands have flowed and then stopped for longer than ``command_timeout_s``."""
        return self._last_command is not None and now - self._last_command > self.command_timeout

    def _quiet_since(self, now):
        """Since when the robot has been quiet on a known static floor (None: it is not)."""
        if self._last_surface is None or now - self._last_surface > self.surface_timeout_s:
            return None
        since = self._start
        for t in (self._last_motion, self._last_not_static):
            if t is not None:
                since = max(since, t)
        return since

    def decide(self, now):
        """The action due at ``now``: HALT, RECOVER or None."""
        self._seen(now)
        if self._retry_at is not None and now < self._retry_at:
            return None
        lost = self.commands_lost(now)
        if not self.halted:
            if lost:
                return self._decided(HALT, 'wheel commands lost', for_commands=True)
            since = self._quiet_since(now)
            if since is not None and now - since >= self.stop_timeout:
                return self._decided(HALT, 'stand still')
            return None
        if lost:
            return None
        if self._halt_for_commands:
            return self._decided(RECOVER, 'wheel commands back') \
                if self._last_command > self._halted_at else None
        # any motion, line movement or doubt about the floor since the halt: run again
        since = self._quiet_since(now)
        return self._decided(RECOVER, 'motion') \
            if since is None or since > self._halted_at else None

    def _decided(self, action, reason, for_commands=False):
        self.reason = reason
        self._pending_for_commands = for_commands
        return action

    def applied(self, action, now):
        """``action`` succeeded at ``now``."""
        self._retry_at = None
        self.halted = action == HALT
        self._halted_at = now if self.halted else None
        self._halt_for_commands = self.halted and self._pending_for_commands

    def failed(self, now):
        """The last action failed at ``now``: try again after ``retry_s``."""
        self._retry_at = now + self.retry
