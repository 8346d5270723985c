"""The controller core: Algorithm 1, limits, deadband, steering loop, timeout, NaN, staleness."""
import math
import unittest

import numpy as np

from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.control.swerve_kinematics import contact_velocities, wrap_angle
from assembly_line_nav.control.undercarriage_controller import (
    ERROR,
    OK,
    WARN,
    ControllerConfig,
    ControllerConfigError,
    UndercarriageController,
)
from assembly_line_nav.ros.params import ConfigError

GEOMETRY = load_urdf(default_urdf_path())
DT = 0.02


def make_controller(compensate=True, **overrides):
    cfg = ControllerConfig(**overrides)
    return UndercarriageController(GEOMETRY.steer_axes_xy, GEOMETRY.wheel_radius,
                                   GEOMETRY.steer_rate_limit, GEOMETRY.drive_rate_limit,
                                   cfg, compensate=compensate)


class IdealSteering:
    """Steering joints that follow the commanded rate exactly (a test double for the motors)."""

    def __init__(self, angles=None):
        self.angles = np.zeros(4) if angles is None else np.asarray(angles, dtype=float)

    def apply(self, out, dt):
        self.angles = wrap_angle(self.angles + out.steer_velocity * dt)


def run(ctrl, seconds, twist=None, surface=None, on_line=None, steering=None, t0=0.0):
    """Drive the controller for a while with a steady command and surface; return last output."""
    steering = steering or IdealSteering()
    t = t0
    out = None
    for _ in range(int(round(seconds / DT))):
        if twist is not None:
            ctrl.set_command(t, *twist)
        if surface is not None:
            ctrl.set_surface_velocity(t, surface, on_line if on_line is not None
                                      else np.ones(4, dtype=bool))
        out = ctrl.update(t, steering.angles)
        steering.apply(out, DT)
        t += DT
    return out, steering, t


def wheel_ground_velocity(out, steering):
    """Velocity of each wheel relative to its floor produced by the drive command."""
    r = GEOMETRY.wheel_radius
    return np.stack([out.drive_velocity * r * np.cos(steering.angles),
                     out.drive_velocity * r * np.sin(steering.angles)], axis=-1)


class TestAlgorithm1(unittest.TestCase):
    def test_zero_twist_on_moving_surface_commands_minus_surface(self):
        ctrl = make_controller()
        v_s = np.tile([0.15, -0.05], (4, 1))
        out, steering, _ = run(ctrl, 2.0, twist=(0, 0, 0), surface=v_s)
        np.testing.assert_allclose(wheel_ground_velocity(out, steering), -v_s, atol=1e-4)
        self.assertEqual(out.status, OK)

    def test_split_surface_only_wheels_on_line_compensate(self):
        ctrl = make_controller()
        v_s = np.array([[0.2, 0.0], [0.2, 0.0], [0.0, 0.0], [0.0, 0.0]])   # fl, bl on the line
        twist = (0.0, -0.3, 0.0)
        out, steering, _ = run(ctrl, 2.0, twist=twist, surface=v_s,
                               on_line=[True, True, False, False])
        expected = contact_velocities(GEOMETRY.steer_axes_xy, twist) - v_s
        np.testing.assert_allclose(wheel_ground_velocity(out, steering), expected, atol=1e-4)

    def test_nominal_controller_ignores_the_surface(self):
        ctrl = make_controller(compensate=False)
        twist = (0.3, 0.1, 0.2)
        out, steering, _ = run(ctrl, 2.0, twist=twist, surface=np.tile([0.2, 0.0], (4, 1)))
        expected = contact_velocities(GEOMETRY.steer_axes_xy, twist)
        np.testing.assert_allclose(wheel_ground_velocity(out, steering), expected, atol=1e-4)

    def test_surface_step_is_slewed_not_jumped(self):
        ctrl = make_controller(max_wheel_accel=2.0)
        steering = IdealSteering()
        t = 0.0
        for _ in range(50):
            ctrl.set_command(t, 0.3, 0.0, 0.0)
            ctrl.set_surface_velocity(t, np.zeros((4, 2)), np.zeros(4, dtype=bool))
            out = ctrl.update(t, steering.angles)
            steering.apply(out, DT)
            t += DT
        before = out.wheel_velocity.copy()
        # The line starts under every wheel at once: 0.2 m/s sideways.
        v_s = np.tile([0.0, 0.2], (4, 1))
        ctrl.set_command(t, 0.3, 0.0, 0.0)
        ctrl.set_surface_velocity(t, v_s, np.ones(4, dtype=bool))
        out = ctrl.update(t, steering.angles)
        step = np.hypot(*(out.wheel_velocity - before).T)
        np.testing.assert_allclose(step, 2.0 * DT, rtol=1e-9)
        out, steering, _ = run(ctrl, 1.0, twist=(0.3, 0, 0), surface=v_s, steering=steering,
                               t0=t + DT)
        np.testing.assert_allclose(out.wheel_velocity, [[0.3, -0.2]] * 4, atol=1e-9)


