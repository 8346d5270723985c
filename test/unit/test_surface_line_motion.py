"""The line's starts and stops from the belt's displacement (sensing/line_motion_model.py).

Synthetic runs with the simulator's noise: the scan matcher's pose 0.9 mm (1 sigma, white, one
per 40 ms; results/localization_carried measured 0.83 / 0.58 mm along / across), four PX4Flows
at 100 Hz with 3 cm/s per axis; the robot carried by the line (its relative flow zero).
"""
import math
import unittest

import numpy as np

from assembly_line_nav.sensing.line_motion_model import (
    START,
    STOP,
    BeltDisplacement,
    LineMotionConfig,
    RampTracker,
    fit_ramp_time,
    ramp_glr,
    ramp_shape,
    ramp_speed,
)
from assembly_line_nav.sensing.line_state import LineStateDetector

from .test_surface_estimation import GEOMETRY, LINE, make_estimator

POSE_SIGMA = 0.0009
FLOW_SIGMA = 0.03
SENSORS = {'fl': 0.3, 'bl': -0.3, 'br': -0.3, 'fr': 0.3}
DT = 0.01


def belt_speed(times, schedule, on_speed, ramp_s):
    """The line's speed at each time: linear ramps of ``ramp_s`` at each (t, on) switch."""
    speed = np.zeros(len(times))
    for i, t in enumerate(times):
        s = 0.0
        for t_switch, on in schedule:
            if t >= t_switch:
                frac = min(1.0, (t - t_switch) / ramp_s)
                s = s + (on_speed - s) * frac if on else s * (1.0 - frac)
        speed[i] = s
    return speed


class CarriedRun:
    """A robot carried by the line: poses every 40 ms with noise, zero flow with noise."""

    def __init__(self, seed, duration_s, schedule, on_speed=0.19, ramp_s=1.0, config=None):
        self.rng = np.random.default_rng(seed)
        self.times = np.arange(0.0, duration_s, DT)
        self.speed = belt_speed(self.times, schedule, on_speed, ramp_s)
        self.position = np.cumsum(self.speed) * DT
        self.tracker = RampTracker(config or LineMotionConfig())
        self.events = []       # (t, Ramp) detections, (t, 'finish', Ramp) hand-overs
        self.moving = False
        self.level = 0.0
        self.max_stat_quiet = 0.0

    def step(self, i):
        t, tracker = self.times[i], self.tracker
        for name in SENSORS:
            tracker.belt.add_flow(name, t, self.rng.normal(0.0, FLOW_SIGMA), FLOW_SIGMA ** 2)
        if i % 4 == 0:
            p = self.position[i] + self.rng.normal(0.0, POSE_SIGMA)
            tracker.belt.add_pose(t, {n: p + off for n, off in SENSORS.items()})
        if tracker.belt.process(t):
            if tracker.ramp is None:
                ramp = tracker.test(self.moving, self.level)
                self.max_stat_quiet = max(self.max_stat_quiet, tracker.last_statistic)
                if ramp is not None:
                    self.events.append((t, ramp))
            else:
                tracker.refit()
        ramp = tracker.ramp
        if ramp is not None and ramp.settled(t, tracker.config.settle_s):
            ramp = tracker.finish()
            self.events.append((t, 'finish', ramp))
            self.moving = ramp.kind == START
            self.level = ramp.v_to if self.moving else 0.0

    def run(self):
        for i in range(len(self.times)):
            self.step(i)
        return self

    def detections(self):
        return [e for e in self.events if len(e) == 2]


class RampShape(unittest.TestCase):
    def test_displacement_and_speed_of_a_ramp(self):
        self.assertEqual(float(ramp_shape(-0.5, 1.0)), 0.0)
        self.assertAlmostEqual(float(ramp_shape(0.5, 1.0)), 0.125)
        self.assertAlmostEqual(float(ramp_shape(3.0, 1.0)), 2.5)
        self.assertEqual(ramp_speed(-1.0, 2.0), 0.0)
        self.assertAlmostEqual(ramp_speed(0.5, 2.0), 0.25)
        self.assertEqual(ramp_speed(5.0, 2.0), 1.0)

    def test_config_refuses_nonsense(self):
        for bad in ({'pose_sigma_m': 0.0}, {'threshold': -1.0}, {'settle_s': -0.1},
                    {'min_reference_samples': 1}, {'history_s': 1.0},
                    {'ramp_s': math.nan}):
            with self.assertRaises(ValueError, msg=str(bad)):
                LineMotionConfig(**bad)


