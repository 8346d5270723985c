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

from assembly_line_nav.ros.params import ConfigError
from assembly_line_nav.sensing.mavlink_flow import (
    MSG_ID_OPTICAL_FLOW,
    MavlinkFlowParser,
)
from assembly_line_nav.sim.device_set import device_factory
from assembly_line_nav.sim.serial_devices import SimulatedPX4Flow
from assembly_line_nav.sim.sim_params import settings_from_params

HEIGHT_M = 0.2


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


class LineSimWiringTest(PtyCase):
    def test_line_sim_params_reach_each_sensor(self):
        s = settings_from_params({"px4flow_scale_error": {"optic_fl": 0.095},
                                  "px4flow_board_yaw_deg": {"optic_br": 93.0},
                                  "px4flow_rate_hz": 20.0})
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
        s = settings_from_params({})
        self.assertEqual((s.px4flow_scale_error, s.px4flow_board_yaw_deg), ({}, {}))
        with self.assertRaisesRegex(ConfigError, "px4flow_scale_error"):
            settings_from_params({"px4flow_scale_error": {"optic_xx": 0.1}})
        with self.assertRaisesRegex(ConfigError, "px4flow_board_yaw_deg/optic_fl"):
            settings_from_params({"px4flow_board_yaw_deg": {"optic_fl": "90"}})
        with self.assertRaisesRegex(ConfigError, "px4flow_rate_hz"):
            settings_from_params({"px4flow_rate_hz": 0.0})


if __name__ == "__main__":
    unittest.main()