def base_twist(ground_velocity):
    """The base twist (vx, vy, wz) that best explains the wheels' ground velocities (N, 2)
    (least squares of eq. 1): what the wheels do to the base."""
    x, y = GEOMETRY.steer_axes_xy.T
    ones, zeros = np.ones_like(x), np.zeros_like(x)
    a = np.concatenate([np.stack([ones, zeros, -y], axis=1), np.stack([zeros, ones, x], axis=1)])
    b = np.concatenate([ground_velocity[:, 0], ground_velocity[:, 1]])
    return np.linalg.lstsq(a, b, rcond=None)[0]


def start_from_sideways(ctrl, seconds=1.5, surface=None):
    """Wheels at rest turned 90 deg (as a sideways hold leaves them), then 0.3 m/s forward:
    (the base's sideways displacement, m, per cycle; the outputs; the steering)."""
    steering = IdealSteering(np.full(4, math.pi / 2))
    y, ys, outs = 0.0, [], []
    for i in range(int(round(seconds / DT))):
        ctrl.set_command(i * DT, 0.3, 0.0, 0.0)
        if surface is not None:
            ctrl.set_surface_velocity(i * DT, surface, np.ones(4, dtype=bool))
        out = ctrl.update(i * DT, steering.angles)
        steering.apply(out, DT)
        relative = base_twist(wheel_ground_velocity(out, steering))
        y += relative[1] * DT
        ys.append(y)
        outs.append(out)
    return np.array(ys), outs, steering


class TestStartFromRest(unittest.TestCase):
    def test_the_wheels_turn_before_the_base_moves(self):
        """No drive until every wheel is within start_align_error of its target; then the
        ramp starts from zero, and the base has not been pushed sideways."""
        ctrl = make_controller(compensate=False)
        tol = ctrl.config.start_align_error
        ys, outs, steering = start_from_sideways(ctrl)
        started = next(i for i, o in enumerate(outs) if np.any(o.drive_velocity != 0))
        self.assertGreater(started, 5)                        # a 90 deg turn takes a while
        for out in outs[1:started]:        # (the first cycle, dt 0, has no twist yet)
            np.testing.assert_allclose(out.twist, 0.0)
            self.assertIn('steering the wheels first', out.message)
            self.assertTrue(np.any(np.abs(out.steer_error) > tol))
        self.assertTrue(np.all(np.abs(outs[started].steer_error) <= tol + 1e-12))
        self.assertAlmostEqual(outs[started].twist[0], ctrl.config.max_linear_accel * DT)
        self.assertEqual(outs[-1].message, 'running')
        np.testing.assert_allclose(steering.angles, 0.0, atol=0.01)
        self.assertLess(np.max(np.abs(ys)), 0.0015)           # 2.5 cm without (below)

    def test_without_it_the_base_is_pushed_sideways(self):
        """The same start with the alignment gain alone (start_align_error 0) drives while
        the wheels turn: the case the steer-first start exists for (so the test above can
        fail)."""
        ys, _, _ = start_from_sideways(make_controller(compensate=False, start_align_error=0.0))
        self.assertGreater(np.max(np.abs(ys)), 0.005)

    def test_wheels_on_a_moving_line_compensate_while_they_align(self):
        """On the line the floor wheels' part (minus the surface) is driven throughout; only
        the base's own motion waits."""
        surface = np.tile([0.0, 0.1], (4, 1))      # the line moving sideways under the robot
        ctrl = make_controller()
        _, settle, t = run(ctrl, 2.0, twist=(0.0, 0.0, 0.0), surface=surface)
        for _ in range(5):                     # the start: the wheels must turn from -90 deg
            ctrl.set_command(t, 0.3, 0.0, 0.0)
            ctrl.set_surface_velocity(t, surface, np.ones(4, dtype=bool))
            out = ctrl.update(t, settle.angles)
            settle.apply(out, DT)
            t += DT
            np.testing.assert_allclose(out.twist, 0.0)
            np.testing.assert_allclose(out.wheel_velocity, -surface, atol=1e-9)

    def test_a_wheel_already_aligned_starts_at_once(self):
        ctrl = make_controller(compensate=False)
        out, _, t = run(ctrl, 0.1, twist=(0.0, 0.0, 0.0))
        ctrl.set_command(t, 0.3, 0.0, 0.0)
        out = ctrl.update(t, np.zeros(4))
        self.assertAlmostEqual(out.twist[0], ctrl.config.max_linear_accel * DT)


