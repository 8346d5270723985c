"""Surface-aware undercarriage controller: the paper's modified cob_undercarriage_ctrl.

A twist of base_footprint becomes, for every steering module, a velocity at its contact point
(eq. 1). With compensation on (Algorithm 1) the absolute surface velocity under the wheel is
subtracted, so the wheel is commanded relative to the floor it stands on. The velocity becomes a
steering angle (psi or psi + pi, with hysteresis) tracked by the cob spring-damper steering loop,
and a drive rate: the command's component along the wheel's *measured* heading.

What cob lacks and is added here: a common gain that slows all wheels while one is far from its
steering target; a start from rest that steers before it drives (``start_align_error``); a
per-wheel deadband that holds the wheel angles at zero command; a norm limit
on the linear speed and an angular limit; acceleration limits on the twist; a slew limit on each
wheel's velocity command, so a wheel crossing the line's edge or a line starting under it never
sees a step that saturates its motors; all wheels scaled together when one saturates.

Safety: non-finite commands are refused; a command timeout brings the twist to zero; stale
surface data (or a wheel on the line flagged stale) brakes every wheel relative to its floor.
A surface velocity message that is non-finite or implausible (faster than
``max_surface_speed`` at any wheel) is refused as a whole and counted: the last plausible one
stays in use until it is ``surface_timeout_s`` old, then the controller brakes as for stale data.
So one glitch changes nothing, a broken sensor stops the robot relative to the floor under each
wheel within ``surface_timeout_s``, and no refused value ever reaches the wheels.

The class is pure: time is passed in, nothing here imports rospy.
"""
import math
from dataclasses import dataclass

import numpy as np

from assembly_line_nav.common.se2 import wrap_angle
from assembly_line_nav.control.swerve_kinematics import choose_steering, contact_velocities
from assembly_line_nav.ros.params import ConfigError

# Status levels, in the order of diagnostic_msgs/DiagnosticStatus.
OK, WARN, ERROR = 0, 1, 2


class ControllerConfigError(ConfigError):
    """A controller parameter is out of range; the message names it and its valid range."""


