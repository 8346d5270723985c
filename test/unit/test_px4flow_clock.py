"""SensorClockFilter: the PX4Flow's 32-bit microsecond clock mapped onto the host's."""

import unittest

import numpy as np

from assembly_line_nav.sensing.sensor_clock import WRAP_US, SensorClockFilter


def stream(filt, sensor0_us, host0_s, n, period_s, delays, wrap=WRAP_US):
    """Feed ``n`` frames ``period_s`` apart; host time = sensor time + offset + delay, never
    before the previous frame's (a byte stream arrives in order: a frame behind a late one
    arrives with it)."""
    out = []
    rx = -1e9
    for k in range(n):
        sensor_us = sensor0_us + round(k * period_s * 1e6)
        rx = max(rx, host0_s + k * period_s + delays[k])
        restarted = filt.observe(sensor_us % wrap, rx)
        out.append((sensor_us, rx, restarted))
    return out


class SensorClockFilterTest(unittest.TestCase):
    def test_offset_is_the_least_delay_despite_jitter(self):
        rng = np.random.default_rng(1)
        delays = 0.002 + rng.exponential(0.004, 500)      # >= 2 ms, jittering
        filt = SensorClockFilter(window_s=10.0)
        frames = stream(filt, 5_000_000, 1000.0, 500, 0.01, delays)
        # host = sensor + (1000 - 5) + delay: the estimate is the least-delayed frame's
        self.assertEqual(filt.restarts, 0)
        least = min(rx - us * 1e-6 for us, rx, _ in frames)
        self.assertAlmostEqual(filt.offset_s, least, places=9)
        self.assertLess(filt.offset_s - 995.0, 0.0025)      # jitter of ~4 ms mean removed
        self.assertAlmostEqual(filt.host_time(7_500_000), 7.5 + least, places=9)

    def test_a_single_late_frame_does_not_move_the_offset(self):
        delays = np.full(100, 0.001)
        delays[50] = 0.3                                     # a read that waited
        filt = SensorClockFilter()
        stream(filt, 0, 10.0, 100, 0.01, delays)
        self.assertAlmostEqual(filt.offset_s, 10.001, places=9)
        self.assertEqual(filt.restarts, 0)

    def test_the_32_bit_wrap_is_unwrapped(self):
        filt = SensorClockFilter()
        start = WRAP_US - 500_000                            # wraps after 0.5 s
        frames = stream(filt, start, 50.0, 200, 0.01, np.full(200, 0.001))
        self.assertEqual(filt.wraps, 1)
        self.assertEqual(filt.restarts, 0)
        self.assertFalse(any(r for _, _, r in frames))
        last_us = frames[-1][0]
        self.assertEqual(filt.unwrap_us(last_us % WRAP_US), last_us)
        self.assertAlmostEqual(filt.host_time(last_us), frames[-1][1], places=6)

    def test_a_wrap_during_a_long_silence_is_still_a_wrap(self):
        filt = SensorClockFilter()
        filt.observe(WRAP_US - 1_000_000, 100.0)
        # 30 s later the raw time is small again: the host's elapsed time places it
        self.assertFalse(filt.observe(29_000_000, 130.0))
        self.assertEqual(filt.wraps, 1)
        self.assertEqual(filt.unwrap_us(29_000_000), WRAP_US + 29_000_000)

    def test_a_reboot_restarts_the_filter(self):
        filt = SensorClockFilter()
        stream(filt, 600_000_000, 20.0, 50, 0.01, np.full(50, 0.001))   # 10 min of uptime
        self.assertTrue(filt.observe(3_000_000, 21.0))                   # 3 s after a boot
        self.assertEqual(filt.restarts, 1)
        self.assertAlmostEqual(filt.offset_s, 18.0, places=6)            # the new boot's
        self.assertFalse(filt.observe(3_010_000, 21.01))

    def test_host_time_going_backwards_restarts(self):
        filt = SensorClockFilter()
        filt.observe(1_000_000, 5.0)
        self.assertTrue(filt.observe(1_010_000, 4.0))

    def test_a_host_clock_step_forward_is_followed_within_the_window(self):
        filt = SensorClockFilter(window_s=2.0)
        stream(filt, 0, 0.0, 100, 0.01, np.full(100, 0.001))
        # the host clock steps 0.5 s forward (within max_jump_s: the same boot)
        stream(filt, 1_000_000, 1.5, 400, 0.01, np.full(400, 0.001))
        self.assertAlmostEqual(filt.offset_s, 0.501, places=6)

    def test_bad_arguments(self):
        for kw in ({"window_s": 0.0}, {"max_jump_s": -1.0}, {"wrap_us": 0}):
            with self.assertRaises(ValueError):
                SensorClockFilter(**kw)
        self.assertIsNone(SensorClockFilter().host_time(0))


if __name__ == "__main__":
    unittest.main()