class TestLimits(unittest.TestCase):
    def test_linear_speed_norm_limited(self):
        ctrl = make_controller(compensate=False)
        out, _, _ = run(ctrl, 4.0, twist=(1.0, 1.0, 0.0))
        self.assertAlmostEqual(math.hypot(*out.twist[:2]), 1.2, places=9)
        np.testing.assert_allclose(out.twist[:2] / np.linalg.norm(out.twist[:2]),
                                   [math.sqrt(0.5)] * 2)

    def test_acceleration_limited(self):
        ctrl = make_controller(compensate=False, max_linear_accel=1.0)
        ctrl.set_command(0.0, 1.0, 0.0, 0.0)
        ctrl.update(0.0, np.zeros(4))
        ctrl.set_command(DT, 1.0, 0.0, 0.0)
        out = ctrl.update(DT, np.zeros(4))
        self.assertAlmostEqual(out.twist[0], 1.0 * DT)

    def test_all_wheels_scaled_together_when_one_saturates(self):
        # Fast rotation plus translation: the farthest wheel exceeds the drive limit.
        ctrl = make_controller(compensate=False, max_angular_speed=10.0, max_angular_accel=1e3,
                               max_linear_accel=1e3, max_wheel_accel=1e3)
        twist = (1.2, 0.0, 3.0)
        out, _, _ = run(ctrl, 1.0, twist=twist)
        wanted = contact_velocities(GEOMETRY.steer_axes_xy, twist)
        speeds = np.hypot(*out.wheel_velocity.T)
        limit = GEOMETRY.drive_rate_limit * GEOMETRY.wheel_radius
        self.assertAlmostEqual(speeds.max(), limit, places=6)
        ratio = speeds / np.hypot(*wanted.T)
        np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)   # a common scale
        np.testing.assert_allclose(out.wheel_velocity, wanted * ratio[0], atol=1e-9)

    def test_drive_slowed_while_steering_far_from_target(self):
        ctrl = make_controller(compensate=False)
        ctrl.set_command(0.0, 0.0, 0.5, 0.0)     # sideways; wheels start at 0 deg
        for i in range(5):
            out = ctrl.update(i * DT, np.zeros(4))   # wheels stuck at 0 deg
            ctrl.set_command(i * DT, 0.0, 0.5, 0.0)
        np.testing.assert_allclose(out.drive_velocity, 0.0, atol=1e-12)
        self.assertTrue(np.all(np.abs(out.steer_error) > 1.5))


