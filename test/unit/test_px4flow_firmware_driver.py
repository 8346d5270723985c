"""Px4FlowDriver against the firmware model (no pty): configuring the board by PARAM_SET, one
message per cycle, stamps at the middle of the integration, the image stream, a reboot."""

import unittest

import numpy as np

from assembly_line_nav.sensing import mavlink_flow as mav
from assembly_line_nav.sensing.optical_flow_velocity import FlowVelocityConfig
from assembly_line_nav.sensing.px4flow_driver import OK, WARN, Px4FlowDriver
from assembly_line_nav.sim.px4flow_firmware import Px4FlowFirmware

HEIGHT_M = 0.2
F_PX = 16.0 / 0.024
WANTED = {"BFLOW_RATE": 110.0, "USB_SEND_VIDEO": 0.0, "BFLOW_GYRO_COM": 0.0}


class Link:
    connected = True
    opens = 1
    disconnects = open_failures = silence_reopens = 0
    last_error = ""


class Bench:
    """A board and a driver joined by a perfect link with a fixed transport delay."""

    def __init__(self, wanted=WANTED, delay_s=0.002, messages="both", seed=0, **driver_kw):
        self.delay_s = delay_s
        self.driver = Px4FlowDriver(FlowVelocityConfig(mount_height_m=HEIGHT_M), True, 0.5,
                                    firmware_params=wanted, **driver_kw)
        self.t = 100.0                      # the host's clock: not the sensor's
        self.boot(messages, seed)

    def boot(self, messages="both", seed=0, boot_time_us=7_000_000):
        self.fw = Px4FlowFirmware(np.random.default_rng(seed), F_PX, HEIGHT_M, 0.0,
                                  boot_time_us, messages=messages)
        self.fw.start(self.t)

    def run(self, seconds, velocity=(0.2, 0.0), dt=0.005):
        samples = []
        for _ in range(int(round(seconds / dt))):
            self.t += dt
            data = b"".join(self.fw.frames_until(self.t, velocity, 0.0, 1.0))
            samples += self.driver.feed(data, self.t + self.delay_s, self.t)
            for frame in self.driver.outgoing(self.t):
                self.fw.host_bytes(frame)
        return samples

    def status(self):
        level, message, values = self.driver.status(self.t, self.t, Link)
        return level, message, dict(values)


class ConfigureTest(unittest.TestCase):
    def test_a_default_booted_board_is_configured_and_confirmed(self):
        bench = Bench()
        bench.run(0.3)
        level, message, values = bench.status()
        self.assertEqual(level, WARN)
        self.assertIn("firmware parameters not confirmed", message)
        bench.run(1.5)
        level, message, values = bench.status()
        self.assertEqual(values["firmware params"], "confirmed", values)
        self.assertEqual(bench.fw.param("BFLOW_RATE"), 110.0)
        self.assertEqual(bench.fw.param("USB_SEND_VIDEO"), 0.0)
        self.assertIn("reads 110", values["param BFLOW_RATE"])
        self.assertEqual(values["configured rate (Hz)"], "110")
        bench.run(1.0)
        level, message, values = bench.status()
        self.assertEqual((level, message), (OK, "streaming"))
        self.assertAlmostEqual(float(values["flow rate (Hz)"]), 100.0, delta=1.5)

    def test_a_reboot_behind_an_open_link_is_seen_and_the_values_set_again(self):
        bench = Bench()
        bench.run(2.0)
        self.assertTrue(bench.driver.params.confirmed)
        bench.boot(boot_time_us=3_000_000)          # power cycle, port still open (UART)
        bench.run(0.3)
        self.assertEqual(bench.driver.counts["sensor_reboots"], 1)
        self.assertFalse(bench.driver.params.confirmed)
        bench.run(1.5)
        self.assertTrue(bench.driver.params.confirmed)
        self.assertEqual(bench.fw.param("BFLOW_RATE"), 110.0)

    def test_reset_is_a_reconnect(self):
        bench = Bench()
        bench.run(2.0)
        applies = bench.driver.params.applies
        bench.driver.reset()
        bench.boot()
        bench.run(2.0)
        self.assertEqual(bench.driver.params.applies, applies + 1)
        self.assertTrue(bench.driver.params.confirmed)

    def test_no_wanted_values_leaves_the_board_as_it_booted(self):
        bench = Bench(wanted={})
        bench.run(2.0)
        self.assertEqual(bench.fw.param("BFLOW_RATE"), 10.0)
        self.assertEqual(bench.status()[2]["firmware params"], "none wanted")


