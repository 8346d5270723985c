"""Pose fusion: twist source selection (rectified, nominal only on static floor, scan velocity),
late scan poses, outlier gating."""
import math
import unittest

import numpy as np

from assembly_line_nav.common.line_world import LineGeometry
from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.localization.pose_fusion import (
    SOURCE_NOMINAL,
    SOURCE_RECTIFIED,
    SOURCE_SCAN_VELOCITY,
    PoseFusion,
    RectifiedPairing,
)
from assembly_line_nav.localization.wheel_odometry import TwistEstimate

GEO = load_urdf(default_urdf_path())
LINE = LineGeometry(center=np.array([0.0, 0.0]), length=40.0, width=1.5, yaw=0.0)
SMALL = np.diag([1e-4, 1e-4, 1e-4])


def twist_estimate(twist, rectified, std=0.005):
    return TwistEstimate(np.asarray(twist, dtype=float), np.eye(3) * std ** 2, 0.0, rectified)


class TestSources(unittest.TestCase):
    def make(self, pose):
        f = PoseFusion(GEO.steer_axes_xy, zones=(LINE,))
        f.add_scan_pose(0.0, pose, SMALL)
        return f

    def test_nominal_used_on_static_floor(self):
        f = self.make((0.0, 4.0, 0.0))
        for k in range(1, 51):
            f.add_odometry(0.02 * k, nominal=twist_estimate((0.3, 0.0, 0.0), False))
        pose, _, twist, _, source = f.estimate()
        self.assertEqual(source, SOURCE_NOMINAL)
        np.testing.assert_allclose(pose, [0.3, 4.0, 0.0], atol=1e-9)
        np.testing.assert_allclose(twist, [0.3, 0.0, 0.0], atol=1e-9)

    def test_nominal_refused_with_a_wheel_on_the_line(self):
        # carried by the line at 0.2 m/s with the wheels still: encoders say 0
        f = self.make((0.0, 0.9, 0.0))        # the right wheels stand on the belt
        self.assertFalse(f.wheels_on_static_floor())
        for k in range(1, 51):
            t = 0.02 * k
            f.add_scan_velocity(t, (0.2, 0.0, 0.0), np.eye(3) * 1e-4)
            f.add_odometry(t, nominal=twist_estimate((0.0, 0.0, 0.0), False))
        pose, _, twist, _, source = f.estimate()
        self.assertEqual(source, SOURCE_SCAN_VELOCITY)
        np.testing.assert_allclose(pose[:2], [0.2, 0.9], atol=1e-9)
        np.testing.assert_allclose(twist, [0.2, 0.0, 0.0], atol=1e-6)

    def test_rectified_preferred_and_stale_rectification_falls_through(self):
        f = self.make((0.0, 0.0, 0.0))
        f.add_odometry(0.02, rectified=twist_estimate((0.2, 0.0, 0.0), True),
                       nominal=twist_estimate((0.0, 0.0, 0.0), False))
        self.assertEqual(f.source, SOURCE_RECTIFIED)
        f.add_scan_velocity(0.04, (0.2, 0.0, 0.0), np.eye(3) * 1e-4)
        f.add_odometry(0.04, rectified=twist_estimate((0.0, 0.0, 0.0), False),
                       nominal=twist_estimate((0.0, 0.0, 0.0), False))
        self.assertEqual(f.source, SOURCE_SCAN_VELOCITY)

    def test_stale_odometry_is_not_used(self):
        f = self.make((0.0, 4.0, 0.0))
        f.add_odometry(0.02, nominal=twist_estimate((0.3, 0.0, 0.0), False))
        f.add_scan_velocity(1.0, (0.0, 0.0, 0.0), np.eye(3) * 1e-4)
        f.add_odometry(1.0)
        self.assertEqual(f.source, SOURCE_SCAN_VELOCITY)


