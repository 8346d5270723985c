"""Kinematics of the steered base: eq. 1, least-squares inverse, steering choice, wrapping."""
import math
import unittest

import numpy as np

from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.control.swerve_kinematics import (
    body_twist_from_wheel_velocities,
    choose_steering,
    contact_velocities,
    wheel_velocities_from_joints,
    wrap_angle,
)

GEOMETRY = load_urdf(default_urdf_path())
AXES = GEOMETRY.steer_axes_xy


class TestContactVelocities(unittest.TestCase):
    def test_pure_translation_is_the_same_at_every_wheel(self):
        v = contact_velocities(AXES, (0.3, -0.2, 0.0))
        np.testing.assert_allclose(v, np.tile([0.3, -0.2], (4, 1)))

    def test_rotation_is_perpendicular_to_the_lever_arm(self):
        v = contact_velocities(AXES, (0.0, 0.0, 0.5))
        np.testing.assert_allclose(np.sum(v * AXES, axis=1), 0.0, atol=1e-12)
        np.testing.assert_allclose(np.hypot(*v.T), 0.5 * np.hypot(*AXES.T))

    def test_paper_eq1_components(self):
        vx, vy, wz = 0.1, 0.2, 0.3
        v = contact_velocities(AXES, (vx, vy, wz))
        np.testing.assert_allclose(v[:, 0], vx - wz * AXES[:, 1])
        np.testing.assert_allclose(v[:, 1], vy + wz * AXES[:, 0])


class TestInverseThenForward(unittest.TestCase):
    def test_random_twists_round_trip_through_joints(self):
        rng = np.random.default_rng(7)
        for _ in range(200):
            twist = rng.uniform([-1, -1, -1.5], [1, 1, 1.5])
            v = contact_velocities(AXES, twist)
            prev = rng.uniform(-math.pi, math.pi, 4)
            psi, sign = choose_steering(v, prev, prev)
            rates = sign * np.hypot(*v.T) / GEOMETRY.wheel_radius
            back = wheel_velocities_from_joints(psi, rates, GEOMETRY.wheel_radius)
            est, rms = body_twist_from_wheel_velocities(AXES, back)
            np.testing.assert_allclose(est, twist, atol=1e-9)
            self.assertLess(rms, 1e-9)

    def test_weights_drop_a_slipping_wheel(self):
        twist = np.array([0.2, 0.1, 0.4])
        v = contact_velocities(AXES, twist)
        v[2] += [0.3, -0.5]   # wheel br slips
        est, rms = body_twist_from_wheel_velocities(AXES, v, weights=[1, 1, 0, 1])
        np.testing.assert_allclose(est, twist, atol=1e-9)
        est_all, rms_all = body_twist_from_wheel_velocities(AXES, v)
        self.assertGreater(np.abs(est_all - twist).max(), 0.05)
        self.assertGreater(rms_all, 0.05)


class TestSteeringChoice(unittest.TestCase):
    def test_keeps_psi_when_close(self):
        psi, sign = choose_steering(np.array([[1.0, 0.0]]), np.array([0.1]), np.array([0.0]))
        self.assertAlmostEqual(psi[0], 0.0)
        self.assertEqual(sign[0], 1.0)

    def test_flips_instead_of_turning_half_a_turn(self):
        # Wheel points at +x, command is -x: drive backwards, don't steer through pi.
        psi, sign = choose_steering(np.array([[-1.0, 0.0]]), np.array([0.0]), np.array([0.0]))
        self.assertAlmostEqual(abs(wrap_angle(psi[0])), 0.0, places=9)
        self.assertEqual(sign[0], -1.0)

    def test_previous_target_decides_near_ninety_degrees(self):
        # The wheel sits at 89.5 deg and the command points at 179 deg: the two candidates
        # (179 and -1 deg) are 89.5 and 90.5 deg away from it, nearly a tie.
        v = np.array([[math.cos(math.radians(179.0)), math.sin(math.radians(179.0))]])
        measured = np.radians([89.5])
        # Previous target next to the wheel: keep steering toward 179 deg, drive forwards.
        psi, sign = choose_steering(v, measured, np.radians([89.5]))
        self.assertAlmostEqual(math.degrees(psi[0]), 179.0, places=6)
        self.assertEqual(sign[0], 1.0)
        # Previous target at -30 deg: the flipped candidate wins, the wheel drives backwards.
        psi, sign = choose_steering(v, measured, np.radians([-30.0]))
        self.assertAlmostEqual(math.degrees(psi[0]), -1.0, places=6)
        self.assertEqual(sign[0], -1.0)

    def test_zero_velocity_gives_zero_angle(self):
        psi, _ = choose_steering(np.zeros((1, 2)), np.zeros(1), np.zeros(1))
        self.assertEqual(psi[0], 0.0)


class TestWrap(unittest.TestCase):
    def test_wrap_range_and_identity(self):
        a = np.linspace(-20, 20, 1001)
        w = wrap_angle(a)
        self.assertTrue(np.all(w >= -math.pi) and np.all(w < math.pi))
        np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)
        np.testing.assert_allclose(np.sin(w), np.sin(a), atol=1e-12)
        self.assertAlmostEqual(float(wrap_angle(3 * math.pi / 2)), -math.pi / 2)


if __name__ == '__main__':
    unittest.main()
