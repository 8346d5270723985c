"""StampedHistory: nearest-stamp lookup within a gap, bounded by age and count, restart on a
time jump back."""
import unittest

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


if __name__ == '__main__':
    unittest.main()