class TestDeadbandAndSteering(unittest.TestCase):
    def test_zero_command_holds_wheel_angles(self):
        ctrl = make_controller(compensate=False)
        start = np.radians([30.0, -45.0, 100.0, 170.0])
        out, steering, _ = run(ctrl, 1.0, twist=(0.0, 0.0, 0.0),
                               steering=IdealSteering(start))
        np.testing.assert_allclose(steering.angles, start, atol=1e-12)
        np.testing.assert_allclose(out.drive_velocity, 0.0)
        out, steering, _ = run(ctrl, 1.0, twist=(1e-5, 0.0, 0.0), steering=steering)
        np.testing.assert_allclose(steering.angles, start, atol=1e-12)

    def test_a_standing_wheel_starts_only_above_the_start_speed(self):
        """A base at rest answering millimetres of localization noise keeps its wheels where
        they are; a real command turns them, and a moving wheel goes on down to the deadband."""
        ctrl = make_controller(compensate=False)
        cfg = ctrl.config
        assert cfg.wheel_deadband < 0.003 < cfg.wheel_start_speed < 0.008
        out, steering, t = run(ctrl, 1.0, twist=(0.0, 0.003, 0.0))       # sideways, 3 mm/s
        np.testing.assert_allclose(steering.angles, 0.0, atol=1e-12)
        np.testing.assert_allclose(out.drive_velocity, 0.0)
        # ... its part along the wheels' heading is still driven, without turning them
        out, steering, t = run(ctrl, 1.0, twist=(0.003, 0.003, 0.0), steering=steering, t0=t)
        np.testing.assert_allclose(steering.angles, 0.0, atol=1e-12)
        np.testing.assert_allclose(out.drive_velocity * GEOMETRY.wheel_radius, 0.003)
        out, steering, t = run(ctrl, 1.0, twist=(0.0, 0.008, 0.0), steering=steering, t0=t)
        np.testing.assert_allclose(np.abs(wrap_angle(steering.angles)), math.pi / 2, atol=0.01)
        out, steering, t = run(ctrl, 0.2, twist=(0.0, 0.003, 0.0), steering=steering, t0=t)
        np.testing.assert_allclose(np.hypot(*wheel_ground_velocity(out, steering).T), 0.003,
                                   atol=1e-4)

    def test_slow_wheels_far_from_their_target_hold_the_base(self):
        """All wheels slow (a start from rest, a hold): the fastest sets the scale of the
        steering errors, so wheels 90 deg off do not drive at 1 cm/s (weighted by the absolute
        speed, 1 cm/s of 0.05 would count a fifth of the error and let them drive)."""
        ctrl = make_controller(compensate=False)
        self.assertGreater(ctrl.config.align_weight_speed, 0.04)
        off = math.radians(80.0)                              # beyond align_zero_speed_error
        for i in range(10):
            ctrl.set_command(i * DT, 0.01 * math.cos(off), 0.01 * math.sin(off), 0.0)
            out = ctrl.update(i * DT, np.zeros(4))           # wheels held at 0 deg
        self.assertTrue(np.all(np.abs(out.steer_error) > ctrl.config.align_zero_speed_error))
        np.testing.assert_allclose(out.drive_velocity, 0.0, atol=1e-12)

    def test_steering_loop_converges_without_overshoot_past_target(self):
        ctrl = make_controller(compensate=False)
        steering = IdealSteering()
        t, errors = 0.0, []
        for _ in range(100):
            ctrl.set_command(t, 0.2, 0.2, 0.0)   # target 45 deg
            out = ctrl.update(t, steering.angles)
            steering.apply(out, DT)
            errors.append(out.steer_error.copy())
            t += DT
        np.testing.assert_allclose(steering.angles, math.pi / 4, atol=1e-3)
        # Overdamped (zeta ~ 1.1): the error never changes sign by more than a hair.
        self.assertGreater(np.min(np.array(errors)), -0.01)

    def test_feedforward_follows_a_turning_target(self):
        def worst_lag(ff_max):
            ctrl = make_controller(compensate=False, steer_feedforward_max=ff_max)
            steering = IdealSteering()
            t, lag = 0.0, []
            for k in range(150):
                heading = 0.8 * t                       # the command turns at 0.8 rad/s
                ctrl.set_command(t, 0.3 * math.cos(heading), 0.3 * math.sin(heading), 0.0)
                out = ctrl.update(t, steering.angles)
                steering.apply(out, DT)
                if k > 100:
                    lag.append(np.abs(out.steer_error).max())
                t += DT
            return max(lag)
        with_ff, without_ff = worst_lag(10.0), worst_lag(0.0)
        self.assertLess(with_ff, 0.01)
        self.assertGreater(without_ff, 5 * with_ff)

    def test_target_jump_gets_no_feedforward_kick(self):
        ctrl = make_controller(compensate=False)
        ctrl.set_command(0.0, 0.0, 0.0, 0.0)
        ctrl.update(0.0, np.zeros(4))
        ctrl.set_command(DT, 0.0, 0.3, 0.0)               # 90 deg jump of every target
        out = ctrl.update(DT, np.zeros(4))
        # Only the loop acts, under its acceleration cap: at most dd_phi_max * dt.
        self.assertLessEqual(np.abs(out.steer_velocity).max(), 40.0 * DT + 1e-12)

    def test_shortest_path_across_pi(self):
        ctrl = make_controller(compensate=False)
        steering = IdealSteering(np.radians([170.0] * 4))
        ang = math.radians(-170.0)
        out, steering, _ = run(ctrl, 0.06, twist=(0.2 * math.cos(ang), 0.2 * math.sin(ang), 0),
                               steering=steering)
        # Turning +20 deg through pi, not -340 deg: the steering rate is positive.
        self.assertTrue(np.all(out.steer_velocity > 0))


