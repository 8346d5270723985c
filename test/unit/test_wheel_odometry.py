"""Wheel odometry: least-squares twist from the four modules and eq. 3 on a moving line."""
import math
import unittest

import numpy as np

from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.control.swerve_kinematics import contact_velocities
from assembly_line_nav.localization.wheel_odometry import SurfaceAtWheels, WheelOdometry

GEO = load_urdf(default_urdf_path())


def joints_for(v_rel):
    """Steering angles and drive rates that make each wheel move at v_rel (N, 2) over its floor."""
    speed = np.hypot(v_rel[:, 0], v_rel[:, 1])
    return np.arctan2(v_rel[:, 1], v_rel[:, 0]), speed / GEO.wheel_radius


class TestTwist(unittest.TestCase):
    def setUp(self):
        self.odo = WheelOdometry(GEO.steer_axes_xy, GEO.wheel_radius)

    def test_least_squares_recovers_rigid_twist(self):
        for twist in [(0.3, 0.0, 0.0), (0.1, -0.2, 0.4), (0.0, 0.0, -0.8)]:
            steer, rates = joints_for(contact_velocities(GEO.steer_axes_xy, twist))
            est = self.odo.twist(steer, rates)
            np.testing.assert_allclose(est.twist, twist, atol=1e-9)
            self.assertLess(est.residual_rms, 1e-9)

    def test_flipped_wheel_gives_the_same_twist(self):
        twist = (0.2, 0.1, 0.3)
        steer, rates = joints_for(contact_velocities(GEO.steer_axes_xy, twist))
        steer[1] += math.pi
        rates[1] = -rates[1]
        np.testing.assert_allclose(self.odo.twist(steer, rates).twist, twist, atol=1e-9)

    def test_slipping_wheel_inflates_covariance(self):
        twist = (0.3, 0.0, 0.0)
        steer, rates = joints_for(contact_velocities(GEO.steer_axes_xy, twist))
        clean = self.odo.twist(steer, rates)
        rates[0] *= 1.5
        slip = self.odo.twist(steer, rates)
        self.assertGreater(slip.residual_rms, 0.01)
        self.assertGreater(slip.covariance[0, 0], 10 * clean.covariance[0, 0])


class TestEquation3(unittest.TestCase):
    def setUp(self):
        self.odo = WheelOdometry(GEO.steer_axes_xy, GEO.wheel_radius)
        self.n = GEO.num_wheels

    def surface(self, v_xy, on_line, stale=None):
        v = np.asarray(v_xy, dtype=float)
        return SurfaceAtWheels(velocity=v, variance=np.full(self.n, 1e-6),
                               on_line=np.asarray(on_line, dtype=bool),
                               stale=np.zeros(self.n, bool) if stale is None else np.asarray(stale))

    def test_carried_with_wheels_still_moves_with_the_line(self):
        belt = np.array([0.0, 0.2])          # line velocity in base_footprint
        surf = self.surface(np.tile(belt, (self.n, 1)), np.ones(self.n, bool))
        steer, rates = np.zeros(self.n), np.zeros(self.n)
        nominal, rect = (WheelOdometry(GEO.steer_axes_xy, GEO.wheel_radius) for _ in range(2))
        for k in range(251):                 # 10 s at 25 Hz
            t = 0.04 * k
            nominal.integrate(nominal.twist(steer, rates), t)
            est = rect.twist(steer, rates, surf)
            self.assertTrue(est.rectified)
            rect.integrate(est, t)
        np.testing.assert_allclose(rect.pose, [0.0, 2.0, 0.0], atol=1e-9)
        np.testing.assert_allclose(nominal.pose, [0.0, 0.0, 0.0], atol=1e-12)

    def test_rectified_is_encoder_plus_surface(self):
        twist = (0.25, -0.05, 0.2)
        belt = np.array([0.15, 0.0])
        on = np.array([True, True, False, False])
        v_abs = contact_velocities(GEO.steer_axes_xy, twist)
        v_rel = v_abs - np.where(on[:, None], belt, 0.0)     # encoders see the relative motion
        steer, rates = joints_for(v_rel)
        surf = self.surface(np.where(on[:, None], belt, 0.0), on)
        v, _ = self.odo.wheel_velocities(steer, rates, surf)
        np.testing.assert_allclose(v, v_abs, atol=1e-12)
        np.testing.assert_allclose(self.odo.twist(steer, rates, surf).twist, twist, atol=1e-9)
        self.assertGreater(np.abs(self.odo.twist(steer, rates).twist - twist).max(), 0.05)

    def test_stale_wheel_on_line_barely_counts(self):
        twist = (0.2, 0.0, 0.0)
        belt = np.array([0.0, 0.2])
        on = np.array([True, False, False, False])
        v_rel = contact_velocities(GEO.steer_axes_xy, twist) - np.where(on[:, None], belt, 0.0)
        steer, rates = joints_for(v_rel)
        stale = np.array([True, False, False, False])
        est = self.odo.twist(steer, rates, self.surface(np.zeros((self.n, 2)), on, stale))
        self.assertFalse(est.rectified)
        np.testing.assert_allclose(est.twist, twist, atol=0.01)

    def test_nan_surface_is_not_used(self):
        surf = self.surface(np.full((self.n, 2), np.nan), np.ones(self.n, bool))
        est = self.odo.twist(np.zeros(self.n), np.ones(self.n), surf)
        self.assertTrue(np.all(np.isfinite(est.twist)))
        self.assertTrue(np.all(np.isfinite(est.covariance)))


class TestIntegration(unittest.TestCase):
    def test_midpoint_circle_closes(self):
        odo = WheelOdometry(GEO.steer_axes_xy, GEO.wheel_radius)
        twist = (0.3, 0.0, 0.3)
        steer, rates = joints_for(contact_velocities(GEO.steer_axes_xy, twist))
        est = odo.twist(steer, rates)
        steps = 1000
        period = 2 * math.pi / 0.3
        for k in range(steps + 1):
            odo.integrate(est, period * k / steps)
        self.assertLess(math.hypot(*odo.pose[:2]), 1e-3)
        self.assertAlmostEqual(odo.distance, 2 * math.pi, places=3)
        self.assertGreater(odo.covariance[0, 0], 0.0)


if __name__ == '__main__':
    unittest.main()
