"""Unit tests of the PX4Flow MAVLink parser and packer (no ROS master).

pymavlink (test-only dependency) is the independent reference for the wire format.
"""

import math
import random
import struct
import unittest

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v10 import common as mav1
from pymavlink.dialects.v20 import common as mav2

from assembly_line_nav.sensing import mavlink_flow as mf


def bitwise_crc(data: bytes) -> int:
    """Textbook bit-by-bit CRC-16/MCRF4XX, independent of the module's table trick."""
    crc = 0xFFFF
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = (crc >> 1) ^ 0x8408 if crc & 1 else crc >> 1
    return crc


def flow_msg(i: int, **kw) -> mf.OpticalFlow:
    # float fields exact in float32, so decoded messages compare equal
    fields = dict(time_usec=1_000_000 + 8000 * i, flow_comp_m_x=0.25 * i, flow_comp_m_y=-0.5,
                  ground_distance=0.0, flow_x=(37 * i) % 500 - 250, flow_y=-2, sensor_id=77,
                  quality=255)
    fields.update(kw)
    return mf.OpticalFlow(**fields)


def pymavlink_v1():
    return mav1.MAVLink(None, srcSystem=81, srcComponent=50)


def pymavlink_v2():
    return mav2.MAVLink(None, srcSystem=81, srcComponent=50)


def stream(n: int, version: int = 1, start_seq: int = 0):
    return [mf.pack_optical_flow(flow_msg(i), start_seq + i, version=version) for i in range(n)]


def pymavlink_frames(data: bytes):
    """The messages pymavlink (v2 dialect, which reads v1 too, robust parsing) finds in data."""
    mav = pymavlink_v2()
    mav.robust_parsing = True
    return [m for m in mav.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]


def parse_all(chunks, parser=None):
    parser = parser or mf.MavlinkFlowParser()
    frames = []
    for chunk in chunks:
        frames += parser.feed(chunk)
    frames += parser.flush()
    return frames, parser


class CrcTest(unittest.TestCase):
    def test_check_value(self):
        self.assertEqual(mf.crc16_mcrf4xx(b"123456789"), 0x6F91)

    def test_matches_bitwise_reference_and_continues(self):
        rng = random.Random(3)
        for n in (0, 1, 7, 34, 255):
            data = bytes(rng.randrange(256) for _ in range(n))
            self.assertEqual(mf.crc16_mcrf4xx(data), bitwise_crc(data))
            cut = n // 3
            self.assertEqual(mf.crc16_mcrf4xx(data[cut:], mf.crc16_mcrf4xx(data[:cut])),
                             bitwise_crc(data))


