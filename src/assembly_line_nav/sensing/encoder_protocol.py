"""Line protocol of the ground-truth encoder (firmware/ground_truth_encoder) and the surface
speed computed from it on the host.

The Arduino counts a quadrature encoder on a free wheel riding on the treadmill and sends, at a
fixed rate, one ASCII line per sample::

    $ENC,<seq>,<device_time_us>,<ticks>*<crc>\\r\\n      e.g. $ENC,17,3400123,-2051*5D1A

* ``seq``: sample counter, 0..65535, wraps;
* ``device_time_us``: the Arduino's ``micros()`` when the count was latched, 0..2^32-1, wraps
  (every 71.6 min);
* ``ticks``: cumulative signed quadrature count (every edge of both channels), int32, wraps;
* ``crc``: CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF; avr-libc ``_crc_xmodem_update``) of
  the characters between ``$`` and ``*``, four upper-case hex digits.

After a reset the firmware sends ``$BOOT,<protocol_version>*<crc>`` once. Because the count is
cumulative, lost lines cost resolution, never distance; the host differentiates counts over
device time, so the serial latency does not enter the speed either.
"""

from __future__ import annotations

import binascii
import math
from collections import deque
from dataclasses import dataclass

PROTOCOL_VERSION = 1
MAX_LINE_LEN = 64
SEQ_MODULUS = 1 << 16
TIME_MODULUS = 1 << 32
TICKS_MODULUS = 1 << 32


def line_crc(body: bytes) -> int:
    """CRC-16/CCITT-FALSE of the line body (the bytes between ``$`` and ``*``)."""
    return binascii.crc_hqx(body, 0xFFFF)


def format_sample_line(seq: int, device_time_us: int, ticks: int) -> bytes:
    """A sample line as the firmware sends it (values are wrapped to their wire ranges)."""
    ticks32 = ((ticks + (1 << 31)) % TICKS_MODULUS) - (1 << 31)
    body = f"ENC,{seq % SEQ_MODULUS},{device_time_us % TIME_MODULUS},{ticks32}".encode("ascii")
    return b"$" + body + f"*{line_crc(body):04X}\r\n".encode("ascii")


def format_boot_line(version: int = PROTOCOL_VERSION) -> bytes:
    """The line the firmware sends once after a reset."""
    body = f"BOOT,{version}".encode("ascii")
    return b"$" + body + f"*{line_crc(body):04X}\r\n".encode("ascii")


@dataclass(frozen=True)
class EncoderSample:
    """One sample line. ``rx_time`` is the host time passed to :meth:`EncoderLineParser.feed`."""

    seq: int
    device_time_us: int
    ticks: int
    rx_time: float | None


@dataclass(frozen=True)
class EncoderBoot:
    """The device announced a reset."""

    version: int
    rx_time: float | None


@dataclass
class LineStats:
    """Counters of an :class:`EncoderLineParser`."""

    lines_ok: int = 0
    boots: int = 0
    checksum_errors: int = 0
    malformed_lines: int = 0
    overlong_lines: int = 0
    garbage_bytes: int = 0
    seq_gaps: int = 0
    seq_repeats: int = 0


class EncoderLineParser:
    """Bytes in, :class:`EncoderSample` / :class:`EncoderBoot` out; never raises on bad input.

    Bytes before a ``$`` are garbage; a line longer than :data:`MAX_LINE_LEN` is dropped; a line
    with a bad checksum or bad fields is counted and dropped. Sequence gaps are counted; a
    repeated sequence number (a duplicated line) is counted as a repeat, not as a gap.
    """

    def __init__(self):
        self.stats = LineStats()
        self._buf = bytearray()
        self._last_seq: int | None = None

    def reset(self) -> None:
        """Forget the partial line and the sequence history (after a reconnect)."""
        self._buf.clear()
        self._last_seq = None

    def feed(self, data: bytes, rx_time: float | None = None
             ) -> list[EncoderSample | EncoderBoot]:
        self._buf += data
        out: list[EncoderSample | EncoderBoot] = []
        while True:
            start = self._buf.find(b"$")
            if start < 0:
                self.stats.garbage_bytes += len(self._buf)
                self._buf.clear()
                break
            if start:
                self.stats.garbage_bytes += start
                del self._buf[:start]
            end = self._buf.find(b"\n")
            nxt = self._buf.find(b"$", 1)
            if nxt >= 0 and (end < 0 or nxt < end):
                # a new line started before this one ended: this one was cut off
                self.stats.malformed_lines += 1
                del self._buf[:nxt]
                continue
            if end < 0:
                if len(self._buf) > MAX_LINE_LEN:
                    self.stats.overlong_lines += 1
                    self._buf.clear()
                break
            line = bytes(self._buf[:end + 1])
            del self._buf[:end + 1]
            if len(line) > MAX_LINE_LEN:
                self.stats.overlong_lines += 1
                continue
            item = self._parse_line(line.rstrip(b"\r\n"), rx_time)
            if item is not None:
                out.append(item)
        return out

    def _parse_line(self, line: bytes, rx_time: float | None):
        star = line.rfind(b"*")
        if star < 0 or len(line) - star != 5:
            self.stats.malformed_lines += 1
            return None
        body = line[1:star]
        try:
            received = int(line[star + 1:], 16)
        except ValueError:
            self.stats.malformed_lines += 1
            return None
        if line_crc(body) != received:
            self.stats.checksum_errors += 1
            return None
        fields = body.split(b",")
        try:
            if fields[0] == b"ENC" and len(fields) == 4:
                seq, t_us, ticks = (int(f) for f in fields[1:])
                if not (0 <= seq < SEQ_MODULUS and 0 <= t_us < TIME_MODULUS
                        and -(1 << 31) <= ticks < (1 << 31)):
                    raise ValueError("field out of range")
            elif fields[0] == b"BOOT" and len(fields) == 2:
                self.stats.boots += 1
                self._last_seq = None
                return EncoderBoot(int(fields[1]), rx_time)
            else:
                raise ValueError("unknown line type")
        except ValueError:
            self.stats.malformed_lines += 1
            return None
        if self._last_seq is not None and seq == self._last_seq:
            self.stats.seq_repeats += 1   # a duplicated line loses nothing (not 65535 lines)
        elif self._last_seq is not None:
            self.stats.seq_gaps += (seq - self._last_seq - 1) % SEQ_MODULUS
        self._last_seq = seq
        self.stats.lines_ok += 1
        return EncoderSample(seq, t_us, ticks, rx_time)