class TestRectifiedPairing(unittest.TestCase):
    """Issue 9: whether an odometry tick is rectified is an explicit signal (a rectified twist
    with the tick's stamp), not a covariance threshold."""

    def carried(self):
        # the right wheels on the belt (nominal refused), carried at 0.2 m/s, wheels still
        f = PoseFusion(GEO.steer_axes_xy, zones=(LINE,))
        f.add_scan_pose(0.0, (0.0, 0.9, 0.0), SMALL)
        return f, RectifiedPairing()

    def test_unrectified_tick_not_trusted_whatever_its_covariance(self):
        f, pairing = self.carried()
        for k in range(1, 52):
            t = 0.02 * k
            f.add_scan_velocity(t, (0.2, 0.0, 0.0), np.eye(3) * 1e-4)
            # an unrectified tick (no surface velocity) with a tiny covariance: the old
            # node took cov[0, 0] <= 0.01 as "rectified" and integrated 0 m/s here
            for stamp, tick in pairing.add_tick(t, (0.0, 0.0, 0.0), np.eye(3) * 1e-8):
                self.assertFalse(tick.rectified)
                f.add_odometry(stamp, rectified=tick,
                               nominal=twist_estimate((0.0, 0.0, 0.0), False))
                self.assertNotEqual(f.source, SOURCE_RECTIFIED)
        np.testing.assert_allclose(f.estimate()[0][:2], [0.2, 0.9], atol=1e-9)

    def test_rectified_twist_first_then_tick(self):
        _, pairing = self.carried()
        self.assertEqual(pairing.add_rectified(0.02, (0.2, 0.0, 0.0), np.eye(3)), [])
        ready = pairing.add_tick(0.02, (0.0, 0.0, 0.0), np.eye(3) * 1e-8)
        self.assertEqual([(s, t.rectified) for s, t in ready], [(0.02, True)])
        np.testing.assert_allclose(ready[0][1].twist, [0.2, 0.0, 0.0])
        self.assertIsNone(pairing.waiting)

    def test_tick_first_waits_for_its_twist(self):
        _, pairing = self.carried()
        self.assertEqual(pairing.add_tick(0.02, (0.0, 0.0, 0.0), np.eye(3)), [])
        ready = pairing.add_rectified(0.02, (0.2, 0.0, 0.0), np.eye(3) * 4.0)   # large cov
        self.assertEqual([(s, t.rectified) for s, t in ready], [(0.02, True)])

    def test_next_tick_releases_an_unpaired_one_as_unrectified(self):
        _, pairing = self.carried()
        self.assertEqual(pairing.add_tick(0.02, (0.0, 0.0, 0.0), np.eye(3) * 1e-8), [])
        pairing.add_rectified(0.04, (0.2, 0.0, 0.0), np.eye(3))
        ready = pairing.add_tick(0.04, (0.0, 0.0, 0.0), np.eye(3))
        self.assertEqual([(s, t.rectified) for s, t in ready], [(0.02, False), (0.04, True)])
        # a rectified twist of another stamp never makes a tick rectified
        self.assertEqual(pairing.add_tick(0.06, (0.0, 0.0, 0.0), np.eye(3)), [])
        self.assertEqual(pairing.add_rectified(0.05, (0.2, 0.0, 0.0), np.eye(3)), [])

    def test_pairing_history_bounded(self):
        _, pairing = self.carried()
        for k in range(10000):
            pairing.add_rectified(0.001 * k, (0.0, 0.0, 0.0), np.eye(3))
        self.assertLessEqual(len(pairing.history), 200)


class TestMeasurements(unittest.TestCase):
    def test_late_scan_pose_corrects_the_present(self):
        f = PoseFusion(GEO.steer_axes_xy)
        f.add_scan_pose(0.0, (0.0, 3.0, 0.0), SMALL)
        est = twist_estimate((0.3, 0.0, 0.0), False)
        for k in range(1, 51):
            f.add_odometry(0.02 * k, nominal=est)
        # the odometry overshoots: at t = 0.9 s the scan matcher saw x = 0.25 (not 0.27)
        before = f.estimate()[0]
        f.add_scan_pose(0.9, (0.25, 3.0, 0.0), np.diag([1e-8, 1e-8, 1e-8]))
        after = f.estimate()[0]
        self.assertAlmostEqual(before[0], 0.3, places=9)
        self.assertAlmostEqual(after[0], 0.28, places=3)     # 0.25 + 0.1 s * 0.3 m/s

    def test_outlier_refused_then_accepted_when_persistent(self):
        f = PoseFusion(GEO.steer_axes_xy)
        f.add_scan_pose(0.0, (0.0, 3.0, 0.0), np.diag([1e-6, 1e-6, 1e-6]))
        far = (2.0, 3.0, 0.0)
        used = [f.add_scan_pose(0.01 * (k + 1), far, np.diag([1e-6, 1e-6, 1e-6]))
                for k in range(f.cfg.max_rejections)]
        self.assertFalse(any(used[:-1]))
        self.assertTrue(used[-1])
        self.assertAlmostEqual(f.estimate()[0][0], 2.0, places=6)

    def test_heading_wraps(self):
        f = PoseFusion(GEO.steer_axes_xy)
        f.add_scan_pose(0.0, (0.0, 3.0, math.pi - 0.01), SMALL)
        f.add_scan_pose(0.04, (0.0, 3.0, -math.pi + 0.01), SMALL)
        yaw = f.estimate()[0][2]
        self.assertGreater(abs(yaw), math.pi - 0.011)


if __name__ == '__main__':
    unittest.main()