class PymavlinkReferenceTest(unittest.TestCase):
    def test_parses_pymavlink_v1_optical_flow(self):
        mav = pymavlink_v1()
        buf = mav.optical_flow_encode(123456789, 77, 123, -45, 0.25, -0.5, 200, 1.5).pack(mav)
        frames, parser = parse_all([buf])
        self.assertEqual(len(frames), 1)
        f = frames[0]
        self.assertEqual((f.version, f.sysid, f.compid, f.msgid), (1, 81, 50, 100))
        m = f.message
        self.assertEqual((m.time_usec, m.sensor_id, m.flow_x, m.flow_y, m.quality),
                         (123456789, 77, 123, -45, 200))
        self.assertAlmostEqual(m.flow_comp_m_x, 0.25)
        self.assertAlmostEqual(m.ground_distance, 1.5)
        self.assertTrue(math.isnan(m.flow_rate_x))
        self.assertEqual(parser.stats.garbage_bytes, 0)

    def test_parses_pymavlink_v2_with_extensions_and_truncation(self):
        mav = pymavlink_v2()
        with_ext = mav.optical_flow_encode(5, 1, 10, 20, 0.0, 0.0, 150, 0.5, 0.125, -0.25)
        no_ext = mav.optical_flow_encode(6, 1, 10, 20, 0.0, 0.0, 150, 0.5, 0.0, 0.0)
        buf_ext, buf_trunc = with_ext.pack(mav), no_ext.pack(mav)
        self.assertEqual(buf_ext[0], 0xFD)
        self.assertLess(buf_trunc[1], 34)  # pymavlink truncated the zero extensions
        frames, _ = parse_all([buf_ext + buf_trunc])
        self.assertEqual(len(frames), 2)
        self.assertEqual(frames[0].message.flow_rate_x, 0.125)
        self.assertEqual(frames[0].message.flow_rate_y, -0.25)
        self.assertEqual(frames[1].message.flow_rate_x, 0.0)
        self.assertEqual(len(frames[1].payload), 34)
        self.assertEqual(frames[1].message.quality, 150)

    def test_parses_pymavlink_optical_flow_rad_and_heartbeat(self):
        for mav in (pymavlink_v1(), pymavlink_v2()):
            rad = mav.optical_flow_rad_encode(99, 1, 8000, 0.01, -0.02, 0.001, 0.002, 0.003,
                                              2512, 180, 500, 0.3)
            hb = mav.heartbeat_encode(0, 0, 0, 0, 4)
            frames, _ = parse_all([rad.pack(mav) + hb.pack(mav)])
            self.assertEqual([f.msgid for f in frames], [106, 0])
            m = frames[0].message
            self.assertEqual((m.integration_time_us, m.temperature, m.quality), (8000, 2512, 180))
            self.assertAlmostEqual(m.integrated_y, -0.02)
            self.assertIsInstance(frames[1].message, mf.Heartbeat)

    def test_our_v1_frames_are_byte_identical_to_pymavlink(self):
        mav = pymavlink_v1()
        for i in range(5):
            m = flow_msg(i)
            mav.seq = i
            ref = mav.optical_flow_encode(m.time_usec, m.sensor_id, m.flow_x, m.flow_y,
                                          m.flow_comp_m_x, m.flow_comp_m_y, m.quality,
                                          m.ground_distance).pack(mav)
            self.assertEqual(mf.pack_optical_flow(m, i), ref)

    def test_pymavlink_decodes_our_v2_and_rad_frames(self):
        mav = pymavlink_v2()
        m = flow_msg(3, flow_rate_x=0.5, flow_rate_y=0.0)
        rad = mf.OpticalFlowRad(7, 8000, 0.01, -0.03, 0.0, 0.0, 0.0, 0, -1.0, 2500, 77, 200)
        buf = (mf.pack_optical_flow(m, 9, version=2) + mf.pack_optical_flow_rad(rad, 10, version=2)
               + mf.pack_heartbeat(11, version=2))
        out = mav.parse_buffer(buf)
        self.assertEqual([o.get_type() for o in out], ["OPTICAL_FLOW", "OPTICAL_FLOW_RAD",
                                                       "HEARTBEAT"])
        self.assertEqual((out[0].flow_x, out[0].flow_rate_x, out[0].get_seq()), (m.flow_x, 0.5, 9))
        self.assertAlmostEqual(out[1].integrated_y, -0.03)


