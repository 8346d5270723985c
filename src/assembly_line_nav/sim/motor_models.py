"""Motor models of the steering and drive modules: velocity servos with rate and torque limits.

A servo takes a target joint rate (rad/s), clips it to the motor's rate limit, slews it at most
at the motor's acceleration limit (the drive's profile acceleration), and hands the result to a
MuJoCo ``<velocity>`` actuator whose gain and torque limit (``forcerange``) are set by the model
builder. Before the first command, and whenever a command is refused, the target is zero, so the
wheels are held by their servos. Pure numpy; time steps are passed in.
"""
import numpy as np


class MotorCommandError(ValueError):
    """A wheel command is malformed (non-finite value, unknown joint)."""


class VelocityServoBank:
    """Rate- and slew-limited velocity targets for a group of joints (one entry per joint)."""

    def __init__(self, joint_names, rate_limits, accel_limits):
        self.joint_names = tuple(joint_names)
        n = len(self.joint_names)
        self.rate_limits = np.broadcast_to(np.asarray(rate_limits, dtype=float), (n,)).copy()
        self.accel_limits = np.broadcast_to(np.asarray(accel_limits, dtype=float), (n,)).copy()
        if not (np.all(self.rate_limits > 0) and np.all(self.accel_limits > 0)):
            raise ValueError('rate and acceleration limits must be > 0')
        self._index = {name: k for k, name in enumerate(self.joint_names)}
        self.targets = np.zeros(n)      # requested, rate-limited
        self.outputs = np.zeros(n)      # slewed, what the actuators get

    def set_targets(self, names, rates):
        """Set the targets of the named joints (others keep theirs); refuses non-finite rates.

        :raises MotorCommandError: on a non-finite rate or an unknown joint name; nothing is
            changed then.
        """
        rates = np.asarray(rates, dtype=float)
        if len(names) != len(rates):
            raise MotorCommandError(f'{len(names)} joint names but {len(rates)} rates')
        if not np.all(np.isfinite(rates)):
            raise MotorCommandError(f'non-finite joint rate in {rates.tolist()}')
        idx = []
        for name in names:
            if name not in self._index:
                raise MotorCommandError(f'unknown joint {name!r}')
            idx.append(self._index[name])
        self.targets[idx] = np.clip(rates, -self.rate_limits[idx], self.rate_limits[idx])

    def hold(self):
        """Zero every target (the servos then brake the joints to rest)."""
        self.targets[:] = 0.0

    def update(self, dt):
        """Advance the slew limiter by dt (s); returns the actuator set-points (rad/s)."""
        return self.update_many(dt, 1)[0]

    def update_many(self, dt, steps):
        """Advance by ``steps`` steps of dt at once; returns the (steps, N) set-points."""
        k = np.arange(1, steps + 1)[:, None] * (self.accel_limits * dt)[None, :]
        out = self.outputs + np.clip(self.targets - self.outputs, -k, k)
        self.outputs = out[-1].copy()
        return out
