"""The simulated PX4Flow as the firmware behaves: scale error and board yaw the host does not
know, the parameter table (PARAM_SET / PARAM_VALUE / PARAM_REQUEST_*), the rate, both messages
per cycle, truncation, the 32-bit clock, the sonar fields and the image stream; and line_sim's
per-sensor parameters wired through device_factory."""

import contextlib
import math
import os
import shutil
import tempfile
import unittest

import numpy as np

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.ros.params import ConfigError
from assembly_line_nav.sensing import mavlink_flow as mav
from assembly_line_nav.sensing.mavlink_flow import (
    MSG_ID_OPTICAL_FLOW,
    MavlinkFlowParser,
)
from assembly_line_nav.sensing.px4flow_params import PARAM_NAMES
from assembly_line_nav.sim.device_set import device_factory
from assembly_line_nav.sim.px4flow_firmware import (
    IMAGE_PACKETS,
    WRAP_US,
    Px4FlowFirmware,
    truncate_int16,
)
from assembly_line_nav.sim.serial_devices import SimulatedPX4Flow
from assembly_line_nav.sim.sim_params import settings_from_params

try:
    from pymavlink.dialects.v10 import common as pymav
except ImportError:   # the Python 3.8 run has no pymavlink
    pymav = None

HEIGHT_M = 0.2
F_PX = 16.0 / 0.024


class Host:
    """The host end of the pty, read without blocking."""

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

    def write(self, data):
        os.write(self.fd, data)

    def close(self):
        os.close(self.fd)


class PtyCase(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="px4sim_")
        self.path = os.path.join(self.dir, "optic_fl")
        self.closers = []

    def tearDown(self):
        for close in reversed(self.closers):
            with contextlib.suppress(OSError):
                close()
        shutil.rmtree(self.dir, ignore_errors=True)

    def px4flow(self, **kw):
        kw.setdefault("mount_height_m", HEIGHT_M)
        dev = SimulatedPX4Flow(self.path, **kw)
        self.closers.append(dev.close)
        return dev

    def host(self):
        host = Host(self.path)
        self.closers.append(host.close)
        return host

    def drive(self, dev, host, seconds, velocity, dt=0.005, t0=0.0, parser=None):
        parser = parser or MavlinkFlowParser()
        frames = []
        t = t0
        for _ in range(int(round(seconds / dt))):
            t += dt
            dev.update(t, velocity, 1.0)
            frames += parser.feed(host.read_all())
        return frames + parser.flush()


def flow_sums(frames):
    """Summed OPTICAL_FLOW deci-pixels (x, y)."""
    flows = [(f.message.flow_x, f.message.flow_y) for f in frames
             if f.msgid == MSG_ID_OPTICAL_FLOW]
    return np.array(flows, dtype=float).sum(axis=0)


class ScaleAndYawTest(PtyCase):
    def run_flow(self, **kw):
        dev = self.px4flow(seed=1, noise_sigma_mps=0.0, **kw)
        frames = self.drive(dev, self.host(), 1.0, [0.2, 0.0])
        dev.close()
        return flow_sums(frames)

    def test_scale_error_makes_the_flow_read_high(self):
        ideal = self.run_flow()
        high = self.run_flow(scale_error=0.095)
        self.assertGreater(ideal[0], 100)
        self.assertAlmostEqual(high[0] / ideal[0], 1.095, delta=0.01)

    def test_board_yaw_turns_the_reported_axes(self):
        ideal = self.run_flow()
        turned = self.run_flow(board_yaw_deg=90.0)
        # the board's x points to optic +y: ground moving along optic +x is board -y
        self.assertLess(abs(turned[0]), 0.02 * ideal[0])
        self.assertAlmostEqual(turned[1], -ideal[0], delta=0.02 * ideal[0])

    def test_board_flow_rotation_and_scale(self):
        dev = self.px4flow(scale_error=0.1, board_yaw_deg=30.0)
        a = math.radians(30.0)
        np.testing.assert_allclose(dev.board_flow([1.0, 0.0]),
                                   1.1 * np.array([math.cos(a), -math.sin(a)]))
        np.testing.assert_allclose(dev.board_flow([0.0, 1.0]),
                                   1.1 * np.array([math.sin(a), math.cos(a)]))

    def test_refuses_bad_values(self):
        for kw in ({"scale_error": -1.0}, {"scale_error": float("nan")},
                   {"board_yaw_deg": float("inf")}):
            with self.assertRaises(ValueError):
                SimulatedPX4Flow(self.path, mount_height_m=HEIGHT_M, **kw)