class TestRidingWithTheBelt(unittest.TestCase):
    """A base straddling the line that moves with the belt (a goal riding with a car): the
    belt-side wheels' commands are a few mm/s in changing directions, their steering cannot
    follow, and the floor-side wheels must still get the full command."""

    @staticmethod
    def floor_wheel_speeds(align_weight_speed):
        ctrl = make_controller(align_weight_speed=align_weight_speed)
        steering = IdealSteering()
        on_line = np.array([True, True, False, False])          # fl, bl on the belt
        twist = (0.2, 0.0, 0.0)
        rng = np.random.default_rng(4)
        speeds, t = [], 0.0
        for _ in range(150):
            wobble = rng.normal(0.0, 0.004, 2)                  # the belt's speed, measured
            surface = np.zeros((4, 2))
            surface[on_line] = [0.2 + wobble[0], wobble[1]]
            ctrl.set_command(t, *twist)
            ctrl.set_surface_velocity(t, surface, on_line)
            out = ctrl.update(t, steering.angles)
            steering.apply(out, DT)
            speeds.append(np.hypot(*wheel_ground_velocity(out, steering)[2:].T).min())
            t += DT
        return np.array(speeds[50:])                            # after the 1 s start-up

    def test_the_floor_wheels_keep_the_commanded_speed(self):
        speeds = self.floor_wheel_speeds(ControllerConfig().align_weight_speed)
        self.assertGreater(speeds.min(), 0.19)

    def test_unweighted_the_belt_wheels_would_slow_the_base(self):
        """The test above can fail: with every moving wheel's error in full, the base's
        speed drops on many cycles."""
        speeds = self.floor_wheel_speeds(0.0)
        self.assertLess(speeds.min(), 0.17)
        self.assertGreater(int(np.sum(speeds < 0.19)), 10)


