"""Unit tests of the ground-truth encoder line protocol and the host speed computation."""

import math
import unittest

from assembly_line_nav.sensing.encoder_protocol import (
    EncoderBoot,
    EncoderLineParser,
    EncoderSample,
    SurfaceSpeedEstimator,
    format_boot_line,
    format_sample_line,
    line_crc,
)

TICKS_PER_REV = 2000
RADIUS = 0.025
M_PER_TICK = 2 * math.pi * RADIUS / TICKS_PER_REV


def samples_for(speed, n, rate_hz=50.0, t0_us=1_000_000, ticks0=0, seq0=0):
    """Lines of a device seeing a constant surface speed (floored counts, as the sketch)."""
    out = []
    for i in range(n):
        t = i / rate_hz
        out.append(EncoderSample((seq0 + i) % 65536, (t0_us + round(t * 1e6)) % 2**32,
                                 ticks0 + math.floor(speed * t / M_PER_TICK), None))
    return out


class LineParserTest(unittest.TestCase):
    def test_crc_is_ccitt_false(self):
        self.assertEqual(line_crc(b"123456789"), 0x29B1)

    def test_round_trip(self):
        line = format_sample_line(17, 3_400_123, -2051)
        self.assertTrue(line.startswith(b"$ENC,17,3400123,-2051*"))
        self.assertTrue(line.endswith(b"\r\n"))
        parser = EncoderLineParser()
        self.assertEqual(parser.feed(line, rx_time=4.0), [EncoderSample(17, 3_400_123, -2051, 4.0)])

    def test_values_wrap_to_wire_ranges(self):
        parser = EncoderLineParser()
        (s,) = parser.feed(format_sample_line(65537, 2**32 + 5, 2**31 + 1))
        self.assertEqual((s.seq, s.device_time_us, s.ticks), (1, 5, -(2**31) + 1))

    def test_split_lines_garbage_and_boot(self):
        data = (b"noise" + format_boot_line() + format_sample_line(0, 10, 1)
                + b"\x00\xff" + format_sample_line(1, 20, 2))
        parser = EncoderLineParser()
        items = []
        for i in range(0, len(data), 7):
            items += parser.feed(data[i:i + 7])
        self.assertIsInstance(items[0], EncoderBoot)
        self.assertEqual([s.ticks for s in items[1:]], [1, 2])
        self.assertEqual(parser.stats.garbage_bytes, 7)
        self.assertEqual(parser.stats.boots, 1)

    def test_bad_checksum_is_counted_and_dropped(self):
        line = bytearray(format_sample_line(5, 100, 42))
        line[10] ^= 0x01  # a digit of the time changes
        parser = EncoderLineParser()
        items = parser.feed(bytes(line) + format_sample_line(6, 200, 43))
        self.assertEqual([s.seq for s in items], [6])
        self.assertEqual(parser.stats.checksum_errors, 1)

    def test_cut_off_line_followed_by_a_good_one(self):
        parser = EncoderLineParser()
        items = parser.feed(format_sample_line(1, 1, 1)[:9] + format_sample_line(2, 2, 2))
        self.assertEqual([s.seq for s in items], [2])
        self.assertEqual(parser.stats.malformed_lines, 1)

    def test_malformed_and_overlong(self):
        body = b"ENC,1,2"
        short = b"$" + body + f"*{line_crc(body):04X}\r\n".encode()
        parser = EncoderLineParser()
        self.assertEqual(parser.feed(short + b"$ENC,no star\r\n"), [])
        self.assertEqual(parser.stats.malformed_lines, 2)
        parser.feed(b"$" + b"9" * 200)
        self.assertEqual(parser.stats.overlong_lines, 1)
        self.assertEqual(len(parser.feed(format_sample_line(3, 3, 3))), 1)

    def test_sequence_gaps_with_wrap(self):
        parser = EncoderLineParser()
        for seq in (65534, 65535, 0, 3):
            parser.feed(format_sample_line(seq, seq, 0))
        self.assertEqual(parser.stats.seq_gaps, 2)

    def test_duplicated_line_is_a_repeat_not_65535_lost(self):
        # found by the fault suite (test/fault): a duplicate counted (seq - seq - 1) % 65536
        parser = EncoderLineParser()
        for seq in (7, 8, 8, 9):
            parser.feed(format_sample_line(seq, 1000 * seq, 0))
        self.assertEqual(parser.stats.lines_ok, 4)
        self.assertEqual(parser.stats.seq_gaps, 0)
        self.assertEqual(parser.stats.seq_repeats, 1)