class Displacement(unittest.TestCase):
    def test_flow_plus_pose_is_the_belt_whatever_the_robot_does(self):
        """The robot walks on a moving belt: the pose alone moves at robot + belt, the
        displacement at the belt's speed only."""
        belt = BeltDisplacement(LineMotionConfig())
        v_belt, v_walk = 0.15, -0.3          # the robot walks against the belt
        for i in range(200):
            t = i * DT
            belt.add_flow('fl', t, -v_walk, 1e-6)   # the ground relative to the sensor
            if i % 4 == 0:
                belt.add_pose(t, {'fl': (v_belt + v_walk) * t})
            belt.process(t)
        t, z, q = belt.arrays()
        slope = np.polyfit(t, z, 1)[0]
        self.assertAlmostEqual(slope, v_belt, places=3)
        self.assertTrue(np.all(q[1:] > 0))

    def test_a_sensor_leaving_the_line_or_a_flow_gap_breaks_nothing_else(self):
        belt = BeltDisplacement(LineMotionConfig())
        for i in range(100):
            t = i * DT
            belt.add_flow('fl', t, 0.0, 1e-6)
            if i < 50 or i > 60:                 # fr: a 0.1 s gap
                belt.add_flow('fr', t, 0.0, 1e-6)
            if i % 4 == 0:
                belt.add_pose(t, {'fl': 0.01 * t, 'fr': 0.01 * t})
            belt.process(t)
        self.assertEqual(belt.gaps, 0)
        t, z, _ = belt.arrays()
        self.assertEqual(len(t), 25)
        belt.add_pose(1.0, {})                   # no sensor over the line: samples restart
        belt.process(1.0)
        self.assertEqual(belt.gaps, 1)
        self.assertEqual(len(belt.arrays()[0]), 0)

    def test_a_pose_waits_for_the_flow_at_its_stamp(self):
        belt = BeltDisplacement(LineMotionConfig())
        belt.add_flow('fl', 0.0, 0.0, 1e-6)
        belt.add_flow('fl', 0.01, 0.0, 1e-6)
        belt.add_pose(0.0, {'fl': 0.0})
        belt.add_pose(0.04, {'fl': 0.0})
        self.assertEqual(belt.process(0.045), 0)     # the flow is still at 0.01
        for k in range(2, 5):
            belt.add_flow('fl', 0.01 * k, 0.0, 1e-6)
        self.assertEqual(belt.process(0.045), 1)


    def test_a_pose_its_flow_has_not_reached_is_dropped_not_a_break(self):
        """A late flow (the pose gave up waiting) loses that pose only: B runs on from the pose
        before it, continuous, instead of starting over."""
        belt = BeltDisplacement(LineMotionConfig())
        v_belt = 0.1
        for i in range(60):                       # 0 .. 0.59 s, a pose every 40 ms
            t = i * DT
            belt.add_flow('fl', t, 0.0, 1e-6)
            if i % 4 == 0:
                belt.add_pose(t, {'fl': v_belt * t})
            belt.process(t)
        n = len(belt.arrays()[0])
        belt.add_pose(0.64, {'fl': v_belt * 0.64})   # the flow stops at 0.59 s for a while
        self.assertEqual(belt.process(0.64 + belt.config.pose_wait_s + 0.01), 0)
        self.assertEqual(belt.gaps, 0)            # the old rule: a break, B started over
        self.assertEqual(belt.skipped, 1)
        for i in range(60, 72):                   # the late flow arrives, no gap in its stamps
            belt.add_flow('fl', i * DT, 0.0, 1e-6)
        belt.add_pose(0.68, {'fl': v_belt * 0.68})
        self.assertEqual(belt.process(0.75), 1)
        t, z, _ = belt.arrays()
        self.assertEqual(belt.gaps, 0)
        self.assertEqual(len(t), n + 1)           # one sample more, from the pose before
        self.assertAlmostEqual(z[-1] - z[0], v_belt * (t[-1] - t[0]), places=9)


class StartDetection(unittest.TestCase):
    def test_a_start_is_found_within_0_35_s_and_backdated(self):
        for seed in range(5):
            run = CarriedRun(seed, 4.0, [(2.0, True)]).run()
            dets = run.detections()
            self.assertEqual(len(dets), 1, f'seed {seed}')
            t_det, ramp = dets[0]
            self.assertEqual(ramp.kind, START)
            self.assertLess(t_det - 2.0, 0.35, f'seed {seed}')
            self.assertLess(abs(ramp.t0 - 2.0), 0.06, f'seed {seed}')

    def test_the_followed_speed_tracks_the_ramp(self):
        run = CarriedRun(3, 4.0, [(2.0, True)])
        worst = 0.0
        for i in range(len(run.times)):
            run.step(i)
            ramp = run.tracker.ramp
            if ramp is not None and run.times[i] > ramp.t_detect + 0.1:
                worst = max(worst, abs(ramp.speed(run.times[i]) - run.speed[i]))
        self.assertLess(worst, 0.02)         # the default on-speed is 0.20, the line's 0.19

    def test_a_stop_is_found_within_0_35_s(self):
        for seed in range(3):
            run = CarriedRun(seed, 8.0, [(1.0, True), (6.0, False)]).run()
            dets = run.detections()
            self.assertEqual([r.kind for _, r in dets], [START, STOP], f'seed {seed}')
            t_det, ramp = dets[1]
            self.assertLess(t_det - 6.0, 0.35, f'seed {seed}')
            self.assertAlmostEqual(ramp.v_from, 0.19, delta=0.01)


