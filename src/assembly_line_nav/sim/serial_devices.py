"""Simulated serial devices on pseudo-terminals: a PX4Flow and the ground-truth encoder.

Each device opens a pty in raw mode and makes a symlink at ``link_path`` to the slave, so a
node opens it exactly like ``/dev/ttyACM0``. The simulator calls ``update(t, ...)`` with its
sim time; the device writes the bytes due since the last call (it runs on sim time, at its own
rate). Writes never block the simulator: the master is non-blocking, bytes the kernel does not
take wait in a bounded queue, and whole frames that do not fit are dropped and counted
(``bytes_dropped``), as a USB device's buffer would overflow when nobody reads.

:class:`SimulatedPX4Flow` is a PX4Flow mounted as described in :mod:`optical_flow_velocity`,
with the firmware of :mod:`~assembly_line_nav.sim.px4flow_firmware` behind its USB port: at boot
10 Hz OPTICAL_FLOW + OPTICAL_FLOW_RAD from the same integration, the 32-bit microsecond clock,
the sonar out of range, HEARTBEAT, the image stream, and the parameters a host sets and reads by
PARAM_SET / PARAM_VALUE. Closing and re-creating a device on the same ``link_path`` is an unplug
and replug, and the new board boots with the firmware's defaults.
"""

from __future__ import annotations

import contextlib
import errno
import math
import os
import select
import tty

import numpy as np

