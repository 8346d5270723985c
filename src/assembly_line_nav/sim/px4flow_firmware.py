"""The PX4Flow firmware (PX4/Flow master, ``main.c`` / ``communication.c``) as a pure model:
host bytes and the truth in, the bytes its USB port sends out, on sim time.

What it reproduces, from the firmware's main loop, one iteration per camera frame
(``frame_rate_hz``, 400 by the PX4 docs):

* **Flow per frame.** The ground's displacement relative to the sensor over the frame, plus
  noise, in the board's axes (``board_yaw_deg``) and scale (``scale_error``), in pixels. The
  firmware's quality: 0 when 10 of 25 tiles or fewer match (flow 0), else
  ``matched * 255 // 25``. Noise: independent per frame, sized so that a message covering
  :data:`NOISE_REFERENCE_PERIOD_S` has ``noise_sigma_mps`` per axis at full texture (longer
  integration averages it down by the square root of the time).
* **Accumulation and output.** Every frame adds its pixels to the OPTICAL_FLOW sums; a frame
  with quality > 0 adds its angles, its time since the previous frame and its quality to the
  OPTICAL_FLOW_RAD integrals. When more than ``1e6 / BFLOW_RATE`` us have passed since the
  last output (strictly more, on the first frame after), it sends OPTICAL_FLOW (``flow_x`` =
  10 x the pixel sum, truncated toward zero as C's float-to-int16 conversion does; quality of
  the last frame) and OPTICAL_FLOW_RAD (integration time, quality the mean over the matched
  frames), both stamped with the 32-bit microsecond boot clock (10 us ticks, wraps every
  71.6 min), then DEBUG_VECT "GYRO" (``USB_SEND_GYRO``).
* **Sonar.** Valid only in (0.12, 3.5) m: under the robot (below its 0.3 m minimum) the sonar
  reads nothing valid, so ``ground_distance`` and ``distance`` are 0, ``flow_comp_m`` 0 and
  ``time_delta_distance_us`` 0 (``sonar_reading_m`` gives a sonar that does read).
* **Timers.** HEARTBEAT every second (``SYS_SEND_STATE``); the host's bytes are read once per
  second (first at 0.5 s); one queued PARAM_VALUE (PARAM_REQUEST_LIST) and one STATUSTEXT
  (``USB_SEND_DEBUG``) every 100 ms; LOCAL_POSITION_NED every 100 ms (``SYS_SEND_LPOS``); the
  image (DATA_TRANSMISSION_HANDSHAKE + 17 ENCAPSULATED_DATA, 64 x 64 bytes) every
  ``VIDEO_RATE`` ms while ``USB_SEND_VIDEO`` is 1: about 90 kB/s.
* **Parameters.** The table of :mod:`~assembly_line_nav.sensing.px4flow_params` at its defaults
  on every boot (a new model). PARAM_SET to 81/50 with a known name: a different, finite value
  of a writable parameter is taken; either way the value now held is answered by PARAM_VALUE.
  PARAM_REQUEST_READ is answered by index only (by name never, as the firmware's inverted
  test does), PARAM_REQUEST_LIST starts the list.
"""

from __future__ import annotations

import math

import numpy as np

from assembly_line_nav.sensing import mavlink_flow as mav
from assembly_line_nav.sensing.px4flow_params import FIRMWARE_PARAMS, PARAM_NAMES

#: Tiles the firmware matches per frame (5x5) and how many must match for a flow.
TILES = 25
MIN_TILES = 11
INT16_MAX = 32767
WRAP_US = 1 << 32
#: The firmware's search window is +-8 px per frame, plus the half-pixel refinement.
MAX_FRAME_FLOW_PX = 8.5
#: A message covering this long has ``noise_sigma_mps`` of velocity noise (the rate the
#: simulated sensor sent at before it followed the firmware: 100 Hz).
NOISE_REFERENCE_PERIOD_S = 0.01
SONAR_MIN_M, SONAR_MAX_M = 0.12, 3.5
SONAR_PERIOD_S = 0.1
IMAGE_SIZE = 64 * 64
IMAGE_PACKETS = IMAGE_SIZE // mav.ENCAPSULATED_DATA_LEN + 1
MAVLINK_DATA_STREAM_IMG_RAW8U = 2
GYRO_TEMPERATURE_CDEG = 3600
HOST_RX_BUFFER = 2048
_INDEX = {name: i for i, name in enumerate(PARAM_NAMES)}
_RATE = _INDEX["BFLOW_RATE"]


def truncate_int16(value: float) -> int:
    """C's float-to-int16 conversion: toward zero (saturated, where C leaves it undefined)."""
    if not math.isfinite(value):
        return 0
    return int(max(-INT16_MAX, min(INT16_MAX, math.trunc(value))))


