"""One optic-flow measurement: the pure steps of the estimator, and that it runs them.

Issue 9 ("the tested function is not the one that runs"): the estimator's measurement path used
to re-derive eq. 2b, the covariance rotation and the over-the-line test inline. These tests
check each step on its own and that the estimator calls exactly these functions.
"""
import math
import unittest
from unittest import mock

import numpy as np

from assembly_line_nav.common.line_world import LineGeometry
from assembly_line_nav.common.robot_geometry import OPTIC_NAMES, default_urdf_path, load_urdf
from assembly_line_nav.common.se2 import rotation_2d
from assembly_line_nav.sensing import surface_estimation as se

GEOMETRY = load_urdf(default_urdf_path())
COV = np.eye(2) * 0.03 ** 2
LINE = LineGeometry(center=np.array([1.0, -2.0]), length=10.0, width=2.0,
                    yaw=math.radians(30.0))


def make_estimator(line=LINE, **kwargs):
    est = se.SurfaceVelocityEstimator(GEOMETRY.wheel_names, GEOMETRY.steer_axes_xy, line,
                                      se.EstimatorConfig(**kwargs))
    for name in OPTIC_NAMES:
        frame = GEOMETRY.frame(name)
        est.set_sensor_pose(name, frame.rotation, frame.xyz)
    return est


class CovarianceSteps(unittest.TestCase):
    def test_reading_covariance_defaults_symmetrises_and_refuses_non_finite(self):
        self.assertTrue(np.allclose(se.reading_covariance(None, 0.04), np.eye(2) * 0.04 ** 2))
        for unknown in (np.zeros((2, 2)), -np.eye(2), np.diag([1e-4, -1.0])):
            self.assertTrue(np.allclose(se.reading_covariance(unknown, 0.04),
                                        np.eye(2) * 0.04 ** 2))
        c = se.reading_covariance(np.array([[4.0, 1.0, 9.0], [3.0, 5.0, 9.0], [9, 9, 9]]), 0.1)
        self.assertTrue(np.array_equal(c, [[4.0, 2.0], [2.0, 5.0]]))
        self.assertIsNone(se.reading_covariance(np.eye(2) * math.nan, 0.04))
        self.assertIsNone(se.reading_covariance(np.array([[1.0, math.inf], [0, 1.0]]), 0.04))

    def test_rotation_floor_and_sigma(self):
        rot = rotation_2d(0.7)
        cov = np.diag([4e-4, 1e-6])
        rotated = se.rotate_covariance(rot, cov)
        self.assertTrue(np.allclose(rotated, rot @ cov @ rot.T))
        self.assertTrue(np.array_equal(rotated, rotated.T))
        floored = se.floored_covariance(rotated, 0.005)
        self.assertAlmostEqual(float(np.linalg.eigvalsh(floored)[0]), 0.005 ** 2)
        # the deficit goes on both axes: the principal axes and the larger variance's excess stay
        self.assertTrue(np.allclose(floored - rotated, (0.005 ** 2 - 1e-6) * np.eye(2)))
        self.assertIs(se.floored_covariance(rotated, 0.0001), rotated)
        self.assertAlmostEqual(se.largest_sigma(rotated), 0.02)

    def test_twist_covariance_at_a_body_point(self):
        twist_cov = np.diag([1e-4, 4e-4, 0.01])
        point = (0.3, -0.2)
        expected = np.diag([1e-4 + 0.01 * 0.2 ** 2, 4e-4 + 0.01 * 0.3 ** 2])
        expected[0, 1] = expected[1, 0] = -0.01 * (-0.2) * 0.3     # -c py px
        self.assertTrue(np.allclose(se.point_velocity_covariance(point, twist_cov), expected))

    def test_normalised_squared_error_is_the_mahalanobis_length(self):
        cov = np.array([[2.0, 0.5], [0.5, 1.0]])
        v = np.array([0.3, -0.7])
        self.assertAlmostEqual(se.normalised_squared_error(v, cov),
                               float(v @ np.linalg.inv(cov) @ v))