from assembly_line_nav.sensing.encoder_protocol import format_boot_line, format_sample_line
from assembly_line_nav.sensing.optical_flow_velocity import DEFAULT_FOCAL_LENGTH_PX
from assembly_line_nav.sensing.px4flow_params import PARAM_NAMES
from assembly_line_nav.sensing.surface_kalman import PAPER_MEASUREMENT_SIGMA_MPS
from assembly_line_nav.sim.px4flow_firmware import Px4FlowFirmware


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
    """A PX4Flow on a pty as its firmware behaves (:mod:`~assembly_line_nav.sim.px4flow_firmware`),
    driven by the simulator's true relative velocity. Making one is booting the board: its
    parameters are the firmware's defaults (10 Hz, image stream on), whatever a host set on the
    previous one is gone; the host changes them at run time by PARAM_SET.

    :param link_path: where to put the symlink to the pty slave.
    :param seed: seed of the noise and quality draws.
    :param rate_hz: BFLOW_RATE at boot, Hz (the firmware's default: 10).
    :param focal_length_px: focal length in binned pixels.
    :param mount_height_m: height of the lens above the floor, m; None: the height of the
        optic frames in the package's robot description (line_sim passes the height of each
        sensor's own frame).
    :param noise_sigma_mps: velocity noise per axis (1 sigma) at full texture of a message
        covering 10 ms, m/s (default: the paper's measurement sigma; line_sim passes its
        ``~px4flow_noise_sigma_mps``); independent per camera frame, so a longer message is
        less noisy.
    :param mavlink_version: 1 (as the firmware) or 2 (flow messages and heartbeats in v2).
    :param send_rad: True: OPTICAL_FLOW_RAD only (shorthand for ``messages="rad"``).
    :param messages: ``both`` (the firmware: OPTICAL_FLOW and OPTICAL_FLOW_RAD every cycle),
        ``optical_flow`` (older firmware) or ``rad``.
    :param sensor_id: unused (the firmware's SYS_SENSOR_ID, 77, is the sensor_id field).
    :param heartbeat_hz: HEARTBEAT rate (0: none; the firmware: 1).
    :param scale_error: relative error of the flow's scale that the host does not know, e.g.
        0.095: the flow reads 9.5 % high (a lens refocused to an effective focal length 9.5 %
        longer than the nominal one).
    :param board_yaw_deg: the board turned about its z axis (down) relative to its optic
        frame, deg: the board's x axis points along optic (cos a, sin a), so the sensor reports
        the flow in axes turned by ``a`` (90: the board's x points to optic +y, robot right).
    :param boot_time_us: the sensor clock at its first update (None: random, 2-60 s of uptime);
        near 2**32 to exercise the wrap.
    :param frame_rate_hz: camera frames per second (one main-loop iteration each).
    :param sonar_reading_m: what the sonar reads (None: nothing valid, as under a robot).
    """

    def __init__(self, link_path: str, seed: int = 0, rate_hz: float = 10.0,
                 focal_length_px: float = DEFAULT_FOCAL_LENGTH_PX,
                 mount_height_m: float | None = None,
                 noise_sigma_mps: float = PAPER_MEASUREMENT_SIGMA_MPS, mavlink_version: int = 1,
                 send_rad: bool = False, sensor_id: int = 77, heartbeat_hz: float = 1.0,
                 scale_error: float = 0.0, board_yaw_deg: float = 0.0,
                 boot_time_us: int | None = None, frame_rate_hz: float = 400.0,
                 messages: str = "both", sonar_reading_m: float | None = None):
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
        self.sensor_id = sensor_id
        rng = np.random.default_rng(seed)
        if boot_time_us is None:   # the sensor's clock counts from its own boot
            boot_time_us = 10 * int(rng.integers(200_000, 6_000_000))
        self.firmware = Px4FlowFirmware(
            rng, focal_length_px, mount_height_m, noise_sigma_mps, boot_time_us, rate_hz,
            frame_rate_hz, "rad" if send_rad else messages, mavlink_version, heartbeat_hz,
            scale_error, board_yaw_deg, sonar_reading_m)
        # the board's USB transmit buffer (APP_RX_DATA_SIZE in the firmware: 32 kB)
        self._pty = PtyDevice(link_path, max_pending_bytes=32768)
        self._t_last: float | None = None

    # public state -------------------------------------------------------------------------
    @property
    def frames_sent(self) -> int:
        """Output cycles sent (each: OPTICAL_FLOW and OPTICAL_FLOW_RAD)."""
        return self.firmware.cycles_sent

    @property
    def params(self) -> dict:
        """The firmware's parameters now, {name: value}."""
        return dict(zip(PARAM_NAMES, self.firmware.params))

    @property
    def corrupt_all(self) -> bool:
        """Every flow frame with a broken checksum (a bad cable)."""
        return self.firmware.corrupt_all

    @corrupt_all.setter
    def corrupt_all(self, value: bool) -> None:
        self.firmware.corrupt_all = bool(value)

    def corrupt_next_frames(self, count: int = 1) -> None:
        """Flip one payload byte in each of the next ``count`` flow frames (CRC errors)."""
        self.firmware.corrupt_next += count

    def board_flow(self, disp_optic) -> np.ndarray:
        """What the board measures of a ground displacement given in its optic frame: turned
        into the board's axes (``board_yaw_deg``) and scaled by ``1 + scale_error``."""
        return self.firmware.board @ np.asarray(disp_optic, dtype=float).reshape(2)

    # simulation ---------------------------------------------------------------------------
    def update(self, t: float, velocity_xy, texture_quality: float = 1.0,
               yaw_rate: float = 0.0) -> None:
        """Advance the device to sim time ``t`` (s).

        :param velocity_xy: velocity of the ground relative to the sensor in the sensor's
            optic frame (x forward, y right), m/s, held since the previous call.
        :param texture_quality: 0..1, share of image tiles with enough texture; lowers the
            quality field, raises the noise, and below ~0.4 makes the sensor report quality 0.
        :param yaw_rate: the board's rate about its z axis, rad/s (integrated_zgyro).
        """
        fw = self.firmware
        if self._t_last is None or t < self._t_last:   # first call, or sim time reset
            self._t_last = t
            if fw._t0 is None:
                fw.start(t)
            else:
                fw._next_frame = t + fw.frame_dt
            return
        fw.host_bytes(self._pty.read_from_host())
        texture = min(1.0, max(0.0, float(texture_quality)))
        frames = fw.frames_until(t, velocity_xy, yaw_rate, texture)
        if frames:   # one write per update: a pty write costs far more than its bytes
            self._pty.write(b"".join(frames))
        self._t_last = t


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
