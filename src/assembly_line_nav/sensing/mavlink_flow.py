"""Streaming MAVLink parser and packer for the PX4Flow optic-flow sensor.

Bytes in, frames out: :class:`MavlinkFlowParser` takes whatever a serial read returned (any
split, any amount of garbage) and yields every CRC-valid MAVLink v1 or v2 frame of a message
it knows, decoding OPTICAL_FLOW (id 100) and OPTICAL_FLOW_RAD (id 106). It never raises on bad
input; every byte it cannot use is counted.

How a frame is accepted (the rules the PX4Flow's own driver and pymavlink get wrong):

1. hunt for a start byte (0xFE = v1, 0xFD = v2); bytes skipped are counted as garbage;
2. check the header before waiting for the payload: the message id must be one this link
   carries (:data:`MESSAGE_SPECS`), the length must equal the id's payload length (v1) or lie
   in 1..the id's maximum (v2, whose trailing zero bytes are truncated), v2 incompatibility
   flags other than "signed" are refused;
3. wait, across any number of reads, until the whole claimed frame is buffered;
4. check CRC-16/MCRF4XX over the bytes after the start byte plus the id's CRC_EXTRA;
5. on any failure drop *only the start byte* and search again from the next byte, so a false
   start never swallows the good frames behind it;
6. count sequence gaps per (system id, component id): the sequence number counts every message
   of the link, so a frame's ``lost_before`` is the number of messages lost since the previous
   frame *of the same message id* from that source (a HEARTBEAT right after a lost
   OPTICAL_FLOW does not absorb the gap); a repeated sequence number (a duplicated frame, or a
   sender whose counter never advances) is counted in ``seq_repeats`` and loses nothing;
7. stamp every frame with the ``rx_time`` of the read that delivered its last byte, also when a
   false start in front of it held it back until a later read.

So a frame is taken at the first start byte where a whole CRC-valid frame begins, and noise
can cost a clean frame only by forming, with the bytes after it, a valid frame that runs into
it: a CRC collision (2**-16 per plausible header), or a cut-off frame completed again by the
bytes behind it, e.g. a v2 frame whose last CRC byte is 0xFD cut before that byte and followed
by a v2 frame (pymavlink reads that stream the same way). Each frame carries its ``offset`` in
the stream and its ``size``.

v2 signatures are skipped but not verified (there is no key on this link). Frames of ids not
in :data:`MESSAGE_SPECS` cannot be checked (their CRC_EXTRA is unknown), so their start byte
is treated as a false start: counted in ``unknown_ids`` and their bytes in ``garbage_bytes``.

The packers (:func:`encode_frame`, :func:`pack_optical_flow`, ...) build the frames the
simulated sensor sends and the tests feed in.
"""

from __future__ import annotations

import binascii
import bisect
import math
import struct
from dataclasses import dataclass, field

STX_V1 = 0xFE
STX_V2 = 0xFD
V1_HEADER_LEN = 6  # STX len seq sysid compid msgid
V2_HEADER_LEN = 10  # STX len incompat compat seq sysid compid msgid(3)
CRC_LEN = 2
SIGNATURE_LEN = 13
V2_INCOMPAT_SIGNED = 0x01
MAX_FRAME_LEN = V2_HEADER_LEN + 255 + CRC_LEN + SIGNATURE_LEN

#: PX4Flow identity on the wire (firmware defaults SYS_ID, SYS_COMP_ID).
PX4FLOW_SYSID = 81
PX4FLOW_COMPID = 50

#: The host's identity in the frames it sends (a ground station: MAV_COMP_ID_MISSIONPLANNER).
HOST_SYSID = 255
HOST_COMPID = 190

MSG_ID_HEARTBEAT = 0
MSG_ID_PARAM_REQUEST_READ = 20
MSG_ID_PARAM_REQUEST_LIST = 21
MSG_ID_PARAM_VALUE = 22
MSG_ID_PARAM_SET = 23
MSG_ID_OPTICAL_FLOW = 100
MSG_ID_OPTICAL_FLOW_RAD = 106
MSG_ID_DATA_TRANSMISSION_HANDSHAKE = 130
MSG_ID_ENCAPSULATED_DATA = 131
MSG_ID_DEBUG_VECT = 250
MSG_ID_LOCAL_POSITION_NED = 32
MSG_ID_STATUSTEXT = 253
#: The image stream's messages (USB_SEND_VIDEO): a handshake, then the image in chunks.
IMAGE_MSG_IDS = (MSG_ID_DATA_TRANSMISSION_HANDSHAKE, MSG_ID_ENCAPSULATED_DATA)
#: MAV_PARAM_TYPE_REAL32: the PX4Flow keeps every parameter as a float.
PARAM_TYPE_REAL32 = 9
PARAM_ID_LEN = 16
ENCAPSULATED_DATA_LEN = 253