class LineSteps(unittest.TestCase):
    def test_sensor_position_in_map(self):
        x, y = se.sensor_position_in_map((1.0, 2.0, math.pi / 2), (0.3, 0.1))
        self.assertAlmostEqual(x, 0.9)
        self.assertAlmostEqual(y, 2.3)

    def test_over_line_edge_and_floor(self):
        def at(along, across):
            return LINE.center + along * LINE.direction + across * LINE.normal

        margin = 0.02
        self.assertEqual(se.classify_over_line(LINE, at(0.0, 0.0), margin), se.OVER_LINE)
        self.assertEqual(se.classify_over_line(LINE, at(-4.97, 0.97), margin), se.OVER_LINE)
        self.assertEqual(se.classify_over_line(LINE, at(0.0, 0.99), margin), se.EDGE)
        self.assertEqual(se.classify_over_line(LINE, at(0.0, -1.01), margin), se.EDGE)
        self.assertEqual(se.classify_over_line(LINE, at(5.01, 0.0), margin), se.EDGE)
        self.assertEqual(se.classify_over_line(LINE, at(0.0, 1.04), margin), se.FLOOR)
        self.assertEqual(se.classify_over_line(LINE, at(-5.03, 0.0), margin), se.FLOOR)
        # no margin: no edge band
        self.assertEqual(se.classify_over_line(LINE, at(0.0, 0.999), 0.0), se.OVER_LINE)
        self.assertEqual(se.classify_over_line(LINE, at(0.0, 1.001), 0.0), se.FLOOR)

    def test_split_along_line_in_base_axes(self):
        yaw = 1.1
        to_base = rotation_2d(yaw).T
        v_map = 0.2 * LINE.direction + 0.05 * LINE.normal
        cov = np.array([[4e-4, 1e-4], [1e-4, 9e-4]])
        along, across, var_along, var_across = se.split_along_line(to_base @ v_map, cov, yaw,
                                                                   LINE)
        self.assertAlmostEqual(along, 0.2)
        self.assertAlmostEqual(across, 0.05)
        d, n = to_base @ LINE.direction, to_base @ LINE.normal
        self.assertAlmostEqual(var_along, float(d @ cov @ d))
        self.assertAlmostEqual(var_across, float(n @ cov @ n))


class Spy:
    """Wraps a module function: counts its calls and keeps its last return value."""

    def __init__(self, function):
        self.function, self.call_count, self.last_return = function, 0, None

    def __call__(self, *args, **kwargs):
        self.call_count += 1
        self.last_return = self.function(*args, **kwargs)
        return self.last_return


class TheEstimatorRunsTheTestedSteps(unittest.TestCase):
    """Each tested step is the one the estimator's measurement path calls."""

    STEPS = ('absolute_surface_velocity', 'rotate_covariance', 'floored_covariance',
             'point_velocity_covariance', 'classify_over_line', 'split_along_line')

    def test_an_accepted_measurement_goes_through_every_step(self):
        est = make_estimator()
        pose, twist = (1.0, -2.0, 1.1), (0.25, 0.1, -0.6)
        est.add_robot_state(1.0, pose, twist, np.eye(3) * 1e-6)
        spies = {name: Spy(getattr(se, name)) for name in self.STEPS}
        for name, spy in spies.items():
            mock.patch.object(se, name, spy).start()
        self.addCleanup(mock.patch.stopall)
        frame = GEOMETRY.frame('optic_fl')
        sensor_xy = frame.xyz[:2]
        p_map = se.sensor_position_in_map(pose, sensor_xy)
        v_map = LINE.surface_velocity(np.array([p_map]), 0.15)[0]
        v_rel_base = se.relative_ground_velocity(rotation_2d(pose[2]).T @ v_map, sensor_xy,
                                                 twist)
        v_rel = (frame.rotation.T @ np.r_[v_rel_base, 0.0])[:2]
        self.assertEqual(est.add_measurement('optic_fl', 1.0, v_rel, COV), se.ACCEPTED)
        for name, spy in spies.items():
            self.assertEqual(spy.call_count, 1, name)
        v_abs = spies['absolute_surface_velocity'].last_return
        self.assertTrue(np.allclose(v_abs, rotation_2d(pose[2]).T @ v_map))
        self.assertEqual(spies['classify_over_line'].last_return, se.OVER_LINE)
        along = spies['split_along_line'].last_return[0]
        self.assertAlmostEqual(along, 0.15)

    def test_a_floor_measurement_is_classified_by_the_tested_test(self):
        est = make_estimator()
        est.add_robot_state(0.0, (20.0, 20.0, 0.0), (0.0, 0.0, 0.0))
        spy = Spy(se.classify_over_line)
        with mock.patch.object(se, 'classify_over_line', spy):
            self.assertEqual(est.add_measurement('optic_bl', 0.0, [0.0, 0.0], COV), se.FLOOR)
        self.assertEqual(spy.call_count, 1)
        self.assertEqual(spy.last_return, se.FLOOR)


