"""Simulated serial devices on pseudo-terminals: a PX4Flow and the ground-truth encoder.

Each device opens a pty in raw mode and makes a symlink at ``link_path`` to the slave, so a
node opens it exactly like ``/dev/ttyACM0``. The simulator calls ``update(t, ...)`` with its
sim time; the device writes the bytes due since the last call (it runs on sim time, at its own
rate). Writes never block the simulator: the master is non-blocking, bytes the kernel does not
take wait in a bounded queue, and whole frames that do not fit are dropped and counted
(``bytes_dropped``), as a USB device's buffer would overflow when nobody reads.

:class:`SimulatedPX4Flow` reproduces what a real PX4Flow mounted as described in
:mod:`optical_flow_velocity` sends: OPTICAL_FLOW (or OPTICAL_FLOW_RAD) frames whose flow is the
integral of the ground's velocity relative to the sensor over each message period, plus noise,
quantised to deci-pixels, with the firmware's quality quantisation (0 when 10 of 25 tiles or
fewer match, else ``matched * 255 // 25``), flow forced to 0 at quality 0, an invalid sonar
(the sonar cannot read 0.18 m: ``ground_distance`` 0, ``flow_comp_m`` 0) and a 1 Hz HEARTBEAT.
Closing and re-creating a device on the same ``link_path`` is an unplug and replug.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import select
import tty

import numpy as np

from assembly_line_nav.sensing import mavlink_flow as mav
from assembly_line_nav.sensing.encoder_protocol import format_boot_line, format_sample_line
from assembly_line_nav.sensing.optical_flow_velocity import DEFAULT_FOCAL_LENGTH_PX
from assembly_line_nav.sensing.surface_kalman import PAPER_MEASUREMENT_SIGMA_MPS

#: Tiles the PX4Flow firmware matches per frame (5x5) and how many must match for a flow.
PX4FLOW_TILES = 25
PX4FLOW_MIN_TILES = 11
INT16_MAX = 32767


def description_optic_height() -> float:
    """Height (m) of the optic-flow frames above the floor in the package's robot description
    (all four sensors sit at one height; a ValueError if they do not)."""
    from assembly_line_nav.common.robot_geometry import OPTIC_NAMES, default_urdf_path, load_urdf
    geometry = load_urdf(default_urdf_path())
    heights = {float(geometry.frame(name).xyz[2]) for name in OPTIC_NAMES}
    if len(heights) != 1:
        raise ValueError(f"the optic frames sit at different heights {sorted(heights)}: "
                         "give mount_height_m")
    return heights.pop()


class PtyDevice:
    """A pseudo-terminal whose slave is reachable through a symlink at ``link_path``.

    :param max_pending_bytes: bytes kept waiting when the kernel buffer is full; beyond that
        whole writes are dropped.
    :raises FileExistsError: if ``link_path`` exists and is not a symlink (never clobbered).
    """

    def __init__(self, link_path: str, max_pending_bytes: int = 4096):
        self.link_path = link_path
        self.max_pending_bytes = max_pending_bytes
        if os.path.lexists(link_path) and not os.path.islink(link_path):
            raise FileExistsError(f"{link_path} exists and is not a symlink; not replacing it")
        self._master, slave = os.openpty()
        tty.setraw(self._master)
        tty.setraw(slave)  # the settings stay with the pty after this fd is closed
        os.set_blocking(self._master, False)
        self.slave_name = os.ttyname(slave)
        # Hold no slave fd: the master then polls POLLHUP while nobody has the device open,
        # and bytes written meanwhile are dropped like a USB device's output with no host.
        os.close(slave)
        self._poll = select.poll()
        self._poll.register(self._master, select.POLLHUP)
        tmp = f"{link_path}.tmp{os.getpid()}"
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        os.symlink(self.slave_name, tmp)
        os.replace(tmp, link_path)  # atomic: a reader never sees a missing link during replug
        self._pending = bytearray()
        self.bytes_written = 0
        self.bytes_dropped = 0
        self.closed = False
        self.muted = False  # a hung device: the port stays open, nothing is sent

    @property
    def has_reader(self) -> bool:
        """Someone has the slave open."""
        if self.closed:
            return False
        return not any(ev & select.POLLHUP for _, ev in self._poll.poll(0))

    def write(self, data: bytes) -> None:
        """Queue ``data`` and push as much as the kernel takes, without blocking; drop it if
        nobody has the device open."""
        if self.closed:
            return
        if self.muted:
            self.bytes_dropped += len(data)
            return
        if not self.has_reader:
            self.bytes_dropped += len(data) + len(self._pending)
            self._pending.clear()
            return
        if len(self._pending) + len(data) > self.max_pending_bytes:
            self.bytes_dropped += len(data)
        else:
            self._pending += data
        self._drain()

    def _drain(self) -> None:
        while self._pending:
            try:
                n = os.write(self._master, self._pending)
            except BlockingIOError:
                return
            except OSError as exc:
                if exc.errno in (errno.EIO, errno.EAGAIN):
                    return
                raise
            self.bytes_written += n
            del self._pending[:n]

    def read_from_host(self, max_bytes: int = 4096) -> bytes:
        """Bytes the host wrote to the device (b'' if none)."""
        try:
            return os.read(self._master, max_bytes)
        except (BlockingIOError, OSError):
            return b""

    def close(self) -> None:
        """Unplug: close both ends and remove the symlink (if it still points at this pty)."""
        if self.closed:
            return
        self.closed = True
        with contextlib.suppress(OSError):
            if os.readlink(self.link_path) == self.slave_name:
                os.unlink(self.link_path)
        with contextlib.suppress(OSError):
            os.close(self._master)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _PtyBackedDevice:
    """What every simulated serial device shares: its pty, link path, counters, noise, unplug."""

    _pty: PtyDevice

    @property
    def link_path(self) -> str:
        return self._pty.link_path

    @property
    def bytes_dropped(self) -> int:
        return self._pty.bytes_dropped

    @property
    def bytes_written(self) -> int:
        return self._pty.bytes_written

    def inject_bytes(self, data: bytes) -> None:
        """Write raw bytes into the stream now (line noise)."""
        self._pty.write(data)

    @property
    def muted(self) -> bool:
        """The device hangs: its port stays open but it sends nothing."""
        return self._pty.muted

    @muted.setter
    def muted(self, value: bool) -> None:
        self._pty.muted = bool(value)

    def close(self) -> None:
        """Unplug the device."""
        self._pty.close()


class SimulatedPX4Flow(_PtyBackedDevice):
    """A PX4Flow on a pty, driven by the simulator's true relative velocity.

    :param link_path: where to put the symlink to the pty slave.
    :param seed: seed of the noise and quality draws.
    :param rate_hz: OPTICAL_FLOW messages per second of sim time (the 2013 firmware sent about
        125 Hz).
    :param focal_length_px: focal length in binned pixels.
    :param mount_height_m: height of the lens above the floor, m; None: the height of the
        optic frames in the package's robot description (line_sim passes the height of each
        sensor's own frame).
    :param noise_sigma_mps: velocity noise per axis (1 sigma) at full texture, m/s (default:
        the paper's measurement sigma; line_sim passes its ``~px4flow_noise_sigma_mps``).
    :param mavlink_version: 1 (as the firmware) or 2 (with the flow_rate extension fields,
        trailing zeros truncated).
    :param send_rad: send OPTICAL_FLOW_RAD instead of OPTICAL_FLOW.
    :param sensor_id: the sensor_id field.
    :param heartbeat_hz: HEARTBEAT rate (0: none).
    :param scale_error: relative error of the flow's scale that the host does not know, e.g.
        0.095: the flow reads 9.5 % high (a lens refocused to an effective focal length 9.5 %
        longer than the nominal one).
    :param board_yaw_deg: the board turned about its z axis (down) relative to its optic
        frame, deg: the board's x axis points along optic (cos a, sin a), so the sensor reports
        the flow in axes turned by ``a`` (90: the board's x points to optic +y, robot right).
    """

    def __init__(self, link_path: str, seed: int = 0, rate_hz: float = 100.0,
                 focal_length_px: float = DEFAULT_FOCAL_LENGTH_PX,
                 mount_height_m: float | None = None,
                 noise_sigma_mps: float = PAPER_MEASUREMENT_SIGMA_MPS, mavlink_version: int = 1,
                 send_rad: bool = False, sensor_id: int = 77, heartbeat_hz: float = 1.0,
                 scale_error: float = 0.0, board_yaw_deg: float = 0.0):
        if mount_height_m is None:
            mount_height_m = description_optic_height()
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        if mavlink_version not in (1, 2):
            raise ValueError(f"mavlink_version must be 1 or 2, got {mavlink_version}")
        if not (focal_length_px > 0 and mount_height_m > 0 and noise_sigma_mps >= 0):
            raise ValueError("focal_length_px and mount_height_m must be > 0 and "
                             "noise_sigma_mps >= 0")
        if not (math.isfinite(scale_error) and scale_error > -1.0 and
                math.isfinite(board_yaw_deg)):
            raise ValueError("scale_error must be > -1 and board_yaw_deg finite, got "
                             f"{scale_error} and {board_yaw_deg}")
        self.scale_error = float(scale_error)
        self.board_yaw_deg = float(board_yaw_deg)
        self.rate_hz = rate_hz
        self.focal_length_px = focal_length_px
        self.mount_height_m = mount_height_m
        self.noise_sigma_mps = noise_sigma_mps
        self.mavlink_version = mavlink_version
        self.send_rad = send_rad
        self.sensor_id = sensor_id
        self.heartbeat_hz = heartbeat_hz
        self._rng = np.random.default_rng(seed)
        # the sensor's clock counts from its own boot, not from sim time zero
        self._boot_offset_us = int(self._rng.integers(2_000_000, 60_000_000))
        self._pty = PtyDevice(link_path)
        self._seq = 0
        self._t_last: float | None = None
        self._next_frame_t = 0.0
        self._next_heartbeat_t = 0.0
        self._disp = np.zeros(2)  # ground displacement relative to the sensor since last frame
        self._corrupt_next = 0
        self.corrupt_all = False  # every flow frame with a broken checksum (a bad cable)
        self.frames_sent = 0

    # public state -------------------------------------------------------------------------
    def corrupt_next_frames(self, count: int = 1) -> None:
        """Flip one payload byte in each of the next ``count`` flow frames (CRC errors)."""
        self._corrupt_next += count

    # simulation ---------------------------------------------------------------------------
    def update(self, t: float, velocity_xy, texture_quality: float = 1.0) -> None:
        """Advance the device to sim time ``t`` (s).

        :param velocity_xy: velocity of the ground relative to the sensor in the sensor's
            optic frame (x forward, y right), m/s, held since the previous call.
        :param texture_quality: 0..1, share of image tiles with enough texture; lowers the
            quality field, raises the noise, and below ~0.4 makes the sensor report quality 0.
        """
        v = np.asarray(velocity_xy, dtype=float).reshape(2)
        if self._t_last is None:
            self._t_last = t
            self._next_frame_t = t + 1.0 / self.rate_hz
            self._next_heartbeat_t = t
            return
        if t < self._t_last:  # sim time went backwards (reset): restart the schedule
            self._t_last = None
            self._disp[:] = 0.0
            return self.update(t, velocity_xy, texture_quality)
        cursor = self._t_last
        while self.heartbeat_hz > 0 and self._next_heartbeat_t <= t:
            self._pty.write(mav.pack_heartbeat(self._next_seq(), version=self.mavlink_version))
            self._next_heartbeat_t += 1.0 / self.heartbeat_hz
        while self._next_frame_t <= t:
            self._disp += v * (self._next_frame_t - cursor)
            cursor = self._next_frame_t
            self._send_frame(cursor, float(np.clip(texture_quality, 0.0, 1.0)))
            self._next_frame_t += 1.0 / self.rate_hz
        self._disp += v * (t - cursor)
        self._t_last = t

    def board_flow(self, disp_optic) -> np.ndarray:
        """What the board measures of a ground displacement given in its optic frame: turned
        into the board's axes (``board_yaw_deg``) and scaled by ``1 + scale_error``."""
        a = math.radians(self.board_yaw_deg)
        c, s = math.cos(a), math.sin(a)
        dx, dy = float(disp_optic[0]), float(disp_optic[1])
        return (1.0 + self.scale_error) * np.array([c * dx + s * dy, -s * dx + c * dy])

    def _next_seq(self) -> int:
        seq = self._seq
        self._seq = (self._seq + 1) & 0xFF
        return seq

    def _send_frame(self, t_frame: float, texture: float) -> None:
        period_s = 1.0 / self.rate_hz
        matched = int(self._rng.binomial(PX4FLOW_TILES, texture))
        disp, self._disp = self._disp.copy(), np.zeros(2)
        if matched < PX4FLOW_MIN_TILES:
            quality, flow_px = 0, np.zeros(2)
        else:
            quality = matched * 255 // PX4FLOW_TILES
            sigma = self.noise_sigma_mps * math.sqrt(PX4FLOW_TILES / matched)
            noisy = disp + self._rng.normal(0.0, sigma * period_s, size=2)
            flow_px = self.board_flow(noisy) * self.focal_length_px / self.mount_height_m
        time_usec = self._boot_offset_us + int(round(t_frame * 1e6))
        if self.send_rad:
            msg = mav.OpticalFlowRad(
                time_usec=time_usec, integration_time_us=int(round(period_s * 1e6)),
                integrated_x=float(flow_px[1] / self.focal_length_px),
                integrated_y=float(-flow_px[0] / self.focal_length_px),
                integrated_xgyro=0.0, integrated_ygyro=0.0, integrated_zgyro=0.0,
                time_delta_distance_us=0, distance=-1.0, temperature=2500,
                sensor_id=self.sensor_id, quality=quality)
            frame = mav.pack_optical_flow_rad(msg, self._next_seq(), version=self.mavlink_version)
        else:
            dpix = np.clip(np.round(flow_px * 10.0), -INT16_MAX, INT16_MAX).astype(int)
            rate = flow_px / (self.focal_length_px * period_s)  # rad/s, sensor convention
            msg = mav.OpticalFlow(
                time_usec=time_usec, flow_comp_m_x=0.0, flow_comp_m_y=0.0, ground_distance=0.0,
                flow_x=int(dpix[0]), flow_y=int(dpix[1]), sensor_id=self.sensor_id,
                quality=quality, flow_rate_x=float(rate[1]), flow_rate_y=float(-rate[0]))
            frame = mav.pack_optical_flow(msg, self._next_seq(), version=self.mavlink_version)
        if self.corrupt_all or self._corrupt_next > 0:
            self._corrupt_next = max(0, self._corrupt_next - 1)
            frame = bytearray(frame)
            frame[len(frame) // 2] ^= 0x5A
            frame = bytes(frame)
        self._pty.write(frame)
        self.frames_sent += 1


class SimulatedEncoderDevice(_PtyBackedDevice):
    """The ground-truth encoder Arduino on a pty, driven by the true surface speed.

    :param link_path: where to put the symlink to the pty slave.
    :param seed: seed of the device's clock offset.
    :param rate_hz: sample lines per second of sim time (firmware: 50).
    :param ticks_per_rev: counts per wheel revolution (x4 decoding).
    :param wheel_radius_m: radius of the measuring wheel.
    :param start_time_us: device ``micros()`` at sim time 0 (None: random); set it near 2^32
        to exercise the wrap.
    :param start_ticks: count at sim time 0.
    :param reset_on_open: behave like an Arduino Uno, which resets when the host opens the
        port (DTR): on each new open the device is silent for ``boot_delay_s`` (the
        bootloader), then ``micros()``, the sequence number and the count restart from 0 and a
        BOOT line is sent first. The delay matters: pyserial flushes the input buffer at the
        end of ``open()``, so a BOOT line sent at the instant of the open could be lost.
    :param boot_delay_s: silence after an open that resets the device, s of sim time, >= 0.
    """

    def __init__(self, link_path: str, seed: int = 0, rate_hz: float = 50.0,
                 ticks_per_rev: int = 2000, wheel_radius_m: float = 0.025,
                 start_time_us: int | None = None, start_ticks: int = 0,
                 reset_on_open: bool = False, boot_delay_s: float = 0.2):
        if not (rate_hz > 0 and ticks_per_rev > 0 and wheel_radius_m > 0):
            raise ValueError("rate_hz, ticks_per_rev and wheel_radius_m must be > 0")
        if not boot_delay_s >= 0:
            raise ValueError(f"boot_delay_s must be >= 0, got {boot_delay_s}")
        rng = np.random.default_rng(seed)
        self.rate_hz = rate_hz
        self.ticks_per_metre = ticks_per_rev / (2.0 * math.pi * wheel_radius_m)
        self._start_time_us = (int(rng.integers(1_000_000, 30_000_000)) if start_time_us is None
                               else int(start_time_us))
        self._pty = PtyDevice(link_path)
        self._position_ticks = float(start_ticks)
        self._seq = 0
        self._t_last: float | None = None
        self._next_sample_t = 0.0
        self.lines_sent = 0
        self.reset_on_open = reset_on_open
        self.boot_delay_s = boot_delay_s
        self.resets = 0
        self._had_reader = False
        self._boot_at: float | None = None  # sim time the bootloader hands over (None: running)

    def update(self, t: float, surface_speed: float) -> None:
        """Advance to sim time ``t`` (s); ``surface_speed`` (m/s) held since the previous call."""
        if self._t_last is None or t < self._t_last:
            self._t_last = t
            self._next_sample_t = t
            return
        cursor = self._t_last
        has_reader = self._pty.has_reader
        if has_reader and not self._had_reader:
            if self.reset_on_open:
                self._boot_at = t + self.boot_delay_s
                self.resets += 1
            else:
                self._pty.write(format_boot_line())
        self._had_reader = has_reader
        if self._boot_at is not None:
            if t < self._boot_at:  # in the bootloader: the belt moves, nothing is counted
                self._t_last = t
                return
            self._start_time_us = -int(round(self._boot_at * 1e6))  # micros() = 0 at boot
            self._seq = 0
            cursor = self._next_sample_t = self._boot_at
            self._position_ticks = 0.0
            self._boot_at = None
            self._pty.write(format_boot_line())
        while self._next_sample_t <= t:
            self._position_ticks += surface_speed * (self._next_sample_t - cursor) \
                * self.ticks_per_metre
            cursor = self._next_sample_t
            device_us = (self._start_time_us + int(round(cursor * 1e6))) % (1 << 32)
            self._pty.write(format_sample_line(self._seq, device_us,
                                               math.floor(self._position_ticks)))
            self._seq += 1
            self.lines_sent += 1
            self._next_sample_t += 1.0 / self.rate_hz
        self._position_ticks += surface_speed * (t - cursor) * self.ticks_per_metre
        self._t_last = t
