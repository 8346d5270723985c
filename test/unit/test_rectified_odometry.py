"""The odometry node's core: surface message nearest to each tick, unrectified ticks flagged
(not signalled through the covariance), both odometries integrated."""
import unittest

import numpy as np

from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.control.swerve_kinematics import contact_velocities
from assembly_line_nav.localization.rectified_odometry import OdometryConfig, RectifiedOdometry
from assembly_line_nav.localization.wheel_odometry import SurfaceAtWheels

GEO = load_urdf(default_urdf_path())
N = GEO.num_wheels


def joints_for(v_rel):
    speed = np.hypot(v_rel[:, 0], v_rel[:, 1])
    return np.arctan2(v_rel[:, 1], v_rel[:, 0]), speed / GEO.wheel_radius


def carried(speed):
    """Every wheel on a line moving at ``speed`` along x, the robot held still over it."""
    return SurfaceAtWheels(np.tile([speed, 0.0], (N, 1)), np.full(N, 1e-4),
                           np.ones(N, dtype=bool), np.zeros(N, dtype=bool))


class TestTicks(unittest.TestCase):
    def setUp(self):
        self.odo = RectifiedOdometry(GEO.steer_axes_xy, GEO.wheel_radius)
        # the wheels roll backwards over the belt at 0.2 m/s: the robot stands still
        self.steer, self.rates = joints_for(contact_velocities(GEO.steer_axes_xy,
                                                               (-0.2, 0.0, 0.0)))

    def test_rectified_with_a_surface_message_near_the_tick(self):
        self.odo.add_surface(1.00, carried(0.2))
        tick = self.odo.tick(1.05, self.steer, self.rates)      # joint states lag behind
        self.assertTrue(tick.rectified)
        np.testing.assert_allclose(tick.rectified_twist.twist, [0.0, 0.0, 0.0], atol=1e-9)
        np.testing.assert_allclose(tick.nominal_twist.twist, [-0.2, 0.0, 0.0], atol=1e-9)

    def test_unrectified_is_flagged_whatever_the_covariance(self):
        for std in (0.3, 1e-6):             # the old protocol decoded 0.3^2 > 0.01
            odo = RectifiedOdometry(GEO.steer_axes_xy, GEO.wheel_radius,
                                    OdometryConfig(unrectified_std_mps=std))
            odo.add_surface(1.0, carried(0.2))
            tick = odo.tick(1.3, self.steer, self.rates)        # 0.3 s > surface_timeout_s
            self.assertFalse(tick.rectified)
            self.assertFalse(tick.rectified_twist.rectified)
            np.testing.assert_allclose(tick.rectified_twist.twist, tick.nominal_twist.twist)
            self.assertGreaterEqual(tick.rectified_twist.covariance[0, 0],
                                    tick.nominal_twist.covariance[0, 0] + std ** 2 * 0.999)
        self.assertEqual(odo.unrectified_ticks, 1)

    def test_nearest_message_is_used(self):
        self.odo.add_surface(1.00, carried(0.0))
        self.odo.add_surface(1.02, carried(0.2))
        self.odo.add_surface(1.04, carried(0.4))
        tick = self.odo.tick(1.021, self.steer, self.rates)
        np.testing.assert_allclose(tick.rectified_twist.twist, [0.0, 0.0, 0.0], atol=1e-9)

    def test_poses_integrated(self):
        for k in range(51):
            t = 0.02 * k
            self.odo.add_surface(t, carried(0.2))
            self.odo.tick(t, self.steer, self.rates)
        np.testing.assert_allclose(self.odo.rectified.pose, [0.0, 0.0, 0.0], atol=1e-9)
        np.testing.assert_allclose(self.odo.nominal.pose, [-0.2, 0.0, 0.0], atol=1e-9)

    def test_surface_history_bounded(self):
        for k in range(5000):
            self.odo.add_surface(0.001 * k, carried(0.2))
        self.assertLessEqual(len(self.odo.surface), 400)

    def test_bad_config(self):
        for bad in (dict(surface_timeout_s=0.0), dict(unrectified_std_mps=float('nan')),
                    dict(encoder_velocity_std_mps=-1.0)):
            with self.assertRaises(ValueError):
                OdometryConfig(**bad)


if __name__ == '__main__':
    unittest.main()