class OneMessagePerCycleTest(unittest.TestCase):
    def test_rad_is_used_and_the_optical_flow_of_its_cycle_dropped(self):
        bench = Bench(wanted={})
        samples = bench.run(3.0)
        used = [s for s in samples if s.publish_twist]
        self.assertAlmostEqual(len(samples), 3.0 * 400 / 41, delta=2)   # one per cycle
        # the first OPTICAL_FLOW arrives before any OPTICAL_FLOW_RAD (used, without a period)
        self.assertGreaterEqual(bench.driver.counts["duplicates"], len(samples) - 2)
        self.assertEqual(bench.driver.used_message, "OPTICAL_FLOW_RAD")
        v = np.array([(s.velocity.vx, s.velocity.vy) for s in used])
        np.testing.assert_allclose(v, np.tile([0.2, 0.0], (len(v), 1)), atol=1e-4)

    def test_a_sensor_sending_only_optical_flow_still_works(self):
        bench = Bench(wanted={}, messages="optical_flow")
        samples = bench.run(3.0)
        used = [s for s in samples if s.publish_twist]
        self.assertGreater(len(used), 25)
        self.assertEqual(bench.driver.counts["duplicates"], 0)
        self.assertEqual(bench.driver.used_message, "OPTICAL_FLOW")
        v = np.array([s.velocity.vx for s in used])
        np.testing.assert_allclose(v, 0.2, atol=0.001)    # truncation costs < 0.1 px / cycle

    def test_forced_optical_flow(self):
        bench = Bench(wanted={}, flow_message="optical_flow")
        bench.run(2.0)
        self.assertEqual(bench.driver.used_message, "OPTICAL_FLOW")
        self.assertGreater(bench.driver.counts["duplicates"], 15)


class StampTest(unittest.TestCase):
    def test_stamped_at_the_middle_of_the_integration_on_the_host_clock(self):
        bench = Bench(wanted={}, delay_s=0.003)
        samples = bench.run(3.0)[5:]
        for s in samples:
            # the board booted at host time 100 s with its clock at 7 s; a frame reaches the
            # host 3 ms after the step it was sent in (the least delay: the offset is that
            # much late, which no receiver can know)
            end_host = 100.0 + (s.time_usec - 7_000_000) * 1e-6 + 0.003
            mid = end_host - 0.5 * 41 * 0.0025
            self.assertAlmostEqual(s.stamp, mid, delta=1e-6)
            self.assertLess(s.stamp, s.rx_time - 0.05)
        stamps = [s.stamp for s in samples]
        self.assertTrue(all(b > a for a, b in zip(stamps, stamps[1:])))

    def test_the_wrap_does_not_disturb_the_stamps(self):
        bench = Bench(wanted={})
        bench.boot(boot_time_us=(1 << 32) - 1_000_000)
        samples = bench.run(3.0)[3:]
        gaps = np.diff([s.stamp for s in samples])
        np.testing.assert_allclose(gaps, 0.1025, atol=1e-5)
        self.assertEqual(bench.driver.clock.wraps, 1)
        self.assertEqual(bench.driver.counts["sensor_reboots"], 0)


class ImageStreamTest(unittest.TestCase):
    def test_images_are_counted_and_no_flow_frame_is_lost(self):
        bench = Bench(wanted={})                         # the video stays on
        samples = bench.run(3.0)
        self.assertAlmostEqual(len(samples), 3.0 * 400 / 41, delta=2)
        counts = bench.driver.counts
        self.assertGreater(counts["image_frames"], 50 * 18)
        self.assertGreater(counts["image_bytes"], 250_000)
        ps = bench.driver.parser.stats
        self.assertEqual((ps.crc_errors, ps.seq_gaps, ps.garbage_bytes), (0, 0, 0))

    def test_images_after_video_off_was_confirmed_warn(self):
        bench = Bench(wanted={"USB_SEND_VIDEO": 0.0})
        bench.run(2.0)
        self.assertEqual(bench.status()[0], OK)
        bench.fw.params[21] = 1.0                        # someone turned it on again
        bench.run(1.5)
        level, message, _ = bench.status()
        self.assertEqual(level, WARN)
        self.assertIn("image stream", message)

    def test_the_parser_knows_the_image_messages(self):
        hs = mav.DataTransmissionHandshake(2, 4096, 64, 64, 17, 253, 100)
        frames = mav.MavlinkFlowParser().feed(mav.pack_handshake(hs, 0)
                                              + mav.pack_encapsulated_data(3, b"\x01\x02", 1))
        self.assertEqual(frames[0].message, hs)
        self.assertEqual(frames[1].message.seqnr, 3)
        self.assertEqual(frames[1].message.data[:3], b"\x01\x02\x00")


if __name__ == "__main__":
    unittest.main()