class FramingTest(unittest.TestCase):
    def test_garbage_before_between_and_after(self):
        frames = stream(3)
        junk = [b"\x00\x11hello", b"\xfe\x01\x02", b"\xfd\xfd\xfe", b"tail"]
        data = junk[0] + frames[0] + junk[1] + frames[1] + junk[2] + frames[2] + junk[3]
        out, parser = parse_all([data])
        self.assertEqual([f.seq for f in out], [0, 1, 2])
        self.assertEqual(parser.stats.garbage_bytes, sum(map(len, junk)))
        self.assertEqual(parser.stats.frame_bytes + parser.stats.garbage_bytes, len(data))

    def test_every_split_gives_the_same_frames(self):
        data = b"\xfe\x33" + b"".join(stream(4)) + b"\xfd"
        whole, _ = parse_all([data])
        for cut in range(len(data) + 1):
            out, _ = parse_all([data[:cut], data[cut:]])
            self.assertEqual([f.payload for f in out], [f.payload for f in whole])
        out, _ = parse_all([data[i:i + 1] for i in range(len(data))])
        self.assertEqual(len(out), 4)

    def test_bad_crc_loses_only_that_frame(self):
        frames = [bytearray(f) for f in stream(3)]
        frames[1][-1] ^= 0x01
        out, parser = parse_all([b"".join(frames)])
        self.assertEqual([f.seq for f in out], [0, 2])
        self.assertEqual(parser.stats.crc_errors, 1)

    def test_wrong_crc_extra_is_a_crc_error(self):
        body = bytes((26, 0, 81, 50, 100)) + mf.optical_flow_payload(flow_msg(0))[:26]
        crc = mf.frame_crc(body, 176)  # one off the real CRC_EXTRA 175
        out, parser = parse_all([b"\xfe" + body + struct.pack("<H", crc)])
        self.assertEqual(out, [])
        self.assertEqual(parser.stats.crc_errors, 1)

    def test_false_start_inside_a_damaged_frame_does_not_swallow_the_next_frames(self):
        # flow_y = -2 puts the bytes fe ff in the payload. Cutting 5 bytes out of a frame makes
        # that 0xfe look like a start byte: pymavlink then swallows the next frames.
        frames = stream(10)
        damaged = frames[0][:3] + frames[0][8:]
        data = damaged + b"".join(frames[1:])
        out, _ = parse_all([data])
        self.assertEqual([f.seq for f in out], list(range(1, 10)))

    def test_false_start_with_plausible_header_resyncs_at_next_byte(self):
        false_header = bytes((0xFE, 26, 0, 81, 50, 100))  # a valid-looking header, no body
        frames = stream(2)
        out, parser = parse_all([false_header + frames[0] + frames[1]])
        self.assertEqual([f.seq for f in out], [0, 1])
        self.assertEqual(parser.stats.crc_errors, 1)

    def test_cut_off_frame_completed_by_the_next_start_byte_is_a_whole_frame(self):
        # Found by hypothesis: a v2 OPTICAL_FLOW (seq 1) whose CRC ends in 0xfd, cut off before
        # that last byte, then a v2 OPTICAL_FLOW (seq 4), which starts with 0xfd. The stream
        # then holds frame 1 again, whole and CRC-valid (no collision: the same 38 bytes), its
        # last byte being frame 4's start byte. pymavlink reads it the same way; no parser can
        # tell it from a resent frame, and frame 4 is lost under it.
        frame1 = bytes.fromhex("fd1a0000015132640000e700000000000000cbb482bfab9503c18fc2"
                               "f5bc3ef0a001cd9ddafd")
        frame4 = bytes.fromhex("fd01000004513264000000a640")
        self.assertEqual(mf.pack_optical_flow(parse_all([frame1])[0][0].message, 1, version=2),
                         frame1)
        data = frame1[:-1] + frame4
        out, parser = parse_all([data])
        self.assertEqual([(f.seq, f.offset, f.size) for f in out], [(1, 0, len(frame1))])
        self.assertEqual(parser.stats.garbage_bytes, len(frame4) - 1)
        self.assertEqual([(m.get_seq(), bytes(m.get_msgbuf())) for m in pymavlink_frames(data)],
                         [(1, frame1)])
        # cut one byte earlier, the prefix is only a false start and frame 4 comes through
        out, parser = parse_all([frame1[:-2] + frame4])
        self.assertEqual([(f.seq, f.offset) for f in out], [(4, len(frame1) - 2)])
        self.assertEqual(parser.stats.crc_errors, 1)

    def test_offset_and_size_locate_each_frame_in_the_stream(self):
        frames = stream(3) + [mf.pack_optical_flow(flow_msg(3), 3, version=2)]
        data = b"\x00\xfe" + frames[0] + b"junk" + frames[1] + frames[2][:7] + frames[3]
        parser = mf.MavlinkFlowParser()
        out = []
        for a in range(0, len(data), 11):
            out += parser.feed(data[a:a + 11])
        out += parser.flush()
        self.assertEqual([f.seq for f in out], [0, 1, 3])
        for f in out:
            self.assertEqual(data[f.offset:f.offset + f.size], frames[f.seq])
        # reset drops the buffered bytes, the offsets go on counting every byte fed
        parser = mf.MavlinkFlowParser()
        parser.feed(frames[0][:20])
        parser.reset()
        out = parser.feed(frames[1])
        self.assertEqual([(f.seq, f.offset, f.size) for f in out], [(1, 20, len(frames[1]))])

    def test_truncated_frame_followed_by_good_frames(self):
        frames = stream(4)
        data = frames[0] + frames[1][:20] + frames[2] + frames[3]
        out, parser = parse_all([data])
        self.assertEqual([f.seq for f in out], [0, 2, 3])
        self.assertEqual(parser.stats.seq_gaps, 1)

    def test_truncated_tail_is_held_then_dropped_by_flush(self):
        frames = stream(2)
        parser = mf.MavlinkFlowParser()
        out = parser.feed(frames[0] + frames[1][:-3])
        self.assertEqual(len(out), 1)
        self.assertEqual(parser.buffered, len(frames[1]) - 3)
        self.assertEqual(parser.flush(), [])
        self.assertEqual(parser.stats.truncated, 1)
        self.assertEqual(parser.buffered, 0)

    def test_flush_releases_frames_held_behind_a_false_start(self):
        frames = stream(2)
        parser = mf.MavlinkFlowParser()
        # a false header of OPTICAL_FLOW_RAD (44-byte payload) right before a 34-byte frame
        out = parser.feed(bytes((0xFE, 44, 0, 81, 50, 106)) + frames[0], rx_time=12.5)
        self.assertEqual(out, [])  # still waiting for the claimed 52 bytes
        out = parser.flush()
        self.assertEqual([f.seq for f in out], [0])
        self.assertEqual(out[0].rx_time, 12.5)

    def test_v1_length_must_match_the_id(self):
        m = flow_msg(0)
        body = bytes((34, 0, 81, 50, 100)) + mf.optical_flow_payload(m)  # 34 B: v2 length in v1
        frame = b"\xfe" + body + struct.pack("<H", mf.frame_crc(body, 175))
        out, parser = parse_all([frame + stream(1)[0]])
        self.assertEqual(len(out), 1)
        self.assertGreaterEqual(parser.stats.length_errors, 1)
        self.assertEqual(parser.stats.crc_errors, 0)  # refused on the header, CRC not reached

    def test_v2_unknown_incompat_flags_refused_and_signature_skipped(self):
        v2 = bytearray(mf.pack_optical_flow(flow_msg(0), 0, version=2))
        bad = bytearray(v2)
        bad[2] = 0x02
        signed = bytearray(v2)
        signed[2] = mf.V2_INCOMPAT_SIGNED
        crc = mf.frame_crc(bytes(signed[1:-2]), 175)
        signed[-2:] = struct.pack("<H", crc)
        signed += bytes(range(13))
        out, parser = parse_all([bytes(bad) + bytes(signed) + stream(1, start_seq=1)[0]])
        self.assertEqual(len(out), 2)
        self.assertTrue(out[0].signed)
        self.assertEqual(parser.stats.incompat_errors, 1)

    def test_v2_truncated_payload_is_zero_padded(self):
        m = flow_msg(0, quality=0, sensor_id=0, flow_rate_x=0.0, flow_rate_y=0.0)
        frame = mf.pack_optical_flow(m, 0, version=2)
        self.assertLess(frame[1], 26)
        out, _ = parse_all([frame])
        self.assertEqual(out[0].message, m)

    def test_unknown_id_is_skipped(self):
        body = bytes((4, 0, 81, 50, 77)) + b"\x01\x02\x03\x04"
        junk = b"\xfe" + body + b"\x00\x00"
        out, parser = parse_all([junk + stream(1)[0]])
        self.assertEqual(len(out), 1)
        self.assertEqual(parser.stats.unknown_ids, 1)

    def test_accept_v2_false_ignores_v2(self):
        out, parser = parse_all([stream(1, version=2)[0] + stream(1)[0]],
                                mf.MavlinkFlowParser(accept_v2=False))
        self.assertEqual([f.version for f in out], [1])

    def test_sequence_gaps_count_wrap_and_sources(self):
        seqs = [250, 251, 253, 255, 0, 4]
        data = b"".join(mf.pack_optical_flow(flow_msg(i), s) for i, s in enumerate(seqs))
        data += mf.pack_heartbeat(0, sysid=1)  # another source: its own counter
        out, parser = parse_all([data])
        self.assertEqual([f.lost_before for f in out], [0, 0, 1, 1, 0, 3, 0])
        self.assertEqual(parser.stats.seq_gaps, 5)
        self.assertEqual(parser.stats.gap_events, 3)

    def test_a_gap_is_counted_per_message_id(self):
        # issue 10 item 1: flow seq 2 is lost, then a HEARTBEAT (seq 3): the heartbeat must not
        # absorb the gap, the next OPTICAL_FLOW (seq 4) reports it
        data = (mf.pack_optical_flow(flow_msg(0), 0) + mf.pack_optical_flow(flow_msg(1), 1)
                + mf.pack_heartbeat(3) + mf.pack_optical_flow(flow_msg(3), 4)
                + mf.pack_heartbeat(5) + mf.pack_optical_flow(flow_msg(4), 6))
        out, parser = parse_all([data])
        self.assertEqual([(f.msgid, f.lost_before) for f in out],
                         [(100, 0), (100, 0), (0, 0), (100, 1), (0, 0), (100, 0)])
        self.assertEqual(parser.stats.seq_gaps, 1)  # the link lost one message
        self.assertEqual(parser.stats.gap_events, 1)

    def test_a_repeated_sequence_number_is_no_loss(self):
        # issue 10 item 3: a duplicated frame is not "255 lost"; a stuck counter loses nothing
        for seqs in ([1, 2, 2, 3], [7, 7, 7, 7, 7]):
            data = b"".join(mf.pack_optical_flow(flow_msg(i), s) for i, s in enumerate(seqs))
            out, parser = parse_all([data])
            self.assertEqual([f.lost_before for f in out], [0] * len(seqs))
            self.assertEqual(parser.stats.seq_gaps, 0)
            self.assertEqual(parser.stats.seq_repeats, seqs.count(seqs[1]) - 1)

    def test_buffer_stays_bounded_under_garbage(self):
        parser = mf.MavlinkFlowParser()
        rng = random.Random(1)
        for _ in range(200):
            parser.feed(bytes(rng.choice((0xFE, 0xFD, 26, 100, rng.randrange(256)))
                              for _ in range(512)))
            self.assertLess(parser.buffered, mf.MAX_FRAME_LEN)

    def test_rx_time_is_the_time_of_the_completing_chunk(self):
        frame = stream(1)[0]
        parser = mf.MavlinkFlowParser()
        self.assertEqual(parser.feed(frame[:10], rx_time=1.0), [])
        self.assertEqual(parser.feed(frame[10:], rx_time=2.0)[0].rx_time, 2.0)

    def test_rx_time_of_frames_behind_a_false_start_is_when_they_completed(self):
        # issue 10 item 2: a false OPTICAL_FLOW_RAD header (claims 52 bytes) holds back the
        # frame behind it; the frame completed with the first read, not the one releasing it
        frames = stream(3)
        parser = mf.MavlinkFlowParser()
        false_start = bytes((0xFE, 44, 0, 81, 50, 106))
        self.assertEqual(parser.feed(false_start + frames[0], rx_time=1.0), [])
        out = parser.feed(frames[1][:10], rx_time=2.0)
        out += parser.feed(frames[1][10:] + frames[2], rx_time=3.0)
        self.assertEqual([f.seq for f in out], [0, 1, 2])
        self.assertEqual([f.rx_time for f in out], [1.0, 3.0, 3.0])

    def test_rx_time_of_frames_released_by_flush(self):
        frames = stream(1)
        parser = mf.MavlinkFlowParser()
        parser.feed(bytes((0xFE, 44, 0, 81, 50, 106)) + frames[0], rx_time=1.0)
        self.assertEqual(parser.feed(b"\x00", rx_time=2.0), [])  # 41 of the claimed 52 bytes
        out = parser.flush()
        self.assertEqual([(f.seq, f.rx_time) for f in out], [(0, 1.0)])

    def test_encode_rejects_bad_input(self):
        with self.assertRaises(ValueError):
            mf.encode_frame(77, b"\0", 0)
        with self.assertRaises(ValueError):
            mf.encode_frame(100, b"\0" * 10, 0)
        with self.assertRaises(ValueError):
            mf.encode_frame(0, b"\0" * 9, 0, version=3)


