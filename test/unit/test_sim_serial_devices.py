"""Unit tests of the simulated pty devices, read back through the package's own parsers."""

import contextlib
import math
import os
import shutil
import tempfile
import termios
import unittest

import numpy as np

from assembly_line_nav.common.robot_geometry import OPTIC_NAMES, default_urdf_path, load_urdf
from assembly_line_nav.sensing.encoder_protocol import EncoderLineParser, SurfaceSpeedEstimator
from assembly_line_nav.sensing.mavlink_flow import (
    MSG_ID_OPTICAL_FLOW,
    MavlinkFlowParser,
    OpticalFlowRad,
)
from assembly_line_nav.sensing.optical_flow_velocity import (
    FlowVelocityConfig,
    FlowVelocityConverter,
)
from assembly_line_nav.sim.serial_devices import (
    SimulatedEncoderDevice,
    SimulatedPX4Flow,
    description_optic_height,
)


class Host:
    """The host side: opens the symlink like a serial port and reads everything available."""

    def __init__(self, path):
        self.fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)

    def read_all(self):
        out = bytearray()
        while True:
            try:
                chunk = os.read(self.fd, 65536)
            except BlockingIOError:
                break
            if not chunk:
                break
            out += chunk
        return bytes(out)

    def close(self):
        os.close(self.fd)


class PtyCase(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="simdev_")
        self.path = os.path.join(self.dir, "ttyFLOW")
        self.closers = []

    def tearDown(self):
        for close in reversed(self.closers):
            with contextlib.suppress(OSError):
                close()
        shutil.rmtree(self.dir, ignore_errors=True)

    def px4flow(self, **kw):
        dev = SimulatedPX4Flow(self.path, **kw)
        self.closers.append(dev.close)
        return dev

    def host(self):
        host = Host(self.path)
        self.closers.append(host.close)
        return host

    def drive(self, dev, host, seconds, velocity, texture=1.0, dt=0.005, t0=0.0, parser=None):
        """Step the device in sim time; return the parsed frames."""
        parser = parser or MavlinkFlowParser()
        frames = []
        t = t0
        for _ in range(int(round(seconds / dt))):
            t += dt
            dev.update(t, velocity, texture)
            frames += parser.feed(host.read_all())
        return frames + parser.flush(), parser