class NoFalseDetection(unittest.TestCase):
    """60 s at rest and 60 s moving, noise only: the statistic stays under the threshold with
    a margin (it would fail with a test that ignored the flow integral's random walk)."""

    def test_at_rest(self):
        for seed in (0, 1):
            run = CarriedRun(seed, 60.0, []).run()
            self.assertEqual(run.detections(), [], f'seed {seed}')
            self.assertLess(run.max_stat_quiet, 0.8 * run.tracker.config.threshold)

    def test_while_moving(self):
        for seed in (0, 1):
            run = CarriedRun(seed, 62.0, [(-2.0, True)])
            run.moving, run.level = True, 0.19
            run.run()
            self.assertEqual(run.detections(), [], f'seed {seed}')


class Learning(unittest.TestCase):
    def test_on_speed_and_ramp_times_are_learned_from_a_cycle(self):
        config = LineMotionConfig(on_speed_mps=0.20, ramp_s=1.0)
        run = CarriedRun(4, 12.0, [(1.0, True), (7.0, False)], on_speed=0.16, ramp_s=1.5,
                         config=config).run()
        learner = run.tracker.learner
        self.assertEqual(learner.cycles, 2)
        self.assertAlmostEqual(learner.on_speed, 0.16, delta=0.005)
        self.assertAlmostEqual(learner.start_ramp_s, 1.5, delta=0.15)
        self.assertAlmostEqual(learner.stop_ramp_s, 1.5, delta=0.15)

    def test_fit_ramp_time_on_clean_data(self):
        t = np.arange(0.0, 4.0, 0.04)
        z = 0.01 + 0.18 * ramp_shape(t - 1.07, 1.3)
        t0, ramp_s, dv = fit_ramp_time(t, z, 0.0, 1.0, 1.0)
        self.assertAlmostEqual(t0, 1.07, delta=0.006)
        self.assertAlmostEqual(ramp_s, 1.3, delta=0.03)
        self.assertAlmostEqual(dv, 0.18, delta=0.003)

    def test_a_moving_belt_is_no_start(self):
        """Samples that move from their first (a robot arriving on a running line) never pass
        the at-rest test's flat reference."""
        t = np.arange(0.0, 1.5, 0.04)
        self.assertIsNone(ramp_glr(t, 0.1 * t, np.full(t.size, 1e-8), 0.2, 1.0,
                                   LineMotionConfig()))


