"""Path follower core: polyline geometry, convergence onto a path, holding a goal, the node's
session (which path from when), the bounded driven path and the node's parameters."""
import math
import os
import unittest

import numpy as np
import yaml

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.control.follower_params import DEFAULT_POSE_TOPIC, read_config
from assembly_line_nav.control.path_following import (
    DrivenPath,
    FollowerConfig,
    FollowingSession,
    Path,
    PathError,
    PathFollower,
)
from assembly_line_nav.ros.params import ParamReader

from . import refusals


def integrate(follower, pose, t_end, dt=0.02, disturbance=(0.0, 0.0)):
    """Ideal holonomic base: the commanded body twist happens, plus a map-frame drift."""
    x, y, yaw = pose
    t = 0.0
    trace = []
    while t < t_end:
        out = follower.update(t, (x, y, yaw))
        vx, vy, wz = out.twist
        c, s = math.cos(yaw), math.sin(yaw)
        x += (c * vx - s * vy + disturbance[0]) * dt
        y += (s * vx + c * vy + disturbance[1]) * dt
        yaw += wz * dt
        t += dt
        trace.append((t, x, y, yaw, out))
    return trace


class TestPath(unittest.TestCase):
    def test_path_geometry(self):
        path = Path([[0, 0, 0], [2, 0, 0], [2, 1, math.pi / 2]])
        self.assertAlmostEqual(path.length, 3.0)
        np.testing.assert_allclose(path.point_at(2.5), [2.0, 0.5])
        np.testing.assert_allclose(path.tangent_at(0.5), [1.0, 0.0])
        self.assertAlmostEqual(path.yaw_at(2.5)[0], math.pi / 4)
        np.testing.assert_allclose(path.distance([[1.0, 0.3], [2.4, 0.5], [-1.0, 0.0]]),
                                   [0.3, 0.4, 1.0])
        s, p = path.project([1.0, -0.2])
        self.assertAlmostEqual(s, 1.0)
        np.testing.assert_allclose(p, [1.0, 0.0])

    def test_yaw_interpolates_the_short_way(self):
        path = Path([[0, 0, math.radians(170)], [1, 0, math.radians(-170)]])
        self.assertAlmostEqual(abs(math.degrees(path.yaw_at(0.5)[0])), 180.0, places=6)

    def test_bad_paths_and_poses_are_refused(self):
        with self.assertRaises(PathError):
            Path([[0, 0]])
        with self.assertRaises(PathError):
            Path([[0, 0, float('nan')]])
        with self.assertRaises(PathError):
            FollowerConfig(speed=-0.1).validate()
        with self.assertRaises(PathError):
            PathFollower(Path([[0, 0, 0]])).update(0.0, (float('nan'), 0, 0))


class TestFollower(unittest.TestCase):
    def test_converges_onto_the_path_from_an_offset_start(self):
        path = Path([[0, 0, math.pi / 2], [0, 6, math.pi / 2]])
        follower = PathFollower(path, FollowerConfig(speed=0.3), start_time=0.0)
        trace = integrate(follower, (0.25, 0.0, math.pi / 2 + 0.2), 30.0)
        xy = np.array([[x, y] for _, x, y, _, _ in trace])
        dev = path.distance(xy)
        self.assertGreater(dev[0], 0.2)
        # Exponential decay of the cross-track error at k_position = 1.5 1/s: below 1 mm in 5 s.
        t = np.array([tr[0] for tr in trace])
        self.assertTrue(np.all(dev[t > 5.0] < 1e-3))
        self.assertLess(abs(trace[-1][1]), 1e-3)
        self.assertAlmostEqual(trace[-1][2], 6.0, delta=1e-3)
        self.assertAlmostEqual(trace[-1][3], math.pi / 2, delta=1e-3)
        self.assertTrue(trace[-1][4].goal_reached)

    def test_cruises_at_the_configured_speed(self):
        path = Path([[0, 0, 0], [10, 0, 0]])
        follower = PathFollower(path, FollowerConfig(speed=0.4, max_accel=0.5))
        trace = integrate(follower, (0.0, 0.0, 0.0), 6.0)
        x = np.array([tr[1] for tr in trace])
        t = np.array([tr[0] for tr in trace])
        mid = (t > 2.0) & (t < 6.0)
        np.testing.assert_allclose(np.diff(x[mid]) / 0.02, 0.4, atol=1e-6)

    def test_holds_a_goal_against_a_steady_drift(self):
        """A one-waypoint path is a P hold: a drift d gives a bounded offset d / k_position."""
        k = 2.0
        follower = PathFollower(Path([[1.0, 2.0, 0.3]]), FollowerConfig(k_position=k))
        trace = integrate(follower, (1.0, 2.0, 0.3), 20.0, disturbance=(0.1, 0.0))
        self.assertAlmostEqual(trace[-1][1] - 1.0, 0.1 / k, delta=1e-2 * 0.1 / k)
        self.assertLess(abs(trace[-1][2] - 2.0), 1e-6)

    def test_waits_for_start_time_and_follows_corners_in_order(self):
        path = Path([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]])
        follower = PathFollower(path, FollowerConfig(speed=0.5), start_time=2.0)
        trace = integrate(follower, (0.0, 0.0, 0.0), 20.0)
        before = [tr for tr in trace if tr[0] < 2.0]
        self.assertTrue(all(abs(x) < 1e-9 and abs(y) < 1e-9 for _, x, y, _, _ in before))
        # It rounds each corner within the lookahead, in order, never short-cutting the U.
        xy = np.array([[x, y] for _, x, y, _, _ in trace])
        self.assertLessEqual(np.max(path.distance(xy)), follower.config.lookahead)
        first_at = [int(np.argmin(np.hypot(*(xy - c).T))) for c in ([2, 0], [2, 2], [0, 2])]
        self.assertEqual(first_at, sorted(first_at))
        self.assertLess(np.hypot(*(xy[-1] - [0, 2])), 1e-3)