# ---------------------------------------------------------------------------------------------
# Property tests

flow_fields = st.builds(
    mf.OpticalFlow,
    time_usec=st.integers(0, 2**64 - 1),
    flow_comp_m_x=st.floats(-10, 10, width=32),
    flow_comp_m_y=st.floats(-10, 10, width=32),
    ground_distance=st.floats(-1, 5, width=32),
    flow_x=st.integers(-32768, 32767),
    flow_y=st.integers(-32768, 32767),
    sensor_id=st.integers(0, 255),
    quality=st.integers(0, 255),
)

# noise that looks like MAVLink: start bytes, header values, pieces of real frames
noise_byte = st.one_of(st.sampled_from([0xFE, 0xFD, 26, 34, 44, 100, 106, 81, 50, 0, 255]),
                       st.integers(0, 255))


@st.composite
def noisy_stream(draw):
    """(frames sent, {index: offset} of the frames sent whole, the bytes, read boundaries)."""
    n = draw(st.integers(1, 12))
    versions = draw(st.lists(st.sampled_from([1, 2]), min_size=n, max_size=n))
    msgs = draw(st.lists(flow_fields, min_size=n, max_size=n))
    frames = [mf.pack_optical_flow(m, i, version=v) for i, (m, v) in
              enumerate(zip(msgs, versions))]
    data = bytearray()
    clean = {}
    for i, frame in enumerate(frames):
        if draw(st.booleans()):  # noise before this frame
            kind = draw(st.sampled_from(["bytes", "prefix"]))
            if kind == "bytes":
                data += bytes(draw(st.lists(noise_byte, min_size=1, max_size=40)))
            else:  # a cut-off real frame; the bytes after it may complete it again
                other = frames[draw(st.integers(0, n - 1))]
                data += other[:draw(st.integers(1, len(other) - 1))]
        if draw(st.integers(0, 4)) == 0:  # noise inside this frame
            cut = draw(st.integers(1, len(frame) - 1))
            inner = bytes(draw(st.lists(noise_byte, min_size=1, max_size=10)))
            data += frame[:cut] + inner + frame[cut:]
        else:
            clean[i] = len(data)
            data += frame
    if draw(st.booleans()):
        data += bytes(draw(st.lists(noise_byte, max_size=40)))
    cuts = sorted(draw(st.lists(st.integers(0, len(data)), max_size=8)))
    return frames, clean, bytes(data), cuts