class Board:
    """A Px4FlowFirmware without a pty: host frames in, parsed frames out."""

    def __init__(self, seed=0, **kw):
        kw.setdefault("boot_time_us", 5_000_000)
        self.fw = Px4FlowFirmware(np.random.default_rng(seed), F_PX, HEIGHT_M,
                                  kw.pop("noise", 0.0), **kw)
        self.t = 0.0
        self.fw.start(self.t)
        self.parser = MavlinkFlowParser()
        self.raw = bytearray()

    def run(self, seconds, velocity=(0.2, 0.0), texture=1.0, dt=0.01):
        frames = []
        for _ in range(int(round(seconds / dt))):
            self.t += dt
            out = b"".join(self.fw.frames_until(self.t, velocity, 0.0, texture))
            self.raw += out
            frames += self.parser.feed(out, self.t)
        return frames

    def send(self, frame):
        self.fw.host_bytes(frame)


def of_rad(frames):
    of = [f.message for f in frames if f.msgid == mav.MSG_ID_OPTICAL_FLOW]
    rad = [f.message for f in frames if f.msgid == mav.MSG_ID_OPTICAL_FLOW_RAD]
    return of, rad


class FirmwareOutputTest(unittest.TestCase):
    def test_boots_at_10_hz_with_both_messages_from_the_same_integration(self):
        board = Board()
        of, rad = of_rad(board.run(3.0))
        self.assertAlmostEqual(len(of), 3.0 * 400 / 41, delta=1)   # every 41st frame
        self.assertEqual(len(of), len(rad))
        for a, b in zip(of[1:], rad[1:]):
            self.assertEqual(a.time_usec, b.time_usec)
            # OPTICAL_FLOW's pixels and OPTICAL_FLOW_RAD's angles: the same frames summed
            self.assertAlmostEqual(a.flow_x / 10.0, -b.integrated_y * F_PX, delta=0.1)
            self.assertEqual(b.integration_time_us, 41 * 2500)
        period = [(b.time_usec - a.time_usec) for a, b in zip(of[1:], of[2:])]
        self.assertEqual(set(period), {102_500})                   # 1e6/10 is not > 100 ms
        v = -rad[-1].integrated_y * HEIGHT_M / (rad[-1].integration_time_us * 1e-6)
        self.assertAlmostEqual(v, 0.2, places=3)

    def test_flow_x_is_truncated_toward_zero(self):
        self.assertEqual((truncate_int16(12.9), truncate_int16(-12.9)), (12, -12))
        self.assertEqual((truncate_int16(1e9), truncate_int16(float("nan"))), (32767, 0))
        board = Board()
        frames = board.run(2.0, velocity=(-0.0123, 0.0077))
        of, rad = of_rad(frames)
        for a, b in zip(of[1:], rad[1:]):
            exact_x = -b.integrated_y * F_PX * 10.0
            self.assertEqual(a.flow_x, int(exact_x))               # toward zero, not rounded

    def test_sonar_fields_at_the_robots_height_and_with_a_sonar_that_reads(self):
        of, rad = of_rad(Board().run(1.0))
        self.assertTrue(all(m.ground_distance == 0.0 and m.flow_comp_m_x == 0.0 for m in of))
        self.assertTrue(all(m.distance == 0.0 and m.time_delta_distance_us == 0 for m in rad))
        of, rad = of_rad(Board(sonar_reading_m=1.0).run(1.0))
        self.assertEqual(of[-1].ground_distance, 1.0)
        self.assertLess(of[-1].flow_comp_m_x, 0.0)                  # the sensor's own velocity
        self.assertGreater(rad[-1].time_delta_distance_us, 0)

    def test_the_clock_is_32_bit_microseconds_in_10_us_ticks(self):
        board = Board(boot_time_us=WRAP_US - 1_000_000)             # wraps after 1 s
        of, _ = of_rad(board.run(3.0))
        stamps = [m.time_usec for m in of]
        self.assertTrue(all(0 <= s < WRAP_US for s in stamps))
        # 10 us ticks x 10, modulo 2**32 (which 10 does not divide: after the wrap the
        # values are no longer multiples of 10, as on the board)
        self.assertTrue(all((s - board.fw.boot_time_us) % WRAP_US % 10 == 0 for s in stamps))
        self.assertTrue(any(b < a for a, b in zip(stamps, stamps[1:])))   # it wrapped
        steps = {(b - a) % WRAP_US for a, b in zip(stamps[1:], stamps[2:])}
        self.assertEqual(steps, {102_500})

    def test_quality_and_the_image_stream(self):
        board = Board()
        frames = board.run(1.0, texture=0.3)
        of, rad = of_rad(frames)
        self.assertTrue(all(m.quality == 0 or m.quality >= 112 for m in of + rad))
        images = [f for f in frames if f.msgid in mav.IMAGE_MSG_IDS]
        handshakes = [f.message for f in images if f.msgid == 130]
        self.assertAlmostEqual(len(handshakes), 20, delta=1)          # every 50 ms
        self.assertEqual(handshakes[0].size, 64 * 64)
        self.assertEqual(handshakes[0].packets, IMAGE_PACKETS)
        self.assertEqual(len(images), len(handshakes) * (1 + IMAGE_PACKETS))
        self.assertAlmostEqual(len(board.raw) / 1000.0, 90.0, delta=5.0)   # kB in 1 s