class EstimatorFollowsTheRamp(unittest.TestCase):
    """The estimator whose separate velocity (the robot's, carried: the belt's) is 0.35 s late:
    every eq. 2b measurement waits for it, the scan poses and the flow show the start first,
    and the output follows the ramp."""

    @staticmethod
    def displacements(out):
        """Integrals of the published and the true speed to 0.5 s after the detection (m)."""
        first = next(t for t, _, e in out if e.line_state_moving)
        kept = [(truth, e.velocity[0, 0]) for t, truth, e in out if t <= first + 0.5]
        return (sum(v for _, v in kept) * 2 * DT, sum(truth for truth, _ in kept) * 2 * DT)

    def run_estimator(self, motion=True, catch_up_s=0.3, flow_sigma=FLOW_SIGMA,
                      velocity_gap=(math.inf, math.inf), pose_gap=(math.inf, math.inf)):
        """``velocity_gap`` / ``pose_gap``: (t0, t1) during which no separate velocity / no
        scan pose arrives (both: a stalled scan matcher)."""
        est = make_estimator(velocity_from_odom=False,
                             motion=LineMotionConfig(enabled=motion, catch_up_s=catch_up_s))
        rng = np.random.default_rng(7)
        times = np.arange(0.0, 4.0, DT)
        speed = belt_speed(times, [(2.0, True)], 0.20, 1.0)    # the default on-speed
        x = np.cumsum(speed) * DT
        names = [n for n in est._mounts]
        out = []
        for i, t in enumerate(times):
            pose = (x[i], 0.0, 0.0)
            est.add_robot_state(t, pose, (0.0, 0.0, 0.0))
            if i >= 35 and not velocity_gap[0] <= t < velocity_gap[1]:
                est.add_robot_velocity(times[i - 35], (speed[i - 35], 0.0, 0.0))
            for name in names:
                est.add_measurement(name, t, rng.normal(0.0, flow_sigma, 2),
                                    np.eye(2) * FLOW_SIGMA ** 2)
            if i % 4 == 0:
                pose_x = x[i] + rng.normal(0.0, POSE_SIGMA)
                if not pose_gap[0] <= t < pose_gap[1]:
                    est.add_scan_pose(t + 0.02, (pose_x, 0.0, 0.0))
            if i % 2 == 0:
                out.append((t, speed[i], est.update(t)))
        return out

    def test_start_detected_and_followed_with_the_model_variance(self):
        out = self.run_estimator()
        first = next(t for t, _, e in out if e.line_state_moving)
        self.assertLess(first - 2.0, 0.35)
        sigma = LineMotionConfig().model_speed_sigma_mps
        for t, truth, e in out:
            self.assertTrue(t < 0.4 or np.all(e.on_line), f't={t}')
            if first + 0.1 < t < 3.0:
                self.assertLess(abs(e.line_speed - truth), 0.02, f't={t}')
                self.assertAlmostEqual(e.line_speed_var, sigma ** 2)
        # after the ramp and settle_s the filter has taken over at the fitted level
        t, truth, e = out[-1]
        self.assertTrue(e.line_state_moving)
        self.assertLess(abs(e.line_speed - truth), 0.01)
        self.assertNotAlmostEqual(e.line_speed_var, sigma ** 2)
        self.assertEqual(len(GEOMETRY.wheel_names), len(LINE.center) * 2)

    def test_a_stalled_velocity_source_stales_no_wheel_while_the_ramp_is_followed(self):
        """The ramp's model needs no new measurement: a 0.4 s stall of the separate velocity
        and the scan poses (a stalled scan matcher) right after the detection leaves every wheel
        trusted, on the ramp."""
        first = next(t for t, _, e in self.run_estimator() if e.line_state_moving)
        gap = (first + 0.05, first + 0.45)
        for t, truth, e in self.run_estimator(velocity_gap=gap, pose_gap=gap):
            if gap[0] <= t < gap[1]:
                self.assertFalse(e.stale.any(), f't={t}')
                self.assertLess(abs(e.velocity[0, 0] - truth), 0.03, f't={t}')

    def test_the_start_stop_watch_keeps_the_wheels_trusted_while_the_velocity_is_late(self):
        """At rest, with the velocity 0.4 s late but the scan poses coming, the watch on the
        belt's displacement would see a start: no wheel is stale. Without the poses as well
        nothing says the line still rests, and the wheels on it are."""
        gap = (1.0, 1.4)
        late_velocity = [e for t, _, e in self.run_estimator(velocity_gap=gap) if 1.2 <= t < 1.4]
        self.assertTrue(late_velocity)
        self.assertFalse(any(e.stale.any() for e in late_velocity))
        self.assertTrue(all(abs(e.velocity[0, 0]) < 1e-9 for e in late_velocity))
        both = [e for t, _, e in self.run_estimator(velocity_gap=gap, pose_gap=gap)
                if 1.35 <= t < 1.4]
        self.assertTrue(both)
        self.assertTrue(all(e.stale.all() and e.odom_fresh for e in both))

    def test_the_carried_displacement_is_caught_up(self):
        """The published speed's integral meets the belt's (its flow integral's random walk,
        1.7 mm in 1.3 s with the sensors' noise, left out here) 0.5 s after the detection,
        and would not without."""
        published, belt = self.displacements(self.run_estimator(flow_sigma=0.0))
        self.assertLess(abs(published - belt), 0.0025)
        published, belt = self.displacements(self.run_estimator(catch_up_s=0.0, flow_sigma=0.0))
        self.assertGreater(abs(belt - published), 0.0035)

    def test_without_it_the_start_is_seen_late(self):
        out = self.run_estimator(motion=False)
        first = next(t for t, _, e in out if e.line_state_moving)
        self.assertGreater(first - 2.0, 0.4)


class DetectorImposedState(unittest.TestCase):
    def test_set_state(self):
        det = LineStateDetector()
        det.set_state(1.0, True, -1)
        self.assertTrue(det.moving)
        self.assertEqual(det.direction, -1)
        self.assertIsNone(det.change_mean)
        det.set_state(2.0, False)
        self.assertFalse(det.moving)
        self.assertEqual(det.direction, 0)
        with self.assertRaises(ValueError):
            det.set_state(3.0, True, 0)