@dataclass(frozen=True)
class MessageSpec:
    """What the parser must know about one message id to check its frames.

    :ivar base_len: payload bytes without extension fields (the exact v1 length).
    :ivar max_len: payload bytes with extension fields (the largest v2 length).
    """

    msgid: int
    name: str
    crc_extra: int
    base_len: int
    max_len: int


#: Messages a PX4Flow sends on its UART and USB ports, and SYSTEM_TIME that a host may echo.
MESSAGE_SPECS: dict[int, MessageSpec] = {
    spec.msgid: spec
    for spec in (
        MessageSpec(0, "HEARTBEAT", 50, 9, 9),
        MessageSpec(2, "SYSTEM_TIME", 137, 12, 12),
        MessageSpec(20, "PARAM_REQUEST_READ", 214, 20, 20),
        MessageSpec(21, "PARAM_REQUEST_LIST", 159, 2, 2),
        MessageSpec(22, "PARAM_VALUE", 220, 25, 25),
        MessageSpec(23, "PARAM_SET", 168, 23, 23),
        MessageSpec(32, "LOCAL_POSITION_NED", 185, 28, 28),
        MessageSpec(100, "OPTICAL_FLOW", 175, 26, 34),
        MessageSpec(106, "OPTICAL_FLOW_RAD", 138, 44, 44),
        MessageSpec(130, "DATA_TRANSMISSION_HANDSHAKE", 29, 13, 13),
        MessageSpec(131, "ENCAPSULATED_DATA", 223, 255, 255),
        MessageSpec(250, "DEBUG_VECT", 49, 30, 30),
        MessageSpec(253, "STATUSTEXT", 83, 51, 54),
    )
}

# ---------------------------------------------------------------------------------------------
# CRC-16/MCRF4XX (the MAVLink "X.25" checksum): reflected poly 0x1021, init 0xFFFF, no xorout.
# A reflected CRC equals the bit-reversed plain CRC of the bit-reversed bytes, which lets
# binascii.crc_hqx (plain CRC-CCITT, in C) do the work: about 20x faster than a Python loop.


def _reverse_bits(value: int, width: int) -> int:
    out = 0
    for _ in range(width):
        out = (out << 1) | (value & 1)
        value >>= 1
    return out


_BYTE_REVERSED = bytes(_reverse_bits(b, 8) for b in range(256))