class FirmwareParamsTest(unittest.TestCase):
    def values(self, frames):
        return [f.message for f in frames if isinstance(f.message, mav.ParamValue)]

    def test_param_set_is_answered_within_a_second_and_changes_the_rate(self):
        board = Board()
        board.run(0.6)                                            # past the first receive tick
        board.send(mav.pack_param_set("BFLOW_RATE", 110.0, 0))
        board.send(mav.pack_param_set("USB_SEND_VIDEO", 0.0, 1))
        frames = board.run(1.0)
        answers = self.values(frames)
        self.assertEqual([(m.param_id, m.param_value) for m in answers],
                         [("BFLOW_RATE", 110.0), ("USB_SEND_VIDEO", 0.0)])
        self.assertEqual((answers[0].param_index, answers[0].param_count),
                         (PARAM_NAMES.index("BFLOW_RATE"), len(PARAM_NAMES)))
        of, _ = of_rad(board.run(1.0))
        self.assertAlmostEqual(len(of), 100, delta=1)             # every 4th frame
        self.assertFalse([f for f in board.run(0.5) if f.msgid in mav.IMAGE_MSG_IDS])

    def test_refused_and_foreign_param_sets(self):
        board = Board()
        board.send(mav.pack_param_set("IMAGE_WIDTH", 32.0, 0))            # read-only
        board.send(mav.pack_param_set("BFLOW_RATE", float("nan"), 1))     # not finite
        board.send(mav.pack_param_set("BFLOW_RATE", 50.0, 2, target_system=1))  # not for it
        board.send(mav.pack_param_set("NO_SUCH_PARAM", 1.0, 3))
        answers = self.values(board.run(1.0))
        self.assertEqual([(m.param_id, m.param_value) for m in answers],
                         [("IMAGE_WIDTH", 64.0), ("BFLOW_RATE", 10.0)])

    def test_request_read_by_name_is_unanswered_by_index_answered(self):
        board = Board()
        board.send(mav.pack_param_request_read(0, name="BFLOW_RATE"))
        self.assertEqual(self.values(board.run(1.0)), [])
        board.send(mav.pack_param_request_read(1, index=PARAM_NAMES.index("BFLOW_RATE")))
        answers = self.values(board.run(1.0))
        self.assertEqual([(m.param_id, m.param_value) for m in answers], [("BFLOW_RATE", 10.0)])

    def test_request_list_sends_every_parameter_one_per_100_ms(self):
        board = Board()
        board.send(mav.pack_param_request_list(0))
        answers = self.values(board.run(6.0))
        self.assertEqual([m.param_id for m in answers], list(PARAM_NAMES))
        self.assertEqual(dict((m.param_id, m.param_value) for m in answers)["VIDEO_RATE"], 50.0)

    @unittest.skipIf(pymav is None, "needs pymavlink (the reference parser)")
    def test_pymavlink_reads_everything_the_board_sends(self):
        board = Board(sonar_reading_m=1.0)
        board.send(mav.pack_param_set("BFLOW_RATE", 55.0, 0))
        board.run(2.0)
        ref = pymav.MAVLink(None)
        msgs = ref.parse_buffer(bytes(board.raw))
        kinds = {m.get_type() for m in msgs}
        self.assertTrue({"HEARTBEAT", "OPTICAL_FLOW", "OPTICAL_FLOW_RAD", "PARAM_VALUE",
                         "DATA_TRANSMISSION_HANDSHAKE", "ENCAPSULATED_DATA", "DEBUG_VECT",
                         "LOCAL_POSITION_NED", "STATUSTEXT"} <= kinds, kinds)
        self.assertFalse([m for m in msgs if m.get_type() == "BAD_DATA"])
        value = next(m for m in msgs if m.get_type() == "PARAM_VALUE")
        self.assertEqual((value.param_id, value.param_value, value.param_type),
                         ("BFLOW_RATE", 55.0, 9))
        ours = [f for f in board.parser.feed(b"") if f]
        self.assertEqual(board.parser.stats.crc_errors, 0)
        self.assertEqual(ours, [])

    def test_a_new_board_boots_with_the_defaults(self):
        board = Board()
        board.send(mav.pack_param_set("BFLOW_RATE", 110.0, 0))
        board.run(1.0)
        self.assertEqual(board.fw.param("BFLOW_RATE"), 110.0)
        self.assertEqual(Board().fw.param("BFLOW_RATE"), 10.0)


