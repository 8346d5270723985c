"""The driver cores of px4flow_node and ground_truth_encoder: samples, stamps, status."""

import unittest

from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.sensing import mavlink_flow as mav
from assembly_line_nav.sensing.encoder_driver import EncoderDriver
from assembly_line_nav.sensing.encoder_protocol import (
    SurfaceSpeedEstimator,
    format_boot_line,
    format_sample_line,
)
from assembly_line_nav.sensing.optical_flow_velocity import FlowVelocityConfig
from assembly_line_nav.sensing.px4flow_driver import ERROR, OK, WARN, Px4FlowDriver
from assembly_line_nav.sensing.serial_link import LinkStats

H = float(load_urdf(default_urdf_path()).frame("optic_fl").xyz[2])
UP = LinkStats(connected=True)


def flow_frame(i, seq=None, quality=255):
    msg = mav.OpticalFlow(time_usec=1_000_000 + 10_000 * i, flow_comp_m_x=0.0,
                          flow_comp_m_y=0.0, ground_distance=0.0, flow_x=30, flow_y=-10,
                          sensor_id=77, quality=quality)
    return mav.pack_optical_flow(msg, i if seq is None else seq)


class Px4FlowDriverTest(unittest.TestCase):
    def setUp(self):
        self.driver = Px4FlowDriver(FlowVelocityConfig(mount_height_m=H))

    def stream(self, n, t0=1.0, first=0, **kw):
        out = []
        for i in range(first, first + n):
            out += self.driver.feed(flow_frame(i, **kw), t0 + 0.01 * i, wall=t0 + 0.01 * i)
        return out

    def test_samples_carry_the_completing_read_time(self):
        samples = self.stream(5)
        self.assertEqual([s.rx_time for s in samples], [1.0 + 0.01 * i for i in range(5)])
        self.assertEqual([s.publish_twist for s in samples], [False] + [True] * 4)
        self.assertTrue(all(s.publish_raw for s in samples))
        self.assertEqual(self.driver.counts["published"], 4)
        self.assertEqual(self.driver.counts["no_period"], 1)

    def test_sim_time_not_started_publishes_nothing(self):
        samples = self.stream(3, t0=0.0)
        self.assertFalse(samples[0].publish_raw)   # rx_time 0.0
        self.assertEqual(self.driver.counts["unstamped"], 1)

    def test_rad_raw_fields_use_the_converter_axis_swap(self):
        rad = mav.OpticalFlowRad(0, 10_000, 0.002, -0.001, 0.0, 0.0, 0.0, 0, -1.0, 2500, 77, 255)
        sample = self.driver.feed(mav.pack_optical_flow_rad(rad, 0), 1.0, 1.0)[0]
        f = self.driver.flow.focal_length_px
        self.assertEqual((sample.flow_x, sample.flow_y), (round(10 * f * 0.001),
                                                          round(10 * f * 0.002)))
        self.assertGreater(sample.velocity.vx, 0)   # -integrated_y along optic +x

    def test_streaming_is_ok_and_link_down_is_an_error(self):
        self.stream(10)
        self.driver.status(1.0, 1.1, UP)
        self.stream(10, first=10)
        level, message, values = self.driver.status(1.2, 1.2, UP)
        self.assertEqual((level, message), (OK, "streaming"))
        self.assertIn(("sequence repeats", 0), values)
        self.assertEqual(self.driver.status(1.3, 1.3, LinkStats(last_error="read: gone"))[:2],
                         (ERROR, "link down: read: gone"))

    def test_a_stuck_sequence_number_is_a_warning_not_ok(self):
        self.stream(10, seq=4)
        self.driver.status(1.0, 1.1, UP)
        samples = self.stream(10, first=10, seq=4)
        self.assertTrue(all(s.publish_twist for s in samples))   # twists from time_usec
        level, message, _ = self.driver.status(1.2, 1.2, UP)
        self.assertEqual(level, WARN)
        self.assertIn("sequence number not advancing", message)

    def test_frames_without_any_velocity_are_an_error(self):
        driver = Px4FlowDriver(FlowVelocityConfig(mount_height_m=H, max_period_s=0.005))
        for i in range(5):
            driver.feed(flow_frame(i), 1.0 + 0.01 * i, 1.0 + 0.01 * i)
        driver.status(1.0, 1.05, UP)
        for i in range(5, 10):
            driver.feed(flow_frame(i), 1.0 + 0.01 * i, 1.0 + 0.01 * i)
        level, message, _ = driver.status(1.1, 1.1, UP)
        self.assertEqual(level, ERROR)
        self.assertIn("bad period 5", message)

    def test_low_quality_and_stale(self):
        self.stream(3, quality=0)
        self.assertEqual(self.driver.status(1.0, 1.04, UP)[0], WARN)
        self.assertEqual(self.driver.status(2.0, 5.0, UP)[:2],
                         (WARN, "connected, no flow frames"))


class EncoderDriverTest(unittest.TestCase):
    def setUp(self):
        self.driver = EncoderDriver(SurfaceSpeedEstimator(2000, 0.025, window_s=0.1))

    def feed_run(self, n, ticks_per_line=10, t0=10.0):
        out = []
        for i in range(n):
            line = format_sample_line(i, 20_000 * i, ticks_per_line * i)
            out += self.driver.feed(line, t0 + 0.02 * i, t0 + 0.02 * i)
        return out

    def test_speed_stamped_at_the_window_centre(self):
        out = self.feed_run(20)
        self.assertEqual(len(out), 19)
        last = out[-1]
        self.assertAlmostEqual(last.stamp_s, 10.0 + 0.02 * 19 - 0.05)
        metres_per_tick = 2 * 3.141592653589793 * 0.025 / 2000
        self.assertAlmostEqual(last.speed_mps, 10 * metres_per_tick / 0.02)

    def test_receive_time_stamp_and_unstamped(self):
        driver = EncoderDriver(SurfaceSpeedEstimator(2000, 0.025), stamp_at_centre=False)
        driver.feed(format_sample_line(0, 0, 0), 0.0, 0.0)
        self.assertEqual(driver.feed(format_sample_line(1, 20_000, 5), 0.0, 0.0), [])
        self.assertEqual(driver.unstamped, 1)
        out = driver.feed(format_sample_line(2, 40_000, 10), 3.0, 3.0)
        self.assertEqual(out[0].stamp_s, 3.0)

    def test_boot_restarts_the_estimate_and_is_reported(self):
        self.feed_run(5)
        self.assertEqual(self.driver.feed(format_boot_line(), 11.0, 11.0), [])
        self.assertEqual(self.driver.boot_versions, [1])
        self.assertEqual(self.driver.feed(format_sample_line(0, 0, 0), 11.1, 11.1), [])

    def test_status(self):
        self.feed_run(5)
        self.assertEqual(self.driver.status(10.1, 10.1, UP)[:2], (OK, "streaming"))
        self.assertEqual(self.driver.status(11.0, 12.0, UP)[0], WARN)
        self.assertEqual(self.driver.status(11.0, 12.0, LinkStats())[0], ERROR)


if __name__ == "__main__":
    unittest.main()