class TestSafety(unittest.TestCase):
    def test_nan_and_inf_commands_are_refused(self):
        ctrl = make_controller(compensate=False)
        self.assertTrue(ctrl.set_command(0.0, 0.2, 0.0, 0.0))
        self.assertFalse(ctrl.set_command(0.01, float('nan'), 0.0, 0.0))
        self.assertFalse(ctrl.set_command(0.01, 0.0, float('inf'), 0.0))
        self.assertEqual(ctrl.refused_commands, 2)
        out = ctrl.update(0.02, np.zeros(4))
        self.assertTrue(np.all(np.isfinite(out.drive_velocity)))
        self.assertTrue(np.all(np.isfinite(out.steer_velocity)))

    def test_nan_surface_is_refused(self):
        ctrl = make_controller()
        bad = np.full((4, 2), np.nan)
        self.assertFalse(ctrl.set_surface_velocity(0.0, bad, np.ones(4, dtype=bool)))
        self.assertEqual(ctrl.refused_surface, 1)

    def test_command_timeout_stops_the_robot(self):
        ctrl = make_controller(compensate=False, cmd_timeout_s=0.5)
        steering = IdealSteering()
        t = 0.0
        for _ in range(100):
            ctrl.set_command(t, 0.5, 0.0, 0.0)
            out = ctrl.update(t, steering.angles)
            steering.apply(out, DT)
            t += DT
        self.assertGreater(out.drive_velocity.min(), 5.0)
        for _ in range(int(0.5 / DT) - 1):          # silence shorter than the timeout
            out = ctrl.update(t, steering.angles)
            t += DT
        self.assertGreater(out.drive_velocity.min(), 5.0)
        for _ in range(100):                        # past the timeout: decelerate to zero
            out = ctrl.update(t, steering.angles)
            t += DT
        np.testing.assert_allclose(out.drive_velocity, 0.0, atol=1e-9)
        self.assertEqual(ctrl.timeouts, 1)

    def test_stale_surface_brakes(self):
        ctrl = make_controller(surface_timeout_s=0.25, stale_hold_s=0.5)
        v_s = np.tile([0.2, 0.0], (4, 1))
        out, steering, t = run(ctrl, 1.0, twist=(0, 0, 0), surface=v_s)
        self.assertGreater(np.abs(out.drive_velocity).min(), 1.0)
        t_last = t - DT                             # the last surface velocity's time
        for _ in range(40):                         # surface data stops arriving
            ctrl.set_command(t, 0.0, 0.0, 0.0)
            out = ctrl.update(t, steering.angles)
            if t - t_last <= 0.25 + 1e-9:           # fresh: compensating
                self.assertEqual(out.status, OK)
            elif t - t_last <= 0.5 - 1e-9:          # stale: stopping on the last one
                self.assertEqual(out.status, WARN)
                self.assertGreater(np.abs(out.drive_velocity).min(), 1.0)
            t += DT
        self.assertEqual(out.status, ERROR)
        self.assertIn('braking', out.message)
        np.testing.assert_allclose(out.drive_velocity, 0.0)
        np.testing.assert_allclose(out.steer_velocity, 0.0)
        self.assertEqual(ctrl.stale_holds, 1)

    def test_stale_surface_stops_the_base_on_the_last_estimate(self):
        """Straddling and driving, a wheel on the line goes stale: the twist ramps down while
        the belt-side wheels keep compensating with the last trustworthy velocity (braking at
        once would hand them to the belt), then the wheels brake."""
        ctrl = make_controller(stale_hold_s=0.5)
        on_line = np.array([True, True, False, False])
        v_s = np.array([[0.2, 0.0], [0.2, 0.0], [0.0, 0.0], [0.0, 0.0]])
        out, steering, t = run(ctrl, 2.0, twist=(0.0, 0.3, 0.0), surface=v_s, on_line=on_line)
        self.assertEqual(out.status, OK)
        stale = on_line.copy()
        hold = []
        for _ in range(30):
            ctrl.set_command(t, 0.0, 0.3, 0.0)      # the follower still commands
            ctrl.set_surface_velocity(t, v_s, on_line, stale=stale)
            out = ctrl.update(t, steering.angles)
            steering.apply(out, DT)
            hold.append((out.status, out.twist.copy(), out.wheel_velocity.copy()))
            t += DT
        statuses = [h[0] for h in hold]
        self.assertEqual(statuses[:24], [WARN] * 24)
        self.assertEqual(statuses[-1], ERROR)
        twist_at_stop = hold[20][1]                 # 0.3 m/s at 1 m/s^2: zero after 0.3 s
        np.testing.assert_allclose(twist_at_stop, 0.0, atol=1e-9)
        np.testing.assert_allclose(hold[23][2][:2], -v_s[:2], atol=1e-3)   # still compensating
        np.testing.assert_allclose(hold[-1][2], 0.0, atol=1e-9)            # then braked

    def test_stale_hold_zero_brakes_at_once(self):
        ctrl = make_controller(stale_hold_s=0.0)
        v_s = np.tile([0.2, 0.0], (4, 1))
        out, steering, t = run(ctrl, 1.0, twist=(0, 0, 0), surface=v_s)
        ctrl.set_surface_velocity(t, v_s, np.ones(4, dtype=bool), stale=np.ones(4, dtype=bool))
        self.assertEqual(ctrl.update(t, steering.angles).status, ERROR)

    def test_implausible_surface_velocity_is_refused(self):
        # issue 10 item 6: a surface velocity of 100 m/s drove the wheels at the motor limit
        ctrl = make_controller()
        v_s = np.tile([100.0, 0.0], (4, 1))
        out, _, _ = run(ctrl, 1.0, twist=(0, 0, 0), surface=v_s)
        self.assertLess(np.abs(out.drive_velocity).max(), 0.01 * GEOMETRY.drive_rate_limit)
        self.assertEqual(out.status, ERROR)       # nothing plausible arrived: braking
        self.assertEqual(ctrl.implausible_surface, 50)
        self.assertEqual(ctrl.refused_surface, 50)
        # one wheel is enough, whether it is on the line or not
        self.assertFalse(ctrl.set_surface_velocity(1.0, [[0.1, 0], [0, 0], [0, 0], [0, -1.5]],
                                                   [True, True, False, False]))

    def test_implausible_glitch_keeps_the_last_velocity_then_brakes(self):
        ctrl = make_controller(max_surface_speed=1.0, surface_timeout_s=0.25)
        v_s = np.tile([0.2, 0.0], (4, 1))
        out, steering, t = run(ctrl, 1.0, twist=(0, 0, 0), surface=v_s)
        for _ in range(5):                        # 0.1 s of a broken sensor
            self.assertFalse(ctrl.set_surface_velocity(t, v_s * 500, np.ones(4, dtype=bool)))
            ctrl.set_command(t, 0.0, 0.0, 0.0)
            out = ctrl.update(t, steering.angles)
            steering.apply(out, DT)
            t += DT
        self.assertEqual(out.status, OK)          # still compensating with the last good one
        np.testing.assert_allclose(out.wheel_velocity, -v_s, atol=1e-9)
        for _ in range(25):                       # past the surface timeout and the stale
            ctrl.set_surface_velocity(t, v_s * 500, np.ones(4, dtype=bool))   # hold: brake
            out = ctrl.update(t, steering.angles)
            t += DT
        self.assertEqual(out.status, ERROR)
        np.testing.assert_allclose(out.drive_velocity, 0.0)
        self.assertEqual(ctrl.implausible_surface, 30)
        # a plausible one brings compensation back
        ctrl.set_surface_velocity(t, v_s, np.ones(4, dtype=bool))
        self.assertEqual(ctrl.update(t, steering.angles).status, OK)

    def test_wheel_on_line_flagged_stale_brakes(self):
        ctrl = make_controller()
        ctrl.set_command(0.0, 0.2, 0.0, 0.0)
        ctrl.set_surface_velocity(0.0, np.zeros((4, 2)), [True, False, False, False],
                                  stale=[True, False, False, False])
        out = ctrl.update(0.0, np.zeros(4))
        self.assertEqual(out.status, ERROR)
        np.testing.assert_allclose(out.drive_velocity, 0.0)
        # Stale flag on a wheel that is NOT on the line does not stop the robot.
        ctrl.set_surface_velocity(0.02, np.zeros((4, 2)), [False] * 4, stale=[True] * 4)
        out = ctrl.update(0.02, np.zeros(4))
        self.assertEqual(out.status, OK)

    def test_nan_steering_measurement_stops(self):
        ctrl = make_controller(compensate=False)
        ctrl.set_command(0.0, 0.2, 0.0, 0.0)
        out = ctrl.update(0.0, [0.0, np.nan, 0.0, 0.0])
        self.assertEqual(out.status, ERROR)
        np.testing.assert_allclose(out.drive_velocity, 0.0)

    def test_time_jump_backwards_resets_instead_of_integrating(self):
        ctrl = make_controller(compensate=False)
        run(ctrl, 1.0, twist=(0.5, 0, 0), t0=100.0)
        ctrl.set_command(5.0, 0.5, 0.0, 0.0)
        out = ctrl.update(5.0, np.zeros(4))           # clock went back (bag loop, sim reset)
        np.testing.assert_allclose(out.twist, 0.0)      # restarts from rest, no negative dt


class TestConfig(unittest.TestCase):
    def test_bad_values_are_named(self):
        with self.assertRaisesRegex(ControllerConfigError, 'spring'):
            ControllerConfig(spring=-1.0).validate()
        with self.assertRaisesRegex(ControllerConfigError, 'align'):
            ControllerConfig(align_full_speed_error=1.4).validate()
        with self.assertRaisesRegex(ControllerConfigError, 'wheel_start_speed'):
            ControllerConfig(wheel_start_speed=0.001).validate()     # under the deadband
        for bad in (-0.1, 4.0, math.nan):
            with self.assertRaisesRegex(ControllerConfigError, 'start_align_error'):
                ControllerConfig(start_align_error=bad).validate()
        # the reader's error (control.controller_params) and the core's are both ConfigErrors
        self.assertTrue(issubclass(ControllerConfigError, ConfigError))


if __name__ == '__main__':
    unittest.main()
