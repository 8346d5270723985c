"""StampedHistory: nearest-stamp lookup within a gap, bounded by age and count, restart on a
time jump back; interpolated poses."""
import math
import unittest

import numpy as np

from assembly_line_nav.common.se2 import interpolate_pose, wrap_angle
from assembly_line_nav.localization.stamped_history import StampedHistory


class TestLookup(unittest.TestCase):
    def setUp(self):
        self.h = StampedHistory(max_age_s=2.0, max_items=100)
        for k in range(10):
            self.h.add(0.1 * k, k)

    def test_nearest_within_gap(self):
        self.assertEqual(self.h.nearest(0.31, 0.05), 3)
        self.assertEqual(self.h.nearest(0.36, 0.05), 4)
        self.assertEqual(self.h.nearest(-0.02, 0.05), 0)
        self.assertEqual(self.h.nearest(0.93, 0.05), 9)

    def test_nothing_within_gap(self):
        self.assertIsNone(self.h.nearest(1.2, 0.25))
        self.assertIsNone(self.h.nearest(-0.5, 0.25))
        self.assertIsNone(StampedHistory(1.0, 10).nearest(0.0, 1.0))

    def test_exact_stamp(self):
        self.assertEqual(self.h.nearest(0.5, 1e-6), 5)
        self.assertIsNone(self.h.nearest(0.5 + 1e-3, 1e-6))


class TestBounds(unittest.TestCase):
    def test_old_items_dropped(self):
        h = StampedHistory(max_age_s=2.0, max_items=1000)
        for k in range(500):
            h.add(0.01 * k, k)
        self.assertEqual(h.newest_stamp, 4.99)
        self.assertLessEqual(len(h), 201)
        self.assertIsNone(h.nearest(2.5, 0.25))

    def test_count_bounded_whatever_the_rate(self):
        h = StampedHistory(max_age_s=2.0, max_items=50)
        for k in range(10000):
            h.add(1e-5 * k, k)                    # 100 kHz: 2 s would be 200000 items
        self.assertEqual(len(h), 50)
        self.assertEqual(h.nearest(0.09999, 1e-9), 9999)

    def test_time_jump_back_restarts(self):
        h = StampedHistory(max_age_s=2.0, max_items=10)
        h.add(5.0, 'old')
        h.add(1.0, 'new')
        self.assertEqual((len(h), h.restarts), (1, 1))
        self.assertIsNone(h.nearest(5.0, 0.25))

    def test_refusals(self):
        for age, n in ((0.0, 10), (float('nan'), 10), (float('inf'), 10), (1.0, 0),
                       (1.0, True), (1.0, 2.5)):
            with self.assertRaises(ValueError):
                StampedHistory(age, n)
        with self.assertRaises(ValueError):
            StampedHistory(1.0, 10).add(float('nan'), 0)


class TestInterpolated(unittest.TestCase):
    """The scan matcher's odom -> base lookups from an Odometry topic: as tf, interpolated
    between messages, never extrapolated."""

    def history(self):
        h = StampedHistory(max_age_s=10.0, max_items=100)
        h.add(1.0, np.array([0.0, 0.0, 3.0]))
        h.add(2.0, np.array([1.0, -2.0, -3.0]))     # yaw across +-pi: 0.283 rad the short way
        return h

    def test_between_two_messages(self):
        p = self.history().interpolated(1.25, interpolate_pose)
        np.testing.assert_allclose(p[:2], [0.25, -0.5])
        short = 2 * math.pi - 6.0
        self.assertAlmostEqual(p[2], wrap_angle(3.0 + 0.25 * short), places=12)

    def test_at_a_message_and_outside(self):
        h = self.history()
        np.testing.assert_allclose(h.interpolated(2.0, interpolate_pose), [1.0, -2.0, -3.0])
        self.assertIsNone(h.interpolated(0.999, interpolate_pose))
        self.assertIsNone(h.interpolated(2.001, interpolate_pose))      # no extrapolation
        np.testing.assert_allclose(h.newest(), [1.0, -2.0, -3.0])
        self.assertIsNone(StampedHistory(1.0, 5).newest())
        self.assertIsNone(StampedHistory(1.0, 5).interpolated(1.0, interpolate_pose))


if __name__ == '__main__':
    unittest.main()