def crc16_mcrf4xx(data: bytes | bytearray | memoryview, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX of ``data``, continuing from ``crc`` (0xFFFF starts a new one).

    :return: the 16-bit CRC; ``crc16_mcrf4xx(b"123456789") == 0x6F91``.
    """
    plain = binascii.crc_hqx(bytes(data).translate(_BYTE_REVERSED), _BYTE_REVERSED[crc >> 8]
                             | (_BYTE_REVERSED[crc & 0xFF] << 8))
    return _BYTE_REVERSED[plain >> 8] | (_BYTE_REVERSED[plain & 0xFF] << 8)


def frame_crc(header_and_payload: bytes | bytearray | memoryview, crc_extra: int) -> int:
    """MAVLink frame checksum: CRC over the bytes after STX through the payload, then CRC_EXTRA."""
    return crc16_mcrf4xx(bytes(header_and_payload) + bytes((crc_extra,)))


# ---------------------------------------------------------------------------------------------
# Decoded messages


_OPTICAL_FLOW_BASE = struct.Struct("<QfffhhBB")
_OPTICAL_FLOW_EXT = struct.Struct("<ff")
_OPTICAL_FLOW_RAD = struct.Struct("<QIfffffIfhBB")
_HEARTBEAT = struct.Struct("<IBBBBB")
_PARAM_VALUE = struct.Struct("<fHH16sB")
_PARAM_SET = struct.Struct("<fBB16sB")
_PARAM_REQUEST_READ = struct.Struct("<hBB16s")
_PARAM_REQUEST_LIST = struct.Struct("<BB")
_HANDSHAKE = struct.Struct("<IHHHBBB")
_ENCAPSULATED_SEQ = struct.Struct("<H")
_DEBUG_VECT = struct.Struct("<Qfff10s")
_LOCAL_POSITION_NED = struct.Struct("<Iffffff")
_STATUSTEXT = struct.Struct("<B50s")


@dataclass(frozen=True)
class OpticalFlow:
    """OPTICAL_FLOW (id 100) in the sensor's units.

    ``flow_x``/``flow_y`` are deci-pixels summed since the previous OPTICAL_FLOW the sensor
    sent; ``flow_comp_m_*`` are the sensor's sonar-scaled velocities (m/s, not used here);
    ``ground_distance`` is the sonar (m, <= 0 means unknown). ``flow_rate_*`` (rad/s) exist in
    v2 frames only and are NaN in v1 frames.
    """

    time_usec: int
    flow_comp_m_x: float
    flow_comp_m_y: float
    ground_distance: float
    flow_x: int
    flow_y: int
    sensor_id: int
    quality: int
    flow_rate_x: float = math.nan
    flow_rate_y: float = math.nan


@dataclass(frozen=True)
class OpticalFlowRad:
    """OPTICAL_FLOW_RAD (id 106): flow integrated over ``integration_time_us``, in radians."""

    time_usec: int
    integration_time_us: int
    integrated_x: float
    integrated_y: float
    integrated_xgyro: float
    integrated_ygyro: float
    integrated_zgyro: float
    time_delta_distance_us: int
    distance: float
    temperature: int
    sensor_id: int
    quality: int


@dataclass(frozen=True)
class Heartbeat:
    """HEARTBEAT (id 0); the PX4Flow sends one per second."""

    custom_mode: int
    type: int
    autopilot: int
    base_mode: int
    system_status: int
    mavlink_version: int


@dataclass(frozen=True)
class ParamValue:
    """PARAM_VALUE (id 22): one parameter's value, the answer to PARAM_SET, PARAM_REQUEST_READ
    and (one per parameter) PARAM_REQUEST_LIST."""

    param_id: str
    param_value: float
    param_type: int
    param_count: int
    param_index: int


@dataclass(frozen=True)
class ParamSet:
    """PARAM_SET (id 23), host to sensor."""

    target_system: int
    target_component: int
    param_id: str
    param_value: float
    param_type: int = PARAM_TYPE_REAL32


@dataclass(frozen=True)
class ParamRequestRead:
    """PARAM_REQUEST_READ (id 20), host to sensor: by ``param_index``, or by name when the
    index is -1. ``param_id_raw`` keeps the 16 bytes as sent (the PX4Flow firmware looks at
    the first byte)."""

    target_system: int
    target_component: int
    param_id: str
    param_index: int
    param_id_raw: bytes = b""


@dataclass(frozen=True)
class ParamRequestList:
    """PARAM_REQUEST_LIST (id 21), host to sensor."""

    target_system: int
    target_component: int


@dataclass(frozen=True)
class DataTransmissionHandshake:
    """DATA_TRANSMISSION_HANDSHAKE (id 130): announces an image of ``size`` bytes in
    ``packets`` ENCAPSULATED_DATA frames of ``payload`` bytes each."""

    type: int
    size: int
    width: int
    height: int
    packets: int
    payload: int
    jpg_quality: int


@dataclass(frozen=True)
class EncapsulatedData:
    """ENCAPSULATED_DATA (id 131): chunk ``seqnr`` of the image announced last."""

    seqnr: int
    data: bytes


def param_id_bytes(name: str) -> bytes:
    """A parameter name as the 16-byte ``param_id`` field (NUL-padded, not NUL-terminated at
    16 characters); ValueError for a longer or non-ASCII name."""
    raw = name.encode("ascii")
    if not raw or len(raw) > PARAM_ID_LEN:
        raise ValueError(f"a parameter name has 1..{PARAM_ID_LEN} ASCII characters, got {name!r}")
    return raw.ljust(PARAM_ID_LEN, b"\0")


def param_id_str(raw: bytes) -> str:
    """The name in a 16-byte ``param_id`` field (up to the first NUL)."""
    return raw.split(b"\0", 1)[0].decode("ascii", errors="replace")


def _decode_param(msgid: int, payload: bytes):
    if msgid == MSG_ID_PARAM_VALUE:
        value, count, index, raw, ptype = _PARAM_VALUE.unpack_from(payload, 0)
        return ParamValue(param_id_str(raw), value, ptype, count, index)
    if msgid == MSG_ID_PARAM_SET:
        value, system, component, raw, ptype = _PARAM_SET.unpack_from(payload, 0)
        return ParamSet(system, component, param_id_str(raw), value, ptype)
    if msgid == MSG_ID_PARAM_REQUEST_READ:
        index, system, component, raw = _PARAM_REQUEST_READ.unpack_from(payload, 0)
        return ParamRequestRead(system, component, param_id_str(raw), index, raw)
    if msgid == MSG_ID_PARAM_REQUEST_LIST:
        return ParamRequestList(*_PARAM_REQUEST_LIST.unpack_from(payload, 0))
    return None


def _decode_image(msgid: int, payload: bytes):
    if msgid == MSG_ID_DATA_TRANSMISSION_HANDSHAKE:
        size, width, height, packets, kind, chunk, quality = _HANDSHAKE.unpack_from(payload, 0)
        return DataTransmissionHandshake(kind, size, width, height, packets, chunk, quality)
    if msgid == MSG_ID_ENCAPSULATED_DATA:
        return EncapsulatedData(_ENCAPSULATED_SEQ.unpack_from(payload, 0)[0],
                                bytes(payload[2:2 + ENCAPSULATED_DATA_LEN]))
    return None


@dataclass(frozen=True)
class MavlinkFrame:
    """One CRC-valid frame.

    :ivar version: 1 or 2.
    :ivar payload: the payload, zero-padded to the id's full length for v2 frames.
    :ivar rx_time: the receive time passed to :meth:`MavlinkFlowParser.feed` with the chunk
        that held the frame's last byte (the host time its last byte arrived), or None.
    :ivar lost_before: messages missing from this (sysid, compid) since its previous frame of
        the same message id, from the sequence numbers (0 = none lost, a repeated sequence
        number, or the first frame of this id from that source).
    :ivar message: the decoded message for ids 0, 20-23, 100, 106, 130, 131; None for other
        known ids.
    :ivar offset: position of the frame's start byte in the stream, counted over every byte
        passed to :meth:`MavlinkFlowParser.feed` since the parser was made (also across
        :meth:`MavlinkFlowParser.reset`).
    :ivar size: the frame's bytes on the wire (header, payload as sent, CRC, signature), so the
        frame is ``stream[offset:offset + size]``.
    """

    version: int
    seq: int
    sysid: int
    compid: int
    msgid: int
    payload: bytes
    rx_time: float | None
    lost_before: int
    signed: bool = False
    message: object = None
    offset: int = 0
    size: int = 0


def decode_payload(msgid: int, payload: bytes, version: int):
    """Decode a full-length payload of id 0, 20-23, 100, 106, 130 or 131; None for any other
    id."""
    if msgid == MSG_ID_OPTICAL_FLOW:
        base = _OPTICAL_FLOW_BASE.unpack_from(payload, 0)
        if version == 2 and len(payload) >= _OPTICAL_FLOW_BASE.size + _OPTICAL_FLOW_EXT.size:
            ext = _OPTICAL_FLOW_EXT.unpack_from(payload, _OPTICAL_FLOW_BASE.size)
        else:
            ext = (math.nan, math.nan)
        return OpticalFlow(*base, *ext)
    if msgid == MSG_ID_OPTICAL_FLOW_RAD:
        return OpticalFlowRad(*_OPTICAL_FLOW_RAD.unpack_from(payload, 0))
    if msgid == MSG_ID_HEARTBEAT:
        return Heartbeat(*_HEARTBEAT.unpack_from(payload, 0))
    if msgid in IMAGE_MSG_IDS:
        return _decode_image(msgid, payload)
    return _decode_param(msgid, payload)


# ---------------------------------------------------------------------------------------------
# Parser


@dataclass
class ParserStats:
    """Counters of a :class:`MavlinkFlowParser`; every input byte ends up in exactly one of
    ``frame_bytes``, ``garbage_bytes`` or the still-buffered tail.

    :ivar frames_ok: CRC-valid frames returned.
    :ivar garbage_bytes: bytes skipped while hunting for a valid frame (including the start
        byte of every rejected candidate).
    :ivar crc_errors: candidates with a good header whose checksum failed.
    :ivar length_errors: candidates of a known id whose length does not fit that id.
    :ivar unknown_ids: start bytes followed by an id this link does not carry.
    :ivar incompat_errors: v2 candidates with unsupported incompatibility flags.
    :ivar truncated: candidates cut off by :meth:`MavlinkFlowParser.flush`.
    :ivar seq_gaps: messages lost according to the sequence numbers.
    :ivar gap_events: frames preceded by at least one lost message.
    :ivar seq_repeats: frames whose sequence number repeats the previous one of their source
        (duplicates, or a sender whose counter does not advance).
    """

    bytes_in: int = 0
    frame_bytes: int = 0
    frames_ok: int = 0
    garbage_bytes: int = 0
    crc_errors: int = 0
    length_errors: int = 0
    unknown_ids: int = 0
    incompat_errors: int = 0
    truncated: int = 0
    seq_gaps: int = 0
    gap_events: int = 0
    seq_repeats: int = 0
    frames_by_id: dict[int, int] = field(default_factory=dict)


class MavlinkFlowParser:
    """Incremental MAVLink v1/v2 parser for the PX4Flow link (see the module docstring).

    Buffers at most one incomplete frame (< :data:`MAX_FRAME_LEN` bytes) between calls.

    :param accept_v2: also accept v2 frames (0xFD); the PX4Flow firmware sends v1 only.
    """

    def __init__(self, accept_v2: bool = True):
        self.accept_v2 = accept_v2
        self.stats = ParserStats()
        self._buf = bytearray()
        self._last_seq: dict[tuple[int, int], int] = {}
        # messages lost per source so far, and that total at the last frame of each id
        self._lost_total: dict[tuple[int, int], int] = {}
        self._lost_mark: dict[tuple[int, int, int], int] = {}
        # arrival of the buffered bytes: stream offset just past each chunk, and its rx_time
        self._buf_offset = 0
        self._chunk_ends: list[int] = []
        self._chunk_times: list[float | None] = []
        self._last_rx_time: float | None = None

    def reset(self) -> None:
        """Forget buffered bytes and sequence history (after a reconnect); keeps the counters."""
        self._buf_offset += len(self._buf)
        self._buf.clear()
        self._chunk_ends.clear()
        self._chunk_times.clear()
        self._last_seq.clear()
        self._lost_total.clear()
        self._lost_mark.clear()

    @property
    def buffered(self) -> int:
        """Bytes held back waiting for the rest of a candidate frame."""
        return len(self._buf)

    def feed(self, data: bytes | bytearray | memoryview, rx_time: float | None = None
             ) -> list[MavlinkFrame]:
        """Add received bytes; return the frames they complete, in stream order.

        :param data: the bytes of one read, any length, split anywhere.
        :param rx_time: host time the bytes arrived (s), copied into the frames.
        """
        self.stats.bytes_in += len(data)
        self._last_rx_time = rx_time
        if data:
            self._buf += data
            self._chunk_ends.append(self._buf_offset + len(self._buf))
            self._chunk_times.append(rx_time)
        return self._parse(final=False)

    def flush(self) -> list[MavlinkFrame]:
        """Resolve the buffered tail as if no more bytes will come (end of stream, link idle).

        A candidate still waiting for its bytes is counted as truncated and dropped, and the
        bytes behind it are searched again, so a false start near the end of a stream cannot
        hold back a good frame. Incomplete headers left at the end count as garbage. The frames
        released carry the ``rx_time`` of the :meth:`feed` that delivered their last byte.
        """
        frames = self._parse(final=True)
        self.stats.garbage_bytes += len(self._buf)
        self._consume(len(self._buf))
        return frames

    def _rx_time_of(self, end: int) -> float | None:
        """rx_time of the chunk that delivered buffer byte ``end - 1``."""
        i = bisect.bisect_left(self._chunk_ends, self._buf_offset + end)
        return self._chunk_times[i] if i < len(self._chunk_times) else self._last_rx_time

    def _consume(self, count: int) -> None:
        """Drop ``count`` bytes from the front of the buffer, and the chunks they end."""
        del self._buf[:count]
        self._buf_offset += count
        done = bisect.bisect_right(self._chunk_ends, self._buf_offset)
        del self._chunk_ends[:done]
        del self._chunk_times[:done]

    def _reject(self, pos: int) -> int:
        self.stats.garbage_bytes += 1
        return pos + 1

    def _parse(self, final: bool) -> list[MavlinkFrame]:
        buf = self._buf
        stats = self.stats
        n = len(buf)
        pos = 0
        out: list[MavlinkFrame] = []
        while pos < n:
            i1 = buf.find(STX_V1, pos)
            i2 = buf.find(STX_V2, pos) if self.accept_v2 else -1
            if i1 < 0 and i2 < 0:
                stats.garbage_bytes += n - pos
                pos = n
                break
            start = i1 if i2 < 0 or (0 <= i1 < i2) else i2
            stats.garbage_bytes += start - pos
            pos = start
            v2 = buf[pos] == STX_V2
            header_len = V2_HEADER_LEN if v2 else V1_HEADER_LEN
            if n - pos < header_len:
                if final:
                    pos = self._reject(pos)
                    continue
                break
            header = self._header(pos, v2)
            if header is None:
                pos = self._reject(pos)
                continue
            spec, length, signed = header
            total = header_len + length + CRC_LEN + (SIGNATURE_LEN if signed else 0)
            if n - pos < total:
                if final:
                    stats.truncated += 1
                    pos = self._reject(pos)
                    continue
                break
            crc_end = pos + header_len + length
            received = buf[crc_end] | (buf[crc_end + 1] << 8)
            if frame_crc(buf[pos + 1:crc_end], spec.crc_extra) != received:
                stats.crc_errors += 1
                pos = self._reject(pos)
                continue
            out.append(self._frame(pos, header_len, crc_end, total, spec, v2, signed))
            stats.frames_ok += 1
            stats.frame_bytes += total
            stats.frames_by_id[spec.msgid] = stats.frames_by_id.get(spec.msgid, 0) + 1
            pos += total
        self._consume(pos)
        return out

    def _header(self, pos: int, v2: bool) -> tuple[MessageSpec, int, bool] | None:
        """(spec, payload length, signed) of the header at ``buf[pos]``, or None (counted)."""
        buf, stats = self._buf, self.stats
        length = buf[pos + 1]
        incompat = buf[pos + 2] if v2 else 0
        if incompat & ~V2_INCOMPAT_SIGNED:
            stats.incompat_errors += 1
            return None
        msgid = buf[pos + 7] | (buf[pos + 8] << 8) | (buf[pos + 9] << 16) if v2 else buf[pos + 5]
        spec = MESSAGE_SPECS.get(msgid)
        if spec is None:
            stats.unknown_ids += 1
            return None
        if (v2 and not 1 <= length <= spec.max_len) or (not v2 and length != spec.base_len):
            stats.length_errors += 1
            return None
        return spec, length, bool(incompat & V2_INCOMPAT_SIGNED)

    def _frame(self, pos: int, header_len: int, crc_end: int, total: int, spec: MessageSpec,
               v2: bool, signed: bool) -> MavlinkFrame:
        """The checked frame at ``buf[pos:pos + total]``, decoded, gap counted and stamped."""
        buf = self._buf
        payload = bytes(buf[pos + header_len:crc_end])
        if v2:
            seq, sysid, compid = buf[pos + 4], buf[pos + 5], buf[pos + 6]
            if len(payload) < spec.max_len:
                payload += bytes(spec.max_len - len(payload))
        else:
            seq, sysid, compid = buf[pos + 2], buf[pos + 3], buf[pos + 4]
        lost = self._count_gap(sysid, compid, spec.msgid, seq)
        version = 2 if v2 else 1
        return MavlinkFrame(version, seq, sysid, compid, spec.msgid, payload,
                            self._rx_time_of(pos + total), lost, signed,
                            decode_payload(spec.msgid, payload, version),
                            self._buf_offset + pos, total)

    def _count_gap(self, sysid: int, compid: int, msgid: int, seq: int) -> int:
        """Messages of the source lost since its previous frame of ``msgid``."""
        key = (sysid, compid)
        last = self._last_seq.get(key)
        self._last_seq[key] = seq
        total = self._lost_total.get(key, 0)
        if last is not None and seq == last:
            self.stats.seq_repeats += 1
        elif last is not None:
            lost = (seq - last - 1) & 0xFF
            if lost:
                self.stats.seq_gaps += lost
                self.stats.gap_events += 1
                total += lost
                self._lost_total[key] = total
        mark = self._lost_mark.get((sysid, compid, msgid), total)
        self._lost_mark[(sysid, compid, msgid)] = total
        return total - mark


# ---------------------------------------------------------------------------------------------
# Packers


def encode_frame(msgid: int, payload: bytes, seq: int, sysid: int = PX4FLOW_SYSID,
                 compid: int = PX4FLOW_COMPID, version: int = 1) -> bytes:
    """Wrap a full-length payload (extensions included) in a v1 or v2 frame.

    v1 frames carry the base fields only; v2 frames drop trailing zero bytes of the payload
    (keeping at least one), as the MAVLink v2 serializer does. No v2 signature is added.

    :raises ValueError: for an id not in :data:`MESSAGE_SPECS`, a payload of the wrong length
        or an unknown version.
    """
    spec = MESSAGE_SPECS.get(msgid)
    if spec is None:
        raise ValueError(f"message id {msgid} is not in MESSAGE_SPECS")
    if len(payload) not in (spec.base_len, spec.max_len):
        raise ValueError(f"{spec.name} payload must be {spec.base_len} or {spec.max_len} bytes, "
                         f"got {len(payload)}")
    seq &= 0xFF
    if version == 1:
        body = bytes((spec.base_len, seq, sysid, compid, msgid)) + payload[:spec.base_len]
        stx = STX_V1
    elif version == 2:
        payload = payload.ljust(spec.max_len, b"\0").rstrip(b"\0") or b"\0"
        body = bytes((len(payload), 0, 0, seq, sysid, compid, msgid & 0xFF, (msgid >> 8) & 0xFF,
                      msgid >> 16)) + payload
        stx = STX_V2
    else:
        raise ValueError(f"MAVLink version must be 1 or 2, got {version}")
    crc = frame_crc(body, spec.crc_extra)
    return bytes((stx,)) + body + struct.pack("<H", crc)


def optical_flow_payload(msg: OpticalFlow) -> bytes:
    """Full 34-byte OPTICAL_FLOW payload; NaN extension fields are sent as 0."""
    ext_x = 0.0 if math.isnan(msg.flow_rate_x) else msg.flow_rate_x
    ext_y = 0.0 if math.isnan(msg.flow_rate_y) else msg.flow_rate_y
    return _OPTICAL_FLOW_BASE.pack(msg.time_usec, msg.flow_comp_m_x, msg.flow_comp_m_y,
                                   msg.ground_distance, msg.flow_x, msg.flow_y, msg.sensor_id,
                                   msg.quality) + _OPTICAL_FLOW_EXT.pack(ext_x, ext_y)


def pack_optical_flow(msg: OpticalFlow, seq: int, sysid: int = PX4FLOW_SYSID,
                      compid: int = PX4FLOW_COMPID, version: int = 1) -> bytes:
    """One OPTICAL_FLOW frame (34 bytes in v1)."""
    return encode_frame(MSG_ID_OPTICAL_FLOW, optical_flow_payload(msg), seq, sysid, compid,
                        version)


def pack_optical_flow_rad(msg: OpticalFlowRad, seq: int, sysid: int = PX4FLOW_SYSID,
                          compid: int = PX4FLOW_COMPID, version: int = 1) -> bytes:
    """One OPTICAL_FLOW_RAD frame (52 bytes in v1)."""
    payload = _OPTICAL_FLOW_RAD.pack(
        msg.time_usec, msg.integration_time_us, msg.integrated_x, msg.integrated_y,
        msg.integrated_xgyro, msg.integrated_ygyro, msg.integrated_zgyro,
        msg.time_delta_distance_us, msg.distance, msg.temperature, msg.sensor_id, msg.quality)
    return encode_frame(MSG_ID_OPTICAL_FLOW_RAD, payload, seq, sysid, compid, version)


def pack_heartbeat(seq: int, sysid: int = PX4FLOW_SYSID, compid: int = PX4FLOW_COMPID,
                   version: int = 1) -> bytes:
    """A HEARTBEAT as the PX4Flow sends it (type generic, autopilot generic, active)."""
    payload = _HEARTBEAT.pack(0, 0, 0, 0, 4, 3)
    return encode_frame(MSG_ID_HEARTBEAT, payload, seq, sysid, compid, version)


def pack_param_set(name: str, value: float, seq: int, target_system: int = PX4FLOW_SYSID,
                   target_component: int = PX4FLOW_COMPID, sysid: int = HOST_SYSID,
                   compid: int = HOST_COMPID) -> bytes:
    """PARAM_SET of a float parameter (v1), host to sensor."""
    payload = _PARAM_SET.pack(value, target_system, target_component, param_id_bytes(name),
                              PARAM_TYPE_REAL32)
    return encode_frame(MSG_ID_PARAM_SET, payload, seq, sysid, compid)


def pack_param_request_read(seq: int, name: str = "", index: int = -1,
                            target_system: int = PX4FLOW_SYSID,
                            target_component: int = PX4FLOW_COMPID, sysid: int = HOST_SYSID,
                            compid: int = HOST_COMPID) -> bytes:
    """PARAM_REQUEST_READ (v1) by name (``index`` -1) or by index (``name`` empty)."""
    raw = param_id_bytes(name) if name else bytes(PARAM_ID_LEN)
    payload = _PARAM_REQUEST_READ.pack(index, target_system, target_component, raw)
    return encode_frame(MSG_ID_PARAM_REQUEST_READ, payload, seq, sysid, compid)


def pack_param_request_list(seq: int, target_system: int = PX4FLOW_SYSID,
                            target_component: int = PX4FLOW_COMPID, sysid: int = HOST_SYSID,
                            compid: int = HOST_COMPID) -> bytes:
    """PARAM_REQUEST_LIST (v1), host to sensor."""
    payload = _PARAM_REQUEST_LIST.pack(target_system, target_component)
    return encode_frame(MSG_ID_PARAM_REQUEST_LIST, payload, seq, sysid, compid)


def pack_param_value(name: str, value: float, count: int, index: int, seq: int,
                     sysid: int = PX4FLOW_SYSID, compid: int = PX4FLOW_COMPID) -> bytes:
    """PARAM_VALUE (v1) as the PX4Flow sends it (type REAL32)."""
    payload = _PARAM_VALUE.pack(value, count, index, param_id_bytes(name), PARAM_TYPE_REAL32)
    return encode_frame(MSG_ID_PARAM_VALUE, payload, seq, sysid, compid)


def pack_handshake(msg: DataTransmissionHandshake, seq: int, sysid: int = PX4FLOW_SYSID,
                   compid: int = PX4FLOW_COMPID) -> bytes:
    """DATA_TRANSMISSION_HANDSHAKE (v1)."""
    payload = _HANDSHAKE.pack(msg.size, msg.width, msg.height, msg.packets, msg.type,
                              msg.payload, msg.jpg_quality)
    return encode_frame(MSG_ID_DATA_TRANSMISSION_HANDSHAKE, payload, seq, sysid, compid)


def pack_encapsulated_data(seqnr: int, data: bytes, seq: int, sysid: int = PX4FLOW_SYSID,
                           compid: int = PX4FLOW_COMPID) -> bytes:
    """ENCAPSULATED_DATA (v1): ``data`` zero-padded (or cut) to 253 bytes."""
    chunk = bytes(data[:ENCAPSULATED_DATA_LEN]).ljust(ENCAPSULATED_DATA_LEN, b"\0")
    return encode_frame(MSG_ID_ENCAPSULATED_DATA, _ENCAPSULATED_SEQ.pack(seqnr) + chunk, seq,
                        sysid, compid)


def pack_debug_vect(name: str, time_usec: int, xyz, seq: int, sysid: int = PX4FLOW_SYSID,
                    compid: int = PX4FLOW_COMPID) -> bytes:
    """DEBUG_VECT (v1), e.g. the firmware's "GYRO" rates."""
    payload = _DEBUG_VECT.pack(time_usec, float(xyz[0]), float(xyz[1]), float(xyz[2]),
                               name.encode("ascii")[:10])
    return encode_frame(MSG_ID_DEBUG_VECT, payload, seq, sysid, compid)


def pack_local_position_ned(time_boot_ms: int, position, velocity, seq: int,
                            sysid: int = PX4FLOW_SYSID, compid: int = PX4FLOW_COMPID) -> bytes:
    """LOCAL_POSITION_NED (v1), the firmware's rough position estimate (SYS_SEND_LPOS)."""
    payload = _LOCAL_POSITION_NED.pack(time_boot_ms & 0xFFFFFFFF, *map(float, position),
                                       *map(float, velocity))
    return encode_frame(MSG_ID_LOCAL_POSITION_NED, payload, seq, sysid, compid)


def pack_statustext(text: str, seq: int, severity: int = 0, sysid: int = PX4FLOW_SYSID,
                    compid: int = PX4FLOW_COMPID) -> bytes:
    """STATUSTEXT (v1), the firmware's debug messages."""
    payload = _STATUSTEXT.pack(severity, text.encode("ascii", errors="replace")[:50])
    return encode_frame(MSG_ID_STATUSTEXT, payload, seq, sysid, compid)