class LineSimWiringTest(PtyCase):
    def test_line_sim_params_reach_each_sensor(self):
        s = settings_from_params({"px4flow_scale_error": {"optic_fl": 0.095},
                                  "px4flow_board_yaw_deg": {"optic_br": 93.0},
                                  "px4flow_rate_hz": 20.0}, SOURCE_DIR)
        heights = {n: HEIGHT_M for n in ("optic_fl", "optic_bl", "optic_br", "optic_fr")}
        make = device_factory(self.dir, 3, heights, 0.03, rate_hz=s.px4flow_rate_hz,
                              scale_error=s.px4flow_scale_error,
                              board_yaw_deg=s.px4flow_board_yaw_deg)
        fl, br = make("optic_fl"), make("optic_br")
        self.closers += [fl.close, br.close]
        self.assertEqual((fl.scale_error, fl.board_yaw_deg), (0.095, 0.0))
        self.assertEqual((br.scale_error, br.board_yaw_deg), (0.0, 93.0))
        self.assertEqual(fl.rate_hz, 20.0)

    def test_defaults_are_ideal_and_bad_names_are_refused(self):
        s = settings_from_params({}, SOURCE_DIR)
        self.assertEqual((s.px4flow_scale_error, s.px4flow_board_yaw_deg), ({}, {}))
        with self.assertRaisesRegex(ConfigError, "px4flow_scale_error"):
            settings_from_params({"px4flow_scale_error": {"optic_xx": 0.1}}, SOURCE_DIR)
        with self.assertRaisesRegex(ConfigError, "px4flow_board_yaw_deg/optic_fl"):
            settings_from_params({"px4flow_board_yaw_deg": {"optic_fl": "90"}}, SOURCE_DIR)
        with self.assertRaisesRegex(ConfigError, "px4flow_rate_hz"):
            settings_from_params({"px4flow_rate_hz": 0.0}, SOURCE_DIR)


if __name__ == "__main__":
    unittest.main()