class SpeedTest(unittest.TestCase):
    def make(self, **kw):
        return SurfaceSpeedEstimator(TICKS_PER_REV, RADIUS, **kw)

    def run_speeds(self, est, samples):
        return [r for r in (est.add(s) for s in samples) if r is not None]

    def test_constant_speed_within_one_tick(self):
        est = self.make(window_s=0.1)
        speeds = self.run_speeds(est, samples_for(0.2, 100))
        for r in speeds[10:]:
            self.assertAlmostEqual(r.window_s, 0.1, places=6)
            self.assertLessEqual(abs(r.speed_mps - 0.2), r.resolution_mps + 1e-12)
        self.assertAlmostEqual(speeds[-1].resolution_mps, M_PER_TICK / 0.1)

    def test_first_sample_gives_nothing(self):
        self.assertIsNone(self.make().add(samples_for(0.2, 1)[0]))

    def test_tick_counter_wrap(self):
        est = self.make()
        speeds = self.run_speeds(est, samples_for(-0.2, 50, ticks0=-(2**31) + 30))
        # counts wrap from -2^31 to +2^31-1 when going backwards
        wrapped = [((s.ticks + 2**31) % 2**32) - 2**31 for s in samples_for(
            -0.2, 50, ticks0=-(2**31) + 30)]
        self.assertTrue(any(k > 0 for k in wrapped))
        est2 = self.make()
        speeds2 = self.run_speeds(est2, [EncoderSample(s.seq, s.device_time_us, k, None)
                                         for s, k in zip(samples_for(-0.2, 50, ticks0=-(2**31)
                                                                     + 30), wrapped)])
        self.assertAlmostEqual(speeds[-1].speed_mps, speeds2[-1].speed_mps)
        self.assertAlmostEqual(speeds2[-1].speed_mps, -0.2, delta=speeds2[-1].resolution_mps)
        self.assertEqual(est2.resets, 0)

    def test_device_time_wrap(self):
        est = self.make()
        speeds = self.run_speeds(est, samples_for(0.1, 50, t0_us=2**32 - 300_000))
        self.assertEqual(est.resets, 0)
        self.assertAlmostEqual(speeds[-1].speed_mps, 0.1, delta=speeds[-1].resolution_mps)

    def test_device_reset_restarts_the_estimate(self):
        est = self.make()
        self.run_speeds(est, samples_for(0.2, 20, t0_us=50_000_000, ticks0=123_456))
        after = samples_for(0.2, 20, t0_us=0, ticks0=0)  # Arduino rebooted: time and count 0
        speeds = self.run_speeds(est, after)
        self.assertEqual(est.resets, 1)
        self.assertEqual(len(speeds), 19)
        self.assertTrue(all(abs(r.speed_mps - 0.2) <= r.resolution_mps + 1e-12 for r in speeds))

    def test_lost_lines_cost_no_distance(self):
        est = self.make(window_s=0.05)
        kept = [s for i, s in enumerate(samples_for(0.2, 60)) if i % 3 != 1]
        speeds = self.run_speeds(est, kept)
        self.assertTrue(all(abs(r.speed_mps - 0.2) <= r.resolution_mps + 1e-12 for r in speeds))

    def test_direction_and_stop(self):
        est = self.make(direction=-1)
        speeds = self.run_speeds(est, samples_for(0.2, 20) + samples_for(
            0.0, 20, t0_us=1_000_000 + 400_000, ticks0=math.floor(0.2 * 0.38 / M_PER_TICK),
            seq0=20))
        self.assertLess(speeds[5].speed_mps, -0.19)
        self.assertEqual(speeds[-1].speed_mps, 0.0)

    def test_bad_parameters(self):
        for kw in ({"ticks_per_rev": 0, "wheel_radius_m": RADIUS},
                   {"ticks_per_rev": 2000, "wheel_radius_m": -1.0},
                   {"ticks_per_rev": 2000, "wheel_radius_m": RADIUS, "window_s": 0.0},
                   {"ticks_per_rev": 2000, "wheel_radius_m": RADIUS, "direction": 0}):
            with self.assertRaises(ValueError):
                SurfaceSpeedEstimator(**kw)