@dataclass(frozen=True)
class SurfaceSpeed:
    """Surface speed over the last window.

    :ivar speed_mps: signed speed along the belt (m/s).
    :ivar window_s: device time the speed is averaged over (s); the value is centred
        ``window_s / 2`` before the newest sample.
    :ivar resolution_mps: speed of one tick over that window (m/s).
    """

    speed_mps: float
    window_s: float
    resolution_mps: float
    rx_time: float | None


class SurfaceSpeedEstimator:
    """Differentiates the cumulative count over device time, handling every wrap and reset.

    :param ticks_per_rev: counts per wheel revolution as the firmware counts them (x4
        quadrature decoding: four times the encoder's lines per revolution), > 0.
    :param wheel_radius_m: radius of the measuring wheel, > 0.
    :param window_s: average over at least this much device time (the oldest sample kept is
        the newest one at least this old), > 0.
    :param max_sample_gap_s: a gap in device time longer than this (or time going backwards,
        i.e. a device reset) restarts the estimate, > 0.
    :param direction: +1 or -1, so that positive speed means the belt's forward direction.
    """

    def __init__(self, ticks_per_rev: float, wheel_radius_m: float, window_s: float = 0.1,
                 max_sample_gap_s: float = 0.5, direction: int = 1):
        if not (ticks_per_rev > 0 and math.isfinite(ticks_per_rev)):
            raise ValueError(f"ticks_per_rev must be > 0, got {ticks_per_rev}")
        if not (wheel_radius_m > 0 and math.isfinite(wheel_radius_m)):
            raise ValueError(f"wheel_radius_m must be > 0, got {wheel_radius_m}")
        if not window_s > 0:
            raise ValueError(f"window_s must be > 0, got {window_s}")
        if not max_sample_gap_s > 0:
            raise ValueError(f"max_sample_gap_s must be > 0, got {max_sample_gap_s}")
        if direction not in (1, -1):
            raise ValueError(f"direction must be 1 or -1, got {direction}")
        self.metres_per_tick = direction * 2.0 * math.pi * wheel_radius_m / ticks_per_rev
        self.window_s = window_s
        self.max_sample_gap_s = max_sample_gap_s
        self.resets = 0
        self._window_us = round(window_s * 1e6)
        self._history: deque[tuple[int, int]] = deque()  # (unwrapped device us, ticks)
        self._last: EncoderSample | None = None
        self._time_us = 0
        self._ticks = 0

    def reset(self) -> None:
        """Restart from the next sample (device reboot, reconnect)."""
        self._history.clear()
        self._last = None

    def add(self, sample: EncoderSample) -> SurfaceSpeed | None:
        """Add a sample; return the speed once two samples span time, else None."""
        last = self._last
        self._last = sample
        if last is None:
            self._time_us, self._ticks = 0, 0
            self._history.clear()
            self._history.append((0, 0))
            return None
        dt_us = (sample.device_time_us - last.device_time_us) % TIME_MODULUS
        if dt_us == 0 or dt_us * 1e-6 > self.max_sample_gap_s:
            # device reset (time jumped back, which looks like a huge forward wrap), a long
            # silence, or a repeated sample: restart from this one
            self.resets += 1
            self._last = None
            return self.add(sample)
        d_ticks = ((sample.ticks - last.ticks + (1 << 31)) % TICKS_MODULUS) - (1 << 31)
        self._time_us += dt_us
        self._ticks += d_ticks
        self._history.append((self._time_us, self._ticks))
        while len(self._history) > 2 and self._time_us - self._history[1][0] >= self._window_us:
            self._history.popleft()
        t0, k0 = self._history[0]
        span = (self._time_us - t0) * 1e-6
        speed = (self._ticks - k0) * self.metres_per_tick / span
        return SurfaceSpeed(speed, span, abs(self.metres_per_tick) / span, sample.rx_time)