class SimulatedPX4FlowTest(PtyCase):
    def velocities(self, frames, **cfg):
        cfg.setdefault("mount_height_m", description_optic_height())   # the device's default
        conv = FlowVelocityConverter(FlowVelocityConfig(**cfg))
        out = []
        for f in frames:
            if f.msgid == MSG_ID_OPTICAL_FLOW:
                r = conv.convert_optical_flow(f.message, f.lost_before)
            elif isinstance(f.message, OpticalFlowRad):
                r = conv.convert_optical_flow_rad(f.message)
            else:
                continue
            if r.valid:
                out.append((r.vx, r.vy))
        return np.array(out)

    def test_symlink_points_at_a_pty(self):
        dev = self.px4flow()
        self.assertTrue(os.path.islink(self.path))
        self.assertTrue(os.readlink(self.path).startswith("/dev/pts/"))
        dev.close()
        self.assertFalse(os.path.lexists(self.path))

    def test_mount_height_defaults_to_the_robot_description_and_scales_the_flow(self):
        geometry = load_urdf(default_urdf_path())
        self.assertEqual(description_optic_height(), geometry.frame(OPTIC_NAMES[0]).xyz[2])
        dev = self.px4flow()
        self.assertEqual(dev.mount_height_m, description_optic_height())
        dev.close()
        flows = {}
        for height in (0.1, 0.2):     # same ground motion, same noise draws: flow ~ 1 / height
            dev = self.px4flow(seed=3, mount_height_m=height, noise_sigma_mps=0.0)
            frames, _ = self.drive(dev, self.host(), 0.2, [0.2, 0.1])
            flows[height] = [(f.message.flow_x, f.message.flow_y) for f in frames
                             if f.msgid == MSG_ID_OPTICAL_FLOW]
            dev.close()
        np.testing.assert_allclose(np.array(flows[0.1]), 2 * np.array(flows[0.2]), atol=1)
        v = self.velocities(frames, mount_height_m=0.2)   # read back at the height it has
        np.testing.assert_allclose(v.mean(axis=0), [0.2, 0.1], atol=0.002)

    def test_refuses_to_replace_a_regular_file(self):
        with open(self.path, "w") as f:
            f.write("precious")
        with self.assertRaises(FileExistsError):
            SimulatedPX4Flow(self.path)

    def test_rate_axes_and_mean_velocity(self):
        # BFLOW_RATE 110: the firmware sends on the first camera frame more than 1/110 s after
        # the last message, every 4th frame at 400 frames/s: 100 Hz
        dev = self.px4flow(rate_hz=110.0, seed=1)
        host = self.host()
        v_true = np.array([0.2, -0.1])
        frames, parser = self.drive(dev, host, 4.0, v_true)
        flow = [f for f in frames if f.msgid == MSG_ID_OPTICAL_FLOW]
        self.assertAlmostEqual(len(flow), 400, delta=1)
        self.assertEqual(parser.stats.crc_errors + parser.stats.seq_gaps, 0)
        self.assertGreaterEqual(parser.stats.frames_by_id.get(0, 0), 3)  # 1 Hz heartbeat
        v = self.velocities(frames)
        # the noise is 3 cm/s per frame: the mean of ~400 is good to ~1.5 mm/s (1 sigma)
        np.testing.assert_allclose(v.mean(axis=0), v_true, atol=0.006)
        self.assertAlmostEqual(float(v.std(axis=0).mean()), 0.03, delta=0.006)
        f0 = flow[10].message
        self.assertGreater(f0.flow_x, 0)  # ground moving forward relative to the sensor
        self.assertLess(f0.flow_y, 0)
        self.assertEqual((f0.ground_distance, f0.quality), (0.0, 255))
        dt_us = flow[11].message.time_usec - flow[10].message.time_usec
        self.assertAlmostEqual(dt_us, 10_000, delta=1)

    def test_flow_is_the_integral_of_a_changing_velocity(self):
        dev = self.px4flow(rate_hz=50.0, noise_sigma_mps=0.0)
        host = self.host()
        frames, _ = self.drive(dev, host, 1.0, (0.1, 0.0))
        frames2, _ = self.drive(dev, host, 1.0, (0.3, 0.0), t0=1.0)
        v = self.velocities(frames + frames2)
        self.assertAlmostEqual(v[5, 0], 0.1, delta=0.002)
        self.assertAlmostEqual(v[-5, 0], 0.3, delta=0.002)
        self.assertTrue(np.all(np.abs(v[:, 1]) < 1e-9))

    def test_low_texture_lowers_quality_and_drops_flow(self):
        dev = self.px4flow(rate_hz=100.0, seed=2)
        host = self.host()
        frames, _ = self.drive(dev, host, 2.0, (0.2, 0.0), texture=0.3)
        q = np.array([f.message.quality for f in frames if f.msgid == MSG_ID_OPTICAL_FLOW])
        self.assertGreater(np.mean(q == 0), 0.8)
        # a cycle in which no camera frame matched integrates nothing (OPTICAL_FLOW's quality
        # is the last frame's, so its flow may hold earlier frames: the firmware does that)
        zero = [f.message for f in frames if isinstance(f.message, OpticalFlowRad)
                and f.message.quality == 0]
        self.assertTrue(zero)
        self.assertTrue(all(m.integrated_x == 0 and m.integrated_y == 0
                            and m.integration_time_us == 0 for m in zero))
        frames, _ = self.drive(dev, host, 2.0, (0.2, 0.0), texture=0.7, t0=2.0)
        q = np.array([f.message.quality for f in frames if f.msgid == MSG_ID_OPTICAL_FLOW])
        valid = q[q > 0]
        self.assertTrue(np.all(valid >= 112))  # firmware: 0 or at least 11 of 25 tiles
        self.assertLess(np.mean(valid), 255)

    def test_mavlink_v2_and_rad(self):
        for kw in ({"mavlink_version": 2}, {"send_rad": True}):
            dev = self.px4flow(rate_hz=55.0, seed=3, **kw)   # every 8th frame: 50 Hz
            host = self.host()
            frames, parser = self.drive(dev, host, 2.0, (-0.15, 0.05))
            flow = [f for f in frames if isinstance(f.message, OpticalFlowRad)]
            self.assertAlmostEqual(len(flow), 100, delta=1)
            if "mavlink_version" in kw:
                self.assertTrue(all(f.version == 2 for f in frames if f.msgid in (0, 100, 106)))
            v = self.velocities(frames)
            np.testing.assert_allclose(v.mean(axis=0), (-0.15, 0.05), atol=0.012)
            dev.close()
            host.close()

    def test_never_blocks_and_counts_drops_without_reader(self):
        dev = self.px4flow(rate_hz=200.0)
        t = 0.0
        for _ in range(2000):  # 20 s of frames, nobody reading
            t += 0.01
            dev.update(t, (0.2, 0.0), 1.0)
        self.assertGreater(dev.bytes_dropped, 100_000)
        self.assertEqual(dev.bytes_written, 0)

    def test_reader_that_stops_reading_fills_then_drops(self):
        dev = self.px4flow(rate_hz=200.0)
        host = self.host()
        t = 0.0
        for _ in range(3000):
            t += 0.01
            dev.update(t, (0.2, 0.0), 1.0)
        self.assertGreater(dev.bytes_written, 1000)
        self.assertGreater(dev.bytes_dropped, 0)
        self.assertTrue(host.read_all())

    def test_unplug_and_replug_on_the_same_path(self):
        dev = self.px4flow()
        host = self.host()
        self.drive(dev, host, 0.2, (0.1, 0.0))
        first = os.readlink(self.path)
        dev.close()
        try:  # the host sees the device vanish: end of file or EIO, never a blocking read
            gone = os.read(host.fd, 10) == b""
        except BlockingIOError:
            gone = False
        except OSError:
            gone = True
        self.assertTrue(gone)
        dev2 = self.px4flow(seed=5)
        host2 = self.host()
        frames, _ = self.drive(dev2, host2, 0.5, (0.1, 0.0))
        self.assertGreater(len(frames), 10)
        self.assertNotEqual(os.readlink(self.path), first)

    def test_injected_noise_and_corruption_are_seen_by_the_parser(self):
        dev = self.px4flow(rate_hz=110.0)
        host = self.host()
        _, parser = self.drive(dev, host, 0.1, (0.1, 0.0))
        dev.corrupt_next_frames(3)
        dev.inject_bytes(b"\xfe\x1a\x00\x51\x32\x64garbage")  # a plausible header
        frames, parser = self.drive(dev, host, 0.5, (0.1, 0.0), t0=0.1, parser=parser)
        self.assertEqual(parser.stats.crc_errors, 3 + 1)  # 3 corrupted + the false header
        self.assertEqual(parser.stats.seq_gaps, 3)
        self.assertAlmostEqual(len([f for f in frames if f.msgid == 100]), 47, delta=1)

    def test_muted_device_sends_nothing_and_corrupting_one_breaks_every_frame(self):
        dev = self.px4flow(rate_hz=100.0)
        host = self.host()
        frames, parser = self.drive(dev, host, 0.2, (0.1, 0.0))
        self.assertGreater(len(frames), 15)
        dev.muted = True
        frames, parser = self.drive(dev, host, 0.3, (0.1, 0.0), t0=0.2, parser=parser)
        self.assertEqual(frames, [])
        self.assertGreater(dev.bytes_dropped, 0)
        dev.muted = False
        dev.corrupt_all = True
        errors0 = parser.stats.crc_errors
        frames, parser = self.drive(dev, host, 0.3, (0.1, 0.0), t0=0.5, parser=parser)
        self.assertFalse([f for f in frames if f.msgid == 100])
        self.assertGreaterEqual(parser.stats.crc_errors - errors0, 25)
        dev.corrupt_all = False
        frames, _ = self.drive(dev, host, 0.2, (0.1, 0.0), t0=0.8, parser=parser)
        self.assertGreater(len([f for f in frames if f.msgid == 100]), 15)

    def test_bad_arguments(self):
        for kw in ({"rate_hz": 0.0}, {"mavlink_version": 3}, {"mount_height_m": 0.0}):
            with self.assertRaises(ValueError):
                SimulatedPX4Flow(self.path, **kw)
        self.assertFalse(os.path.lexists(self.path))