@dataclass
class ControllerConfig:
    """Controller parameters (SI units). Defaults are the Rob@Work 3 values.

    The node reads them (group, unit, bounds) in control.controller_params.read_config.

    Steering loop (cob "virtual" spring-damper; Rob@Work 3 gains from raw3_base_controller.yaml):
    """

    spring: float = 15.0                 # 1/s^2 * virt_mass, steering stiffness
    damp: float = 2.75                   # steering damping
    virt_mass: float = 0.1               # virtual inertia of the steering loop
    d_phi_max: float = 12.0              # rad/s, steering-loop velocity cap
    dd_phi_max: float = 40.0             # rad/s^2, steering-loop acceleration cap
    steer_feedforward_max: float = 10.0  # rad/s, target rates up to this are fed forward (0 = off)
    # Twist limits (robot maximum 1.2 m/s).
    max_linear_speed: float = 1.2        # m/s, limit on the norm of (vx, vy)
    max_angular_speed: float = 1.5       # rad/s
    max_linear_accel: float = 1.0        # m/s^2, on the norm of the twist's change
    max_angular_accel: float = 2.0       # rad/s^2
    # Wheel-level limits.
    max_wheel_accel: float = 2.0         # m/s^2, slew limit of each wheel's velocity command
    align_full_speed_error: float = 0.5  # rad, steering error up to which wheels drive full speed
    align_zero_speed_error: float = 1.3  # rad, steering error at which the drive gain is zero
    # A wheel's steering error counts in proportion to its commanded speed up to this one: a
    # misaligned wheel errs by its speed times the angle, so a wheel riding with the belt (a
    # few mm/s in changing directions) must not slow the whole base.
    align_weight_speed: float = 0.05     # m/s (0: every moving wheel's error counts in full)
    wheel_deadband: float = 0.002        # m/s, below it a wheel holds its angle and stops
    # A standing wheel turns to a new direction only above this speed (below it, it drives
    # its command's part along the heading it has): the position hold of a base at rest on
    # static floor, answering millimetres of localization noise, must not turn its wheels
    # about (each a steering transient for the next real motion).
    wheel_start_speed: float = 0.005     # m/s (>= wheel_deadband)
    # A start from rest steers first: the base's twist stays zero (the wheels still
    # compensate the floor under them) until every wheel that is to move is within this of
    # its steering target. Wheels turned the wrong way by a hold would otherwise drive while
    # they turn and push the base sideways (unit model, all wheels 90 deg off, 0.3 m/s: 2.5 cm;
    # 0.1 rad: 1.9 mm after 0.54 s; 0.05 rad: 0.9 mm after 0.66 s).
    start_align_error: float = 0.05      # rad (0: off, the alignment gain alone)
    twist_deadband: float = 1e-4         # m/s or rad/s, twists below it count as zero
    # Safety.
    cmd_timeout_s: float = 0.5             # s, no command for this long -> zero twist
    surface_timeout_s: float = 0.25        # s, surface velocity older than this is stale
    # Surface velocity gone stale (too old, or a wheel on the line flagged stale): for up to
    # this long after the last trustworthy one the base stops its motion (zero twist, at the
    # limits) still compensating with that one, then brakes. Braking at once on a moving line
    # hands the wheels on the belt to it: a straddling base is turned by the split floor, a
    # base on the line carried. 0: brake at once.
    stale_hold_s: float = 0.5              # s
    max_dt: float = 0.1                  # s, longer gaps between cycles reset the loop state
    # A surface faster than this at any wheel is a broken sensor or estimate, not a line
    # (the scenarios' fastest line is 0.20 m/s; the robot's maximum is 1.2 m/s).
    max_surface_speed: float = 1.0       # m/s
    # Steering candidate hysteresis (cob getWeightedDelta).
    flip_weight_measured: float = 0.6
    flip_weight_previous: float = 0.4

    def validate(self):
        positive = ('spring', 'damp', 'virt_mass', 'd_phi_max', 'dd_phi_max', 'max_linear_speed',
                    'max_angular_speed', 'max_linear_accel', 'max_angular_accel',
                    'max_wheel_accel', 'cmd_timeout_s', 'surface_timeout_s', 'max_dt',
                    'max_surface_speed')
        for name in positive:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ControllerConfigError(f'{name} must be a finite number > 0, got {value}')
        for name in ('wheel_deadband', 'twist_deadband', 'steer_feedforward_max',
                     'align_weight_speed', 'stale_hold_s'):
            if not getattr(self, name) >= 0:
                raise ControllerConfigError(f'{name} must be >= 0')
        if not 0 <= self.start_align_error <= math.pi:
            raise ControllerConfigError(
                f'start_align_error must be in [0, pi] rad, got {self.start_align_error}')
        if not self.wheel_start_speed >= self.wheel_deadband:
            raise ControllerConfigError(
                f'wheel_start_speed ({self.wheel_start_speed}) must be >= wheel_deadband '
                f'({self.wheel_deadband})')
        if not 0 <= self.align_full_speed_error < self.align_zero_speed_error <= math.pi:
            raise ControllerConfigError(
                'need 0 <= align_full_speed_error < align_zero_speed_error <= pi, got '
                f'{self.align_full_speed_error}, {self.align_zero_speed_error}')
        if not (self.flip_weight_measured >= 0 and self.flip_weight_previous >= 0):
            raise ControllerConfigError('flip weights must be >= 0')
        return self


@dataclass
class WheelCommandArrays:
    """One control cycle's output, arrays (N,) in wheel order."""

    steer_position: np.ndarray    # rad, target steering angle
    steer_velocity: np.ndarray    # rad/s, steering rate command
    steer_error: np.ndarray       # rad, wrap(target - measured)
    drive_velocity: np.ndarray    # rad/s, drive rate command
    wheel_velocity: np.ndarray    # (N, 2) m/s, wheel velocity relative to its floor (commanded)
    twist: np.ndarray             # (3,) the rate-limited twist the cycle used
    status: int                   # OK, WARN or ERROR
    message: str                  # what the status means