def reading_for(name, pose, twist, line, line_speed):
    """Noise-free sensor-frame reading of sensor ``name`` (inverse of eq. 2b)."""
    frame = GEOMETRY.frame(name)
    sensor_xy = frame.xyz[:2]
    p_map = se.sensor_position_in_map(pose, sensor_xy)
    v_map = line.surface_velocity(np.array([p_map]), line_speed)[0]
    v_rel_base = se.relative_ground_velocity(rotation_2d(pose[2]).T @ v_map, sensor_xy, twist)
    return (frame.rotation.T @ np.r_[v_rel_base, 0.0])[:2]


class Plausibility(unittest.TestCase):
    """Issue 10 item 6: a surface velocity of 100 m/s used to drive the wheels."""

    def test_bound(self):
        self.assertTrue(se.is_plausible((0.6, 0.8), 1.0))
        self.assertFalse(se.is_plausible((0.6, 0.81), 1.0))
        self.assertFalse(se.is_plausible((math.nan, 0.0), 1.0))
        with self.assertRaises(ValueError):
            se.EstimatorConfig(max_plausible_speed_mps=0.0)

    def test_implausible_measurements_are_refused_counted_and_never_published(self):
        line = LineGeometry(center=np.array([0.0, 0.0]), length=40.0, width=1.5, yaw=0.0)
        est = make_estimator(line=line)
        pose, twist = (0.0, 0.0, 0.3), (0.05, 0.0, 0.1)
        rng = np.random.default_rng(5)
        statuses = []
        for k in range(1, 301):
            t = 0.01 * k
            est.add_robot_state(t, pose, twist)
            for name in OPTIC_NAMES:
                # optic_fl reads a belt at 100 m/s, the others the real 0.10 m/s
                speed = 100.0 if name == 'optic_fl' else 0.10
                v = reading_for(name, pose, twist, line, speed) + rng.normal(0.0, 0.003, 2)
                status = est.add_measurement(name, t, v, COV)
                if name == 'optic_fl':
                    statuses.append(status)
            out = est.update(t)
            self.assertLessEqual(float(np.max(np.linalg.norm(out.velocity, axis=1))),
                                 est.config.max_plausible_speed_mps)
        self.assertEqual(set(statuses), {se.IMPLAUSIBLE})
        self.assertEqual(est.sensors['optic_fl'].rejected[se.IMPLAUSIBLE], 300)
        self.assertEqual(est.sensors['optic_fl'].accepted, 0)
        self.assertTrue(out.line_state_moving)
        self.assertAlmostEqual(out.line_speed, 0.10, delta=0.01)

    def test_the_bound_is_a_parameter(self):
        line = LineGeometry(center=np.array([0.0, 0.0]), length=40.0, width=1.5, yaw=0.0)
        est = make_estimator(line=line, max_plausible_speed_mps=0.15)
        pose = (0.0, 0.0, 0.0)
        est.add_robot_state(0.0, pose, (0.0, 0.0, 0.0))
        v = reading_for('optic_fl', pose, (0.0, 0.0, 0.0), line, 0.2)
        self.assertEqual(est.add_measurement('optic_fl', 0.0, v, COV), se.IMPLAUSIBLE)
        v = reading_for('optic_fl', pose, (0.0, 0.0, 0.0), line, 0.1)
        self.assertEqual(est.add_measurement('optic_fl', 0.0, v, COV), se.ACCEPTED)


class StatusSnapshot(unittest.TestCase):
    def test_a_snapshot_does_not_change_with_later_measurements(self):
        est = make_estimator()
        est.add_robot_state(0.0, (20.0, 20.0, 0.0), (0.0, 0.0, 0.0))
        est.add_measurement('optic_fl', 0.0, [0.0, 0.0], COV)
        snap = est.sensors['optic_fl'].snapshot()
        est.add_measurement('optic_fl', 0.01, [math.nan, 0.0], COV)
        self.assertEqual((snap.received, snap.floor, snap.rejected[se.NOT_FINITE]), (1, 1, 0))
        self.assertEqual(est.sensors['optic_fl'].rejected[se.NOT_FINITE], 1)


if __name__ == '__main__':
    unittest.main()
