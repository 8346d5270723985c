"""A PX4Flow byte stream through the parser and the converter (issue 10 items 1 and 3; no master).

The simulated sensor here is exact (no noise): every OPTICAL_FLOW carries the flow of one period
since the previous message it *sent*, whether or not the host received that one.
"""

import unittest

from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.sensing import mavlink_flow as mav
from assembly_line_nav.sensing.optical_flow_velocity import (
    DEFAULT_FOCAL_LENGTH_PX,
    FlowVelocityConfig,
    FlowVelocityConverter,
    flow_from_velocity,
)

H = float(load_urdf(default_urdf_path()).frame("optic_fl").xyz[2])   # the robot description
F = DEFAULT_FOCAL_LENGTH_PX
PERIOD_US = 10_000
V = (0.2, -0.1)


def sensor_stream(n, lost=(), heartbeat_every=10, seq_step=1):
    """Frames of ``n`` flow periods at 100 Hz with a HEARTBEAT after every ``heartbeat_every``
    flow frames; flow frames with an index in ``lost`` are sent (they use a sequence number)
    but never arrive. ``seq_step`` 0 is a sender whose sequence number never advances."""
    fx, fy = flow_from_velocity(V[0], V[1], PERIOD_US * 1e-6, F, H)
    out, seq = [], 0
    for i in range(n):
        msg = mav.OpticalFlow(time_usec=1_000_000 + PERIOD_US * i, flow_comp_m_x=0.0,
                              flow_comp_m_y=0.0, ground_distance=0.0, flow_x=round(fx),
                              flow_y=round(fy), sensor_id=77, quality=255)
        frame = mav.pack_optical_flow(msg, seq)
        seq += seq_step
        if i not in lost:
            out.append(frame)
        if heartbeat_every and i % heartbeat_every == heartbeat_every - 1:
            out.append(mav.pack_heartbeat(seq))
            seq += seq_step
    return out


def convert(frames, converter):
    parser = mav.MavlinkFlowParser()
    results = []
    for data in frames:
        for frame in parser.feed(data, 0.0):
            if isinstance(frame.message, mav.OpticalFlow):
                results.append(converter.convert_optical_flow(frame.message, frame.lost_before))
    return results, parser


class LostFrameTest(unittest.TestCase):
    def setUp(self):
        self.conv = FlowVelocityConverter(FlowVelocityConfig(mount_height_m=H))
        self.tol = 0.6 * 0.1 * H / (F * PERIOD_US * 1e-6)   # deci-pixel rounding

    def check_velocities(self, results, n_expected):
        valid = [r for r in results if r.valid]
        self.assertEqual(len(valid), n_expected)
        for r in valid:
            self.assertAlmostEqual(r.vx, V[0], delta=self.tol)
            self.assertAlmostEqual(r.vy, V[1], delta=self.tol)

    def test_a_flow_frame_lost_before_a_heartbeat_does_not_halve_the_velocity(self):
        # frame 29 is lost; frame 29 is the last before a heartbeat (every 10th)
        results, _ = convert(sensor_stream(60, lost={29}), self.conv)
        self.check_velocities(results, 58)   # the first has no period, 29 never arrived

    def test_the_doubled_period_does_not_leak_into_the_estimate(self):
        convert(sensor_stream(60, lost={9, 19, 29, 39, 49}), self.conv)
        self.assertAlmostEqual(self.conv.period_estimate_s, PERIOD_US * 1e-6, places=9)

    def test_a_sender_whose_sequence_never_advances_gives_velocities(self):
        results, parser = convert(sensor_stream(60, seq_step=0), self.conv)
        self.check_velocities(results, 59)
        self.assertEqual(parser.stats.seq_gaps, 0)
        self.assertGreater(parser.stats.seq_repeats, 50)

    def test_a_lost_frame_of_a_stuck_sequence_is_found_from_time_usec(self):
        results, _ = convert(sensor_stream(60, lost={20, 41}, seq_step=0), self.conv)
        self.check_velocities(results, 57)
        self.assertAlmostEqual(self.conv.period_estimate_s, PERIOD_US * 1e-6, places=9)

    def test_one_duplicated_frame_is_not_published_twice(self):
        frames = sensor_stream(30, heartbeat_every=0)
        frames.insert(15, frames[14])
        results, parser = convert(frames, self.conv)
        self.check_velocities(results, 29)
        self.assertEqual(parser.stats.seq_gaps, 0)


if __name__ == "__main__":
    unittest.main()