def _weighted_worst_error(error, speed, weight_speed):
    """The largest steering error (rad) of the wheels, each scaled by ``min(1, speed / ref)``
    (``speed``: the wheels' intended speeds, m/s), where ``ref`` is ``weight_speed`` or the
    fastest wheel's speed if that is slower; 0 without a wheel.

    A wheel far slower than the others errs little whatever its angle (one riding with the
    belt). When all are slow (a start from rest, a hold on static floor) the fastest sets the
    scale, so wheels that all point the wrong way hold the base until they have turned.
    """
    if not len(error):
        return 0.0
    ref = min(weight_speed, float(np.max(speed)))
    scale = np.minimum(1.0, speed / ref) if ref > 0 else 1.0
    return float(np.max(np.abs(error) * scale))


def _hermite_gain(error, full, zero):
    """1 for error <= full, 0 for error >= zero, smooth in between."""
    s = np.clip((error - full) / (zero - full), 0.0, 1.0)
    return 1.0 - s * s * (3.0 - 2.0 * s)


class UndercarriageController:
    """The controller core for N steered wheels.

    :param axes_xy: (N, 2) steering-axis positions in base_footprint, m
    :param wheel_radius: m
    :param steer_rate_limit: rad/s, the steering motors' limit
    :param drive_rate_limit: rad/s, the drive motors' limit
    :param config: :class:`ControllerConfig`
    :param compensate: apply Algorithm 1 (False: the nominal controller, surface data ignored)
    """

    def __init__(self, axes_xy, wheel_radius, steer_rate_limit, drive_rate_limit,
                 config=None, compensate=True):
        self.axes = np.asarray(axes_xy, dtype=float)
        self.n = len(self.axes)
        if self.n < 3 or self.axes.shape != (self.n, 2):
            raise ControllerConfigError('need at least 3 wheels with (x, y) steering axes')
        if not (wheel_radius > 0 and steer_rate_limit > 0 and drive_rate_limit > 0):
            raise ControllerConfigError('wheel radius and rate limits must be > 0')
        self.radius = float(wheel_radius)
        self.steer_rate_limit = float(steer_rate_limit)
        self.drive_rate_limit = float(drive_rate_limit)
        self.config = (config or ControllerConfig()).validate()
        self.compensate = bool(compensate)

        self._cmd = np.zeros(3)
        self._cmd_time = None
        self._surface = np.zeros((self.n, 2))
        self._surface_on_line = np.zeros(self.n, dtype=bool)
        self._surface_stale = np.zeros(self.n, dtype=bool)
        self._surface_time = None
        self._good_surface = None         # (time, velocity (N, 2)): the last trustworthy one
        self.stale_holds = 0              # times the base stopped on a last trustworthy surface
        self._holding = False
        self.refused_commands = 0
        self.refused_surface = 0          # non-finite, wrong shape or implausible
        self.implausible_surface = 0      # of those: faster than max_surface_speed
        self.timeouts = 0
        self._timed_out = False
        self.reset()

    # ----- inputs -------------------------------------------------------------------------
    def set_command(self, now, vx, vy, wz):
        """Store a commanded twist received at ``now``. Returns False (and keeps the previous
        command, which then times out) when a component is NaN or infinite."""
        twist = np.array([vx, vy, wz], dtype=float)
        if not np.all(np.isfinite(twist)):
            self.refused_commands += 1
            return False
        self._cmd = twist
        self._cmd_time = float(now)
        self._timed_out = False
        return True

    def set_surface_velocity(self, now, velocity_xy, on_line, stale=None):
        """Store the absolute surface velocity (N, 2) at each contact point, in base_footprint,
        valid at ``now``. ``on_line``/``stale`` are (N,) flags. Returns False when refused
        (non-finite, or faster than ``max_surface_speed`` at a wheel: see the module's Safety)."""
        v = np.asarray(velocity_xy, dtype=float)
        if v.shape != (self.n, 2) or not np.all(np.isfinite(v)):
            self.refused_surface += 1
            return False
        if np.max(np.hypot(v[:, 0], v[:, 1])) > self.config.max_surface_speed:
            self.refused_surface += 1
            self.implausible_surface += 1
            return False
        self._surface = v
        self._surface_on_line = np.asarray(on_line, dtype=bool).reshape(self.n)
        self._surface_stale = (np.zeros(self.n, dtype=bool) if stale is None
                               else np.asarray(stale, dtype=bool).reshape(self.n))
        self._surface_time = float(now)
        if not np.any(self._surface_on_line & self._surface_stale):
            self._good_surface = (float(now), self._surface.copy())
        return True

    def reset(self):
        """Forget the loop state (after a pause, a time jump or an emergency stop)."""
        self._last_time = None
        self._twist = np.zeros(3)
        self._wheel_cmd = np.zeros((self.n, 2))
        self._steer_u = np.zeros(self.n)
        self._steer_cmd = np.zeros(self.n)
        self._prev_target = None
        self._gain = 1.0
        self._moving = np.zeros(self.n, dtype=bool)
        self._start = 'rest'              # 'rest', 'aligning' (steer first) or 'moving'

    # ----- the control cycle --------------------------------------------------------------
    def update(self, now, steer_angles, drive_rates=None):
        """Run one cycle at time ``now`` (s) with the measured steering angles (N,), rad.

        ``drive_rates`` (measured, rad/s) are accepted for interface symmetry; the drive loop
        itself runs in the motor controllers. Returns :class:`WheelCommandArrays`.
        """
        cfg = self.config
        measured = wrap_angle(np.asarray(steer_angles, dtype=float))
        if measured.shape != (self.n,) or not np.all(np.isfinite(measured)):
            return self._stop(measured, ERROR, 'measured steering angles are missing or NaN')
        if self._last_time is None:
            dt = 0.0
        else:
            dt = float(now) - self._last_time
            if dt < 0 or dt > cfg.max_dt:
                self.reset()
                dt = 0.0
        self._last_time = float(now)
        if self._prev_target is None:
            self._prev_target = measured.copy()

        target, status, message = self._target_twist(now)
        surface, problem = self._surface_for(now)
        if problem is not None:
            surface = self._held_surface(now)
            if surface is None:
                return self._brake(measured, ERROR, problem + ': braking')
            target, status = np.zeros(3), WARN
            message = problem + ': stopping on the last trustworthy one'
        elif self._holding:
            self._holding = False

        twist = self._limit_twist(target, dt)
        # Eq. 1 at the contact points, the nominal part slowed while wheels are misaligned.
        nominal = contact_velocities(self.axes, twist)
        intended = nominal - surface                      # Algorithm 1, before the slow-down
        aligning = self._start_phase(twist, intended, measured)
        desired = (0.0 if aligning else nominal * self._gain) - surface
        desired = self._scale_to_limits(desired)
        wheel = self._slew_wheels(desired, dt)

        # Steering follows the slewed commands; while a start steers first, the intended ones
        # (the twist's first step, so the direction it will take).
        steer_by = intended if aligning else wheel
        speed = np.hypot(steer_by[:, 0], steer_by[:, 1])
        moving = self._moving_wheels(speed)
        steer_target, _ = choose_steering(steer_by, measured, self._prev_target,
                                          cfg.flip_weight_measured, cfg.flip_weight_previous)
        # A wheel without a meaningful command holds its last target angle (deadband).
        steer_target = np.where(moving, steer_target, self._prev_target)
        target_rate = (wrap_angle(steer_target - self._prev_target) / dt if dt > 0
                       else np.zeros(self.n))
        self._prev_target = steer_target
        error = wrap_angle(steer_target - measured)

        steer_vel = self._steering_loop(error, target_rate, dt)
        heading = np.stack([np.cos(measured), np.sin(measured)], axis=-1)
        # a standing wheel with a command under the start speed drives its part along the
        # heading it has (the hold's small corrections still act that way) without turning
        wheel_speed = np.hypot(wheel[:, 0], wheel[:, 1])
        drive = np.where(wheel_speed > cfg.wheel_deadband,
                         np.sum(wheel * heading, axis=1) / self.radius, 0.0)
        drive = np.clip(drive, -self.drive_rate_limit, self.drive_rate_limit)

        # The slow-down follows the intended speeds, not the slowed ones it causes itself.
        intent = np.hypot(intended[:, 0], intended[:, 1])
        meant = np.where(moving, intent > cfg.wheel_deadband, intent > cfg.wheel_start_speed)
        worst = _weighted_worst_error(error[meant], intent[meant], cfg.align_weight_speed)
        self._gain = float(_hermite_gain(worst, cfg.align_full_speed_error,
                                         cfg.align_zero_speed_error))
        if aligning:
            self._twist = np.zeros(3)            # the ramp starts once the wheels point right
            twist = self._twist.copy()
            if status == OK:
                message = 'starting from rest: steering the wheels first'
        return WheelCommandArrays(steer_target, steer_vel, error, drive, wheel, twist,
                                  status, message)

    # ----- pieces of the cycle ------------------------------------------------------------
    def _target_twist(self, now):
        """(twist, status, message): the command, or zero after the command timeout (the base
        then holds its position, still compensating if the surface is known)."""
        if self._cmd_time is None or now - self._cmd_time > self.config.cmd_timeout_s:
            if self._cmd_time is not None and not self._timed_out:
                self.timeouts += 1
                self._timed_out = True
            return np.zeros(3), OK, 'no command (timeout): holding position'
        return self._cmd, OK, 'running'

    def _surface_for(self, now):
        """(surface velocity (N, 2) for Algorithm 1, None) or (None, why the wheels brake)."""
        if not self.compensate:
            return np.zeros((self.n, 2)), None
        fresh = (self._surface_time is not None
                 and now - self._surface_time <= self.config.surface_timeout_s)
        if not fresh:
            return None, 'surface velocity stale or missing'
        if np.any(self._surface_on_line & self._surface_stale):
            return None, 'a wheel on the line has no trustworthy surface velocity'
        return self._surface, None

    def _held_surface(self, now):
        """The last trustworthy surface velocity while it is at most ``stale_hold_s`` old (the
        base stops on it), else None (brake)."""
        if self._good_surface is None or now - self._good_surface[0] > self.config.stale_hold_s:
            return None
        if not self._holding:
            self._holding = True
            self.stale_holds += 1
        return self._good_surface[1]

    def _limit_twist(self, target, dt):
        cfg = self.config
        t = target.copy()
        lin = math.hypot(t[0], t[1])
        if lin > cfg.max_linear_speed:
            t[:2] *= cfg.max_linear_speed / lin
        t[2] = float(np.clip(t[2], -cfg.max_angular_speed, cfg.max_angular_speed))
        if abs(t[0]) < cfg.twist_deadband and abs(t[1]) < cfg.twist_deadband:
            t[:2] = 0.0
        if abs(t[2]) < cfg.twist_deadband:
            t[2] = 0.0
        # Acceleration limits: the linear change limited as a vector, the angular on its own.
        delta = t - self._twist
        dlin = math.hypot(delta[0], delta[1])
        max_dlin = cfg.max_linear_accel * dt
        if dlin > max_dlin:
            delta[:2] *= max_dlin / dlin
        delta[2] = float(np.clip(delta[2], -cfg.max_angular_accel * dt,
                                 cfg.max_angular_accel * dt))
        self._twist = self._twist + delta
        return self._twist.copy()

    def _start_phase(self, twist, intended, measured):
        """True while a start from rest steers first (``twist``: this cycle's limited twist,
        ``intended`` (N, 2) m/s the wheel velocities it asks for, ``measured`` steering
        angles). The base is at rest once its twist is zero; a nonzero one from rest starts
        only when every wheel that is to move (faster than the start speed, or the deadband if
        it moves) is within ``start_align_error`` of the angle that twist asks of it."""
        cfg = self.config
        if not twist.any():
            self._start = 'rest'
        elif self._start == 'rest':
            self._start = 'aligning' if cfg.start_align_error > 0 else 'moving'
        if self._start != 'aligning':
            return False
        angle, _ = choose_steering(intended, measured, self._prev_target,
                                   cfg.flip_weight_measured, cfg.flip_weight_previous)
        speed = np.hypot(intended[:, 0], intended[:, 1])
        meant = np.where(self._moving, speed > cfg.wheel_deadband, speed > cfg.wheel_start_speed)
        if np.all(np.abs(wrap_angle(angle - measured))[meant] <= cfg.start_align_error):
            self._start = 'moving'
            return False
        return True

    def _moving_wheels(self, speed):
        """(N,) bool: the wheels that turn and drive this cycle (speed m/s); a standing wheel
        starts above ``wheel_start_speed``, a moving one stops below ``wheel_deadband``."""
        cfg = self.config
        self._moving = np.where(self._moving, speed > cfg.wheel_deadband,
                                speed > cfg.wheel_start_speed)
        return self._moving.copy()

    def _scale_to_limits(self, wheel):
        """Scale all wheels together so that none exceeds the drive motors' speed."""
        speed = np.hypot(wheel[:, 0], wheel[:, 1])
        limit = self.drive_rate_limit * self.radius
        peak = float(np.max(speed)) if len(speed) else 0.0
        if peak > limit:
            wheel = wheel * (limit / peak)
        return wheel

    def _slew_wheels(self, desired, dt):
        """Move each wheel's velocity command toward ``desired`` at most max_wheel_accel."""
        step = desired - self._wheel_cmd
        size = np.hypot(step[:, 0], step[:, 1])
        max_step = self.config.max_wheel_accel * dt
        scale = np.where(size > max_step, max_step / np.maximum(size, 1e-12), 1.0)
        self._wheel_cmd = self._wheel_cmd + step * scale[:, None]
        return self._wheel_cmd.copy()

    def _steering_loop(self, error, target_rate, dt):
        """cob virtual spring-damper, integrating a = (k e - d u) / m into the steering rate,
        plus the target's own rate as feedforward.

        The slewed wheel commands turn the steering target smoothly (an edge crossing turns it
        by atan(v_line / v_robot) within a fraction of a second); feeding that rate forward lets
        the wheel follow instead of lagging by the loop's time constant. A target that jumps
        faster than ``steer_feedforward_max`` (a new twist from rest, a flip) gets no
        feedforward: the loop alone takes it, within its velocity and acceleration caps.
        """
        cfg = self.config
        accel = (cfg.spring * error - cfg.damp * self._steer_u) / cfg.virt_mass
        accel = np.clip(accel, -cfg.dd_phi_max, cfg.dd_phi_max)
        self._steer_u = np.clip(self._steer_u + dt * accel, -cfg.d_phi_max, cfg.d_phi_max)
        feedforward = np.where(np.abs(target_rate) <= cfg.steer_feedforward_max, target_rate, 0.0)
        wanted = np.clip(self._steer_u + feedforward, -self.steer_rate_limit,
                         self.steer_rate_limit)
        # The command as a whole keeps the loop's acceleration cap (no torque spikes).
        step = cfg.dd_phi_max * dt
        self._steer_cmd = self._steer_cmd + np.clip(wanted - self._steer_cmd, -step, step)
        return self._steer_cmd.copy()

    def _brake(self, measured, status, message):
        """Stop every wheel relative to the floor under it and hold the steering angles."""
        self.reset()
        self._last_time = None
        self._prev_target = measured.copy()
        return self._stop(measured, status, message)

    def _stop(self, measured, status, message):
        zeros = np.zeros(self.n)
        angles = measured if measured.shape == (self.n,) else zeros
        angles = np.where(np.isfinite(angles), angles, 0.0)
        return WheelCommandArrays(angles, zeros, zeros.copy(), zeros.copy(),
                                  np.zeros((self.n, 2)), np.zeros(3), status, message)