class SimulatedEncoderTest(PtyCase):
    def run_device(self, dev, host, speed_fn, seconds, t0=0.0, dt=0.002):
        parser = EncoderLineParser()
        est = SurfaceSpeedEstimator(2000, 0.025, window_s=0.1)
        out = []
        t = t0
        for _ in range(int(round(seconds / dt))):
            t += dt
            dev.update(t, speed_fn(t))
            for item in parser.feed(host.read_all(), rx_time=t):
                if hasattr(item, "ticks"):
                    r = est.add(item)
                    if r is not None:
                        out.append((t, r.speed_mps, r.resolution_mps))
        return out, parser, est

    def test_speed_matches_truth_within_resolution(self):
        dev = SimulatedEncoderDevice(self.path, start_time_us=2**32 - 500_000)  # wraps at 0.5 s
        self.closers.append(dev.close)
        host = self.host()
        out, parser, est = self.run_device(dev, host, lambda t: 0.2, 2.0)
        self.assertAlmostEqual(len(out), 2.0 * 50 - 2, delta=2)
        self.assertEqual(est.resets, 0)
        self.assertEqual(parser.stats.checksum_errors + parser.stats.seq_gaps, 0)
        for _, v, res in out[5:]:
            self.assertLessEqual(abs(v - 0.2), res + 1e-9)

    def test_boot_line_and_reset_on_open(self):
        dev = SimulatedEncoderDevice(self.path, reset_on_open=True)
        self.closers.append(dev.close)
        dev.update(0.0, 0.1)
        host = self.host()
        _, parser, _ = self.run_device(dev, host, lambda t: 0.1, 0.5)
        self.assertEqual(parser.stats.boots, 1)
        self.assertEqual(dev.resets, 1)
        host.close()
        self.closers.remove(host.close)
        dev.update(0.6, 0.1)  # nobody reading: no reset yet
        host = self.host()
        _, parser2, _ = self.run_device(dev, host, lambda t: 0.1, 0.5, t0=0.6)
        self.assertEqual(dev.resets, 2)
        self.assertEqual(parser2.stats.boots, 1)

    def test_reset_device_is_silent_in_the_bootloader(self):
        # pyserial flushes the input at the end of open(): a BOOT line sent at the instant of
        # the open would be lost. The device waits boot_delay_s first, as an Uno's bootloader.
        dev = SimulatedEncoderDevice(self.path, reset_on_open=True, boot_delay_s=0.2)
        self.closers.append(dev.close)
        dev.update(0.0, 0.1)
        host = self.host()
        last = 0.002 * 89            # just before boot_delay_s after the open
        for k in range(1, 90):
            dev.update(0.002 * k, 0.1)
        termios.tcflush(host.fd, termios.TCIFLUSH)  # what pyserial does, late
        self.assertEqual(host.read_all(), b"")
        _, parser, est = self.run_device(dev, host, lambda t: 0.1, 0.5, t0=last)
        self.assertEqual(parser.stats.boots, 1)
        self.assertEqual(parser.stats.seq_gaps, 0)
        self.assertEqual(dev.resets, 1)
        self.assertEqual(est.resets, 0)

    def test_step_in_speed(self):
        dev = SimulatedEncoderDevice(self.path)
        self.closers.append(dev.close)
        host = self.host()
        out, _, _ = self.run_device(dev, host, lambda t: 0.0 if t < 1.0 else 0.2, 2.0)
        before = [v for t, v, _ in out if t < 0.95]
        after = [v for t, v, _ in out if t > 1.2]
        self.assertTrue(all(v == 0.0 for v in before))
        self.assertTrue(all(math.isclose(v, 0.2, abs_tol=0.002) for v in after))