def chunks_at(data: bytes, cuts):
    bounds = [0, *cuts, len(data)]
    return [data[a:b] for a, b in zip(bounds[:-1], bounds[1:])]


class PropertyTest(unittest.TestCase):
    """What the parser guarantees for any noise and any read boundaries.

    It takes a frame at the first start byte where a whole CRC-valid frame begins, so noise can
    cost a clean frame only by forming, with the bytes after it, a frame that runs into the
    clean one: a cut-off frame completed by the next frame's start byte (see
    FramingTest.test_cut_off_frame_completed_by_the_next_start_byte_is_a_whole_frame), or, with
    a chance of 2**-16 per plausible header, a CRC collision. Neither is invented: the frame
    returned is in the stream byte for byte, and pymavlink reads it too.
    """

    @settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(noisy_stream())
    def test_noise_costs_a_clean_frame_only_under_a_frame_returned(self, case):
        frames, clean, data, cuts = case
        out, parser = parse_all(chunks_at(data, cuts))
        end = 0
        for f in out:  # in stream order, no overlap, each one a valid frame pymavlink reads
            self.assertGreaterEqual(f.offset, end)
            end = f.offset + f.size
            raw = data[f.offset:end]
            self.assertEqual([(m.get_seq(), bytes(m.get_msgbuf())) for m in pymavlink_frames(raw)],
                             [(f.seq, raw)])
        spans = {(f.offset, f.offset + f.size) for f in out}
        for i, pos in clean.items():
            if (pos, pos + len(frames[i])) not in spans:
                self.assertTrue(any(a < pos < b for a, b in spans),
                                f"clean frame {i} at byte {pos} lost with no frame over it")
        self.assertEqual(parser.stats.frame_bytes + parser.stats.garbage_bytes, len(data))

    @settings(max_examples=200, deadline=None)
    @given(st.binary(max_size=600), st.lists(st.integers(0, 600), max_size=6))
    def test_random_bytes_never_raise(self, data, cuts):
        parser = mf.MavlinkFlowParser()
        for chunk in chunks_at(data, sorted(c for c in cuts if c <= len(data))):
            parser.feed(chunk)
            self.assertLess(parser.buffered, mf.MAX_FRAME_LEN)
        parser.flush()
        s = parser.stats
        self.assertEqual(s.frame_bytes + s.garbage_bytes, len(data))

    @settings(max_examples=150, deadline=None)
    @given(flow_fields, st.integers(0, 255))
    def test_pymavlink_agrees_on_random_fields(self, msg, seq):
        mav = pymavlink_v1()
        ours = mf.pack_optical_flow(msg, seq)
        theirs = mav.parse_buffer(ours)
        self.assertEqual(len(theirs or []), 1)
        t = theirs[0]
        self.assertEqual((t.time_usec, t.flow_x, t.flow_y, t.quality, t.sensor_id, t.get_seq()),
                         (msg.time_usec, msg.flow_x, msg.flow_y, msg.quality, msg.sensor_id, seq))
        self.assertEqual(parse_all([ours])[0][0].message, msg)