class TestFollowingSession(unittest.TestCase):
    PATH = Path([[0, 0, 0], [5, 0, 0]])

    def test_no_path_no_twist(self):
        session = FollowingSession(FollowerConfig())
        self.assertIsNone(session.update(1.0, (0, 0, 0)))

    def test_waypoints_start_at_the_later_of_start_time_and_first_pose(self):
        session = FollowingSession(FollowerConfig(), start_time=2.0)
        session.set_path(self.PATH)
        session.update(0.5, (0, 0, 0))
        self.assertEqual(session.follower.start_time, 2.0)
        late = FollowingSession(FollowerConfig(), start_time=2.0)
        late.set_path(self.PATH)
        late.update(7.0, (0, 0, 0))
        self.assertEqual(late.follower.start_time, 7.0)

    def test_a_new_path_restarts_at_its_arrival(self):
        session = FollowingSession(FollowerConfig())
        session.set_path(self.PATH)
        session.update(1.0, (0, 0, 0))
        session.set_path(Path([[0, 0, 0], [0, 5, 0]]), start_time=3.0)
        out = session.update(3.5, (0, 0, 0))
        self.assertEqual(session.follower.start_time, 3.0)
        self.assertIs(session.last, out)

    def test_bad_pose_is_counted_and_keeps_the_last_output(self):
        session = FollowingSession(FollowerConfig())
        session.set_path(self.PATH)
        good = session.update(0.0, (0, 0, 0))
        with self.assertRaises(PathError):
            session.update(0.02, (float('nan'), 0, 0))
        self.assertEqual(session.refused, 1)
        self.assertIs(session.last, good)


class TestDrivenPath(unittest.TestCase):
    def test_decimated_and_bounded(self):
        # issue 9: the driven path grew forever; now the newest max_poses, one per period
        driven = DrivenPath(period=0.5, max_poses=100)
        kept = [driven.add(0.02 * k, (0.01 * k, 0.0, 0.0)) for k in range(50000)]   # 1000 s
        self.assertEqual(sum(kept), 2000)
        self.assertEqual(len(driven.poses), 100)
        self.assertAlmostEqual(driven.poses[-1][0], 999.5)
        self.assertAlmostEqual(driven.poses[0][0], 950.0)

    def test_time_running_backwards_starts_afresh(self):
        driven = DrivenPath(period=0.5, max_poses=10)
        for t in (10.0, 10.5, 11.0):
            driven.add(t, (t, 0.0, 0.0))
        self.assertTrue(driven.add(0.0, (0.0, 0.0, 0.0)))
        self.assertEqual([p[0] for p in driven.poses], [0.0])

    def test_bad_bounds_refused(self):
        with self.assertRaises(PathError):
            DrivenPath(0.0, 10)
        with self.assertRaises(PathError):
            DrivenPath(0.5, 0)


class TestFollowerParams(unittest.TestCase):
    def read(self, values):
        return read_config(ParamReader(values))

    def assert_refused(self, values, *fragments):
        return refusals.assert_refused(self, lambda: self.read(values), *fragments)

    def test_shipped_file_and_defaults(self):
        with open(os.path.join(SOURCE_DIR, 'config', 'path_follower.yaml'),
                  encoding='utf-8') as f:
            values = yaml.safe_load(f)
        values['waypoints'] = [[0.0, 0.0, 90.0], [0.0, 2.0, 90.0]]
        config = self.read(values)
        self.assertEqual(config.follower, FollowerConfig())
        self.assertAlmostEqual(config.path.length, 2.0)
        self.assertAlmostEqual(config.path.waypoints[0, 2], math.pi / 2)
        defaults = self.read({'waypoints': [[0, 0, 0]]})
        self.assertEqual(defaults.pose_topic, DEFAULT_POSE_TOPIC)
        self.assertEqual(defaults.pose_topic, '/localization/odom')   # not the ground truth
        self.assertEqual(defaults.actual_path_max_poses, 600)

    def test_bad_values_are_named(self):
        self.assert_refused({}, '~waypoints', '~path_topic')
        self.assert_refused({'waypoints': [[0, 0, 0]], 'speeed': 0.3}, '~speeed')
        self.assert_refused({'waypoints': [[0, 0, 0]], 'speed': 'fast'}, '~speed', 'm/s')
        self.assert_refused({'waypoints': [[0, 0, 0]], 'speed': 0.0}, '~speed')
        self.assert_refused({'waypoints': [[0, 0]]}, '~waypoints[0]')
        self.assert_refused({'waypoints': [[0, 0, 'north']]}, '~waypoints[0][2]')
        self.assert_refused({'waypoints': [[0, 0, 0]], 'pose_type': 'pose'}, '~pose_type',
                            "'odometry'")
        self.assert_refused({'waypoints': [[0, 0, 0]], 'actual_path_max_poses': 0},
                            '~actual_path_max_poses')
        self.assert_refused({'waypoints': [[0, 0, 0]], 'pose_topic': ''}, '~pose_topic')

    def test_diagnostic_period_belongs_to_the_updater(self):
        self.read({'waypoints': [[0, 0, 0]], 'diagnostic_period': 2.0})


if __name__ == '__main__':
    unittest.main()
