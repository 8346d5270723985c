"""The line map and the line's speed profile."""
import math
import os
import unittest

import numpy as np

from assembly_line_nav.common.line_world import (
    LineGeometry,
    SpeedProfile,
    World,
    WorldConfigError,
)

HALL = os.path.join(os.path.dirname(__file__), '..', '..', 'config', 'worlds',
                    'assembly_hall.yaml')


class TestLineGeometry(unittest.TestCase):
    def setUp(self):
        self.line = LineGeometry(center=np.array([1.0, 2.0]), length=10.0, width=1.5,
                                 yaw=math.radians(30))

    def test_contains_respects_rotation(self):
        d, n = self.line.direction, self.line.normal
        inside = self.line.center + 4.9 * d + 0.74 * n
        outside = self.line.center + 0.2 * d + 0.76 * n
        beyond = self.line.center + 5.1 * d
        np.testing.assert_array_equal(self.line.contains([inside, outside, beyond]),
                                      [True, False, False])
        self.assertTrue(self.line.contains([outside], margin=0.02)[0])

    def test_polygon_corners_are_on_the_edge(self):
        local = self.line.to_local(self.line.polygon())
        np.testing.assert_allclose(np.abs(local), [[5.0, 0.75]] * 4)

    def test_surface_velocity(self):
        v = self.line.surface_velocity([self.line.center, [50.0, 50.0]], 0.2)
        np.testing.assert_allclose(v, [0.2 * self.line.direction, [0, 0]])


class TestSpeedProfile(unittest.TestCase):
    def test_on_off_with_ramps(self):
        p = SpeedProfile(on_speed=0.2, ramp_time=1.0, schedule=((2.0, True), (10.0, False)))
        self.assertEqual(p.speed(1.0), 0.0)
        self.assertAlmostEqual(p.speed(2.5), 0.1)
        self.assertAlmostEqual(p.speed(5.0), 0.2)
        self.assertAlmostEqual(p.speed(10.25), 0.15)
        self.assertEqual(p.speed(12.0), 0.0)
        self.assertTrue(p.is_on(5.0))
        self.assertFalse(p.is_on(11.0))

    def test_variation_stays_within_ten_percent(self):
        p = SpeedProfile(on_speed=0.2, ramp_time=0.0, variation=0.1, variation_period=5.0)
        s = np.array([p.speed(t) for t in np.linspace(0, 20, 2001)])
        self.assertLessEqual(s.max(), 0.22 + 1e-12)
        self.assertGreaterEqual(s.min(), 0.18 - 1e-12)
        self.assertGreater(s.max() - s.min(), 0.03)

    def test_bad_profiles_fail_with_a_reason(self):
        with self.assertRaisesRegex(WorldConfigError, 'variation'):
            SpeedProfile(on_speed=0.2, variation=0.5)
        with self.assertRaisesRegex(WorldConfigError, 'on_speed'):
            SpeedProfile.from_dict({'ramp_time': 1.0})
        with self.assertRaisesRegex(WorldConfigError, 'on or off'):
            SpeedProfile.from_dict({'on_speed': 0.1, 'schedule': [[0, 'maybe']]})


class TestWorld(unittest.TestCase):
    def test_hall_loads(self):
        w = World.load(HALL)
        self.assertEqual(w.frame_id, 'map')
        self.assertGreater(len(w.walls), 0)
        self.assertAlmostEqual(w.line.width, 1.5)

    def test_bad_world(self):
        with self.assertRaisesRegex(WorldConfigError, 'line'):
            World.from_dict({'walls': []})
        with self.assertRaisesRegex(WorldConfigError, 'car'):
            World.from_dict({'line': {'center': [0, 0], 'length': 5, 'width': 1},
                             'cars': [[1, 2]]})


if __name__ == '__main__':
    unittest.main()