class Px4FlowFirmware:
    """One board's firmware from its boot (see the module docstring).

    :param rng: numpy Generator for the noise and tile draws.
    :param boot_time_us: the clock's value at the first :meth:`step` (near 2**32 to test the
        wrap).
    :param rate_hz: BFLOW_RATE at boot (None: the firmware's 10 Hz).
    :param messages: ``both`` (the firmware), ``optical_flow`` (older firmware) or ``rad``.
    """

    def __init__(self, rng, focal_length_px: float, mount_height_m: float,
                 noise_sigma_mps: float, boot_time_us: int = 0, rate_hz: float | None = None,
                 frame_rate_hz: float = 400.0, messages: str = "both", mavlink_version: int = 1,
                 heartbeat_hz: float = 1.0, scale_error: float = 0.0, board_yaw_deg: float = 0.0,
                 sonar_reading_m: float | None = None):
        if messages not in ("both", "optical_flow", "rad"):
            raise ValueError(f"messages must be both, optical_flow or rad, got {messages!r}")
        if not frame_rate_hz > 0:
            raise ValueError(f"frame_rate_hz must be > 0, got {frame_rate_hz}")
        self.rng = rng
        self.f_px = focal_length_px
        self.h = mount_height_m
        self.messages = messages
        self.version = mavlink_version
        self.heartbeat_hz = heartbeat_hz
        self.sonar_reading_m = sonar_reading_m
        self.frame_dt = 1.0 / frame_rate_hz
        self.sigma_frame_m = noise_sigma_mps * math.sqrt(NOISE_REFERENCE_PERIOD_S * self.frame_dt)
        a = math.radians(board_yaw_deg)
        self.board = (1.0 + scale_error) * np.array([[math.cos(a), math.sin(a)],
                                                     [-math.sin(a), math.cos(a)]])
        self._board = self.board.tolist()
        self.params = [value for _, value, _ in FIRMWARE_PARAMS]
        if rate_hz is not None:
            self.params[PARAM_NAMES.index("BFLOW_RATE")] = float(rate_hz)
        self.boot_time_us = int(boot_time_us)
        self.corrupt_next = 0
        self.corrupt_all = False
        self._last_quality = 0
        self.cycles_sent = 0
        self.params_set = 0
        self._seq = 0
        self._t0: float | None = None
        self._host_rx = bytearray()
        self._host_parser = mav.MavlinkFlowParser(accept_v2=False)
        self._list_index = len(PARAM_NAMES)        # no list on boot
        self._status_queue: list[str] = []
        self._image = bytes(rng.integers(0, 256, IMAGE_SIZE + IMAGE_PACKETS * 253,
                                         dtype=np.uint8))
        self._reset_sums()

    # ---- state ----------------------------------------------------------------------------
    def param(self, name: str) -> float:
        return self.params[_INDEX[name]]

    def _reset_sums(self) -> None:
        self._px_sum = [0.0, 0.0]
        self._rad = [0.0, 0.0]
        self._int_us = 0
        self._frames_ok = 0
        self._quality_sum = 0
        self._velocity_sum = [0.0, 0.0]

    def clock_us(self, t: float) -> int:
        """The 32-bit boot clock at sim time ``t``: 10 us ticks, wrapping."""
        ticks = int(math.floor((t - self._t0) * 1e5 + 1e-6))
        return (self.boot_time_us + 10 * ticks) % WRAP_US

    def _next_seq(self) -> int:
        seq = self._seq
        self._seq = (seq + 1) & 0xFF
        return seq

    # ---- main loop ------------------------------------------------------------------------
    def start(self, t: float) -> None:
        """Boot at sim time ``t``: the timers start as ``main()`` starts them."""
        self._t0 = t
        self._next_frame = t + self.frame_dt
        self._last_frame_us = self.clock_us(t)
        self._last_pub_us = 0
        self._next_heartbeat = t
        self._next_receive = t + 0.5
        self._next_params = t + 0.1
        self._next_lpos = t + 0.1
        self._next_image = t + self.param("VIDEO_RATE") * 1e-3
        self._next_sonar = t + SONAR_PERIOD_S
        self._last_sonar_us = None

    def host_bytes(self, data: bytes) -> None:
        """Bytes the host wrote; the firmware reads them at its next receive tick."""
        room = HOST_RX_BUFFER - len(self._host_rx)
        self._host_rx += data[:max(room, 0)]

    def frames_until(self, t: float, displacement_rate, yaw_rate: float,
                     texture: float) -> list[bytes]:
        """Run the main loop for every camera frame up to sim time ``t``; the frames it sends.

        :param displacement_rate: velocity of the ground relative to the sensor in the optic
            frame (m/s), held over the interval.
        """
        times = []
        while self._next_frame <= t:
            times.append(self._next_frame)
            self._next_frame += self.frame_dt
        if not times:
            return []
        # the draws of all these frames at once (numpy per frame would cost ~0.3 ms each)
        matched = self.rng.binomial(TILES, texture, len(times)).tolist()
        noise = self.rng.normal(0.0, 1.0, (len(times), 2)).tolist()
        vx, vy = (float(c) for c in np.asarray(displacement_rate, dtype=float).reshape(2))
        out: list[bytes] = []
        for tf, m, (nx, ny) in zip(times, matched, noise):
            now_us = self.clock_us(tf)
            self._camera_frame(now_us, vx, vy, m, nx, ny)
            if (now_us - self._last_pub_us) % WRAP_US > 1e6 / self.params[_RATE]:
                self._last_pub_us = now_us
                out += self._publish(now_us, yaw_rate)
            out += self._timers(tf)
        return out

    def _camera_frame(self, now_us: int, vx: float, vy: float, matched: int, nx: float,
                      ny: float) -> None:
        """One frame's flow (``matched`` tiles, standard normal noise draws ``nx``, ``ny``)."""
        delta_us = (now_us - self._last_frame_us) % WRAP_US
        self._last_frame_us = now_us
        if matched < MIN_TILES:
            self._last_quality = 0
            return                                  # flow 0: adds nothing
        quality = matched * 255 // TILES
        sigma = self.sigma_frame_m * math.sqrt(TILES / matched)
        dx, dy = vx * self.frame_dt + sigma * nx, vy * self.frame_dt + sigma * ny
        (b00, b01), (b10, b11) = self._board
        k = self.f_px / self.h
        px = max(-MAX_FRAME_FLOW_PX, min(MAX_FRAME_FLOW_PX, (b00 * dx + b01 * dy) * k))
        py = max(-MAX_FRAME_FLOW_PX, min(MAX_FRAME_FLOW_PX, (b10 * dx + b11 * dy) * k))
        self._last_quality = quality
        self._px_sum[0] += px
        self._px_sum[1] += py
        self._rad[0] += py / self.f_px
        self._rad[1] -= px / self.f_px
        self._int_us += delta_us
        self._frames_ok += 1
        self._quality_sum += quality
        if self._sonar_valid():
            scale = -self.sonar_reading_m / (self.f_px * self.frame_dt)
            self._velocity_sum[0] += px * scale
            self._velocity_sum[1] += py * scale

    def _sonar_valid(self) -> bool:
        r = self.sonar_reading_m
        return r is not None and SONAR_MIN_M < r < SONAR_MAX_M

    def _publish(self, now_us: int, yaw_rate: float) -> list[bytes]:
        """OPTICAL_FLOW, OPTICAL_FLOW_RAD (and the gyro) of the cycle; the sums restart."""
        sonar = self.sonar_reading_m if self._sonar_valid() else 0.0
        n = self._frames_ok
        comp = [c / n for c in self._velocity_sum] if (sonar and n) else [0.0, 0.0]
        since_sonar = 0
        if sonar and self._last_sonar_us is not None:
            since_sonar = (now_us - self._last_sonar_us) % WRAP_US
        sensor_id = int(self.param("SYS_SENSOR_ID"))
        flows = []
        if self.messages in ("both", "optical_flow"):
            msg = mav.OpticalFlow(
                time_usec=now_us, flow_comp_m_x=float(comp[0]), flow_comp_m_y=float(comp[1]),
                ground_distance=float(sonar), flow_x=truncate_int16(self._px_sum[0] * 10.0),
                flow_y=truncate_int16(self._px_sum[1] * 10.0), sensor_id=sensor_id,
                quality=self._last_quality)
            flows.append(mav.pack_optical_flow(msg, self._next_seq(), version=self.version))
        if self.messages in ("both", "rad"):
            msg = mav.OpticalFlowRad(
                time_usec=now_us, integration_time_us=self._int_us,
                integrated_x=float(self._rad[0]), integrated_y=float(self._rad[1]),
                integrated_xgyro=0.0, integrated_ygyro=0.0,
                integrated_zgyro=float(yaw_rate * self._int_us * 1e-6),
                time_delta_distance_us=since_sonar, distance=float(sonar),
                temperature=GYRO_TEMPERATURE_CDEG, sensor_id=sensor_id,
                quality=self._quality_sum // self._frames_ok if self._frames_ok else 0)
            flows.append(mav.pack_optical_flow_rad(msg, self._next_seq(), version=self.version))
        flows = [self._maybe_corrupt(frame) for frame in flows]
        if self.param("USB_SEND_GYRO"):
            flows.append(mav.pack_debug_vect("GYRO", now_us, (0.0, 0.0, yaw_rate),
                                             self._next_seq()))
        self._reset_sums()
        self.cycles_sent += 1
        return flows

    def _maybe_corrupt(self, frame: bytes) -> bytes:
        if not (self.corrupt_all or self.corrupt_next > 0):
            return frame
        self.corrupt_next = max(0, self.corrupt_next - 1)
        broken = bytearray(frame)
        broken[len(broken) // 2] ^= 0x5A
        return bytes(broken)

    def _timers(self, tf: float) -> list[bytes]:
        out: list[bytes] = []
        if tf >= self._next_sonar:
            self._next_sonar += SONAR_PERIOD_S
            if self._sonar_valid():
                self._last_sonar_us = self.clock_us(tf)
        if self.heartbeat_hz > 0 and tf >= self._next_heartbeat:
            self._next_heartbeat += 1.0 / self.heartbeat_hz
            if self.param("SYS_SEND_STATE"):
                out.append(mav.pack_heartbeat(self._next_seq(), version=self.version))
        if tf >= self._next_receive:
            self._next_receive += 1.0
            out += self._receive()
        if tf >= self._next_params:
            self._next_params += 0.1
            out += self._send_param_and_debug()
        if tf >= self._next_lpos:
            self._next_lpos += 0.1
            if self.param("SYS_SEND_LPOS"):
                out.append(mav.pack_local_position_ned(int(tf * 1000), (0, 0, 0), (0, 0, 0),
                                                       self._next_seq()))
        if tf >= self._next_image:
            self._next_image = tf + max(self.param("VIDEO_RATE"), 1.0) * 1e-3
            if self.param("USB_SEND_VIDEO"):
                out += self._image_frames()
        return out

    def _image_frames(self) -> list[bytes]:
        hs = mav.DataTransmissionHandshake(MAVLINK_DATA_STREAM_IMG_RAW8U, IMAGE_SIZE, 64, 64,
                                           IMAGE_PACKETS, mav.ENCAPSULATED_DATA_LEN, 100)
        out = [mav.pack_handshake(hs, self._next_seq())]
        n = mav.ENCAPSULATED_DATA_LEN
        for k in range(IMAGE_PACKETS):
            out.append(mav.pack_encapsulated_data(k, self._image[k * n:(k + 1) * n],
                                                  self._next_seq()))
        return out

    # ---- the host's commands --------------------------------------------------------------
    def _send_param_and_debug(self) -> list[bytes]:
        out = []
        if self._status_queue:
            text = self._status_queue.pop(0)
            if self.param("USB_SEND_DEBUG"):
                out.append(mav.pack_statustext(text, self._next_seq()))
        if self._list_index < len(PARAM_NAMES):
            out.append(self._param_value(self._list_index))
            self._list_index += 1
        return out

    def _param_value(self, index: int) -> bytes:
        return mav.pack_param_value(PARAM_NAMES[index], self.params[index], len(PARAM_NAMES),
                                    index, self._next_seq())

    def _for_me(self, msg) -> bool:
        return (msg.target_system == int(self.param("SYS_ID")) & 0xFF
                and msg.target_component == int(self.param("SYS_COMP_ID")) & 0xFF)

    def _receive(self) -> list[bytes]:
        data, self._host_rx = bytes(self._host_rx), bytearray()
        out: list[bytes] = []
        for frame in self._host_parser.feed(data):
            msg = frame.message
            if isinstance(msg, mav.ParamSet) and self._for_me(msg):
                out += self._param_set(msg)
            elif isinstance(msg, mav.ParamRequestRead) and self._for_me(msg):
                # the firmware's test is inverted: by index unless param_id[0] is -1, and by
                # name it compares that -1 too, so a request by name is never answered
                if msg.param_id_raw[:1] != b"\xff" and 0 <= msg.param_index < len(PARAM_NAMES):
                    out.append(self._param_value(msg.param_index))
            elif isinstance(msg, mav.ParamRequestList):
                self._list_index = 0
        return out

    def _param_set(self, msg: mav.ParamSet) -> list[bytes]:
        if msg.param_id not in PARAM_NAMES:
            return []
        i = PARAM_NAMES.index(msg.param_id)
        value = float(msg.param_value)
        if value != self.params[i] and math.isfinite(value) and FIRMWARE_PARAMS[i][2]:
            self.params[i] = value
            self.params_set += 1
            self._status_queue.append(f"Parameter received, param id = {i}")
        return [self._param_value(i)]
