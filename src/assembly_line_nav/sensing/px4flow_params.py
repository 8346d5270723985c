"""The PX4Flow's firmware parameters, and setting them from the host at run time.

The PX4Flow keeps its parameters in RAM only: every boot (every replug of a USB-powered board)
starts from the defaults in :data:`FIRMWARE_PARAMS` (PX4/Flow master ``settings.c``, indices as
``settings.h``'s ``global_param_id_t``): 10 Hz output (``BFLOW_RATE``), the image stream on
(``USB_SEND_VIDEO`` 1, ~90 kB/s over USB), no gyro compensation (``BFLOW_GYRO_COM`` 0). A host
sets them with PARAM_SET; the firmware (``communication.c``) answers every PARAM_SET addressed
to it (target ``SYS_ID``/``SYS_COMP_ID``, 81/50) whose name matches with a PARAM_VALUE carrying
the value it now holds: the new one, or the old one when it refused (read-only, NaN, infinite).
That answer is the read-back. PARAM_REQUEST_READ by name is never answered by this firmware (it
looks the name up only when the first byte of ``param_id`` is -1, and then compares that byte
too), by index it is; PARAM_REQUEST_LIST sends every parameter, one per 100 ms. The firmware
reads the host's bytes once per second, so an answer can take a second.

:class:`FirmwareConfigurator` is the host's side, without I/O: it is told the sensor's identity
(from its first frame), emits PARAM_SET frames for every wanted value not yet confirmed (again
after ``retry_s`` without a matching answer), takes the PARAM_VALUEs, and says per parameter
whether the value read back is the one wanted. :meth:`FirmwareConfigurator.reset` (a reopened
link, a sensor that rebooted) makes everything unconfirmed again, so the values are re-applied.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

from assembly_line_nav.sensing import mavlink_flow as mav

#: (name, default, writable) by parameter index, as the firmware boots.
FIRMWARE_PARAMS = (
    ("SYS_ID", 81.0, True), ("SYS_COMP_ID", 50.0, True), ("SYS_SENSOR_ID", 77.0, True),
    ("SYS_TYPE", 0.0, True), ("SYS_AP_TYPE", 0.0, True), ("SYS_SW_VER", 1300.0, True),
    ("SYS_SEND_STATE", 1.0, True), ("SYS_SEND_LPOS", 1.0, True),
    ("USART_2_BAUD", 115200.0, False), ("USART_3_BAUD", 115200.0, False),
    ("LENS_FOCAL_LEN", 16.0, True), ("IMAGE_WIDTH", 64.0, False),
    ("IMAGE_HEIGHT", 64.0, False), ("BFLOW_MAX_PIX", 8.0, False),
    ("IMAGE_NOISE_C", 1.0, True), ("IMAGE_TEST_PAT", 0.0, True),
    ("GYRO_SENS_DPS", 250.0, True), ("GYRO_COMP_THR", 0.01, True),
    ("SONAR_FILTERED", 0.0, True), ("SONAR_KAL_L1", 0.8461, True),
    ("SONAR_KAL_L2", 6.2034, True), ("USB_SEND_VIDEO", 1.0, True),
    ("USB_SEND_FLOW", 1.0, True), ("USB_SEND_GYRO", 1.0, True), ("USB_SEND_FWD", 0.0, True),
    ("USB_SEND_DEBUG", 1.0, True), ("VIDEO_ONLY", 0.0, True), ("VIDEO_RATE", 50.0, True),
    ("BFLOW_F_THLD", 40.0, True), ("BFLOW_V_THLD", 5000.0, True),
    ("BFLOW_HIST_FIL", 0.0, True), ("BFLOW_GYRO_COM", 0.0, True), ("BFLOW_LP_FIL", 0.0, True),
    ("BFLOW_W_NEW", 0.3, True), ("BFLOW_RATE", 10.0, True), ("POSITION", 0.0, True),
    ("GAIN_MAX", 16.0, True), ("EXPOSURE_MAX", 500.0, True), ("SHTR_W_1", 443.0, True),
    ("SHTR_W_2", 473.0, True), ("SHTR_W_TOT", 480.0, True), ("HDR", 1.0, True),
    ("AEC", 1.0, True), ("AGC", 1.0, True), ("BRIGHT", 20.0, True), ("DEBUG", 1.0, True),
)
PARAM_NAMES = tuple(name for name, _, _ in FIRMWARE_PARAMS)
PARAM_DEFAULTS = {name: value for name, value, _ in FIRMWARE_PARAMS}
#: Longest name the firmware stores (15 bytes with the terminating NUL).
MAX_NAME_LEN = 14
RATE_PARAM = "BFLOW_RATE"
VIDEO_PARAM = "USB_SEND_VIDEO"
GYRO_COMP_PARAM = "BFLOW_GYRO_COM"

# per-parameter states
UNSENT, WAITING, CONFIRMED, REFUSED = "unsent", "waiting", "confirmed", "refused"


def as_float32(value: float) -> float:
    """``value`` as the firmware stores it (a C float)."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


@dataclass
class ParamStatus:
    """One wanted parameter: what was asked, what the sensor last said, how often we asked."""

    name: str
    wanted: float
    state: str = UNSENT
    reported: float | None = None
    sets_sent: int = 0
    refusals: int = 0
    last_sent: float | None = None
    confirmed_at: float | None = None      # when the wanted value was read back (s, monotonic)

    def describe(self) -> str:
        got = "no answer" if self.reported is None else f"reads {self.reported:g}"
        return f"{self.state}: want {self.wanted:g}, {got} ({self.sets_sent} PARAM_SET)"


class FirmwareConfigurator:
    """Sets ``wanted`` ({name: value}) on one sensor by PARAM_SET and confirms each by the
    PARAM_VALUE read back (see the module docstring).

    :param retry_s: a PARAM_SET not answered with the wanted value within this long is sent
        again (the firmware reads its input once per second), s.
    :param max_refusals: answers with another value after which a parameter counts as refused
        (read-only, or not accepted) and is no longer sent.
    """

    def __init__(self, wanted: dict, retry_s: float = 1.5, max_refusals: int = 3):
        if not retry_s > 0 or max_refusals < 1:
            raise ValueError(f"retry_s must be > 0 and max_refusals >= 1, got {retry_s}, "
                             f"{max_refusals}")
        for name, value in wanted.items():
            mav.param_id_bytes(name)
            if not math.isfinite(value):
                raise ValueError(f"parameter {name}: the firmware refuses {value}")
        self.wanted = {name: as_float32(float(value)) for name, value in wanted.items()}
        self.retry_s = retry_s
        self.max_refusals = max_refusals
        self.target: tuple[int, int] | None = None
        self.params: dict[str, ParamStatus] = {}
        self.applies = 0        # times the whole set was (re)started: connects and reboots
        self._seq = 0
        self.reset()

    def reset(self) -> None:
        """Everything unconfirmed, the sensor's identity unknown (reconnect or reboot)."""
        self.target = None
        self.params = {name: ParamStatus(name, value) for name, value in self.wanted.items()}
        self.applies += 1

    def saw_sensor(self, sysid: int, compid: int) -> None:
        """A frame from the sensor arrived: it is up, and this is the address to set."""
        if self.target is None:
            self.target = (sysid, compid)

    @property
    def confirmed(self) -> bool:
        return all(p.state == CONFIRMED for p in self.params.values())

    def pending(self) -> list[ParamStatus]:
        return [p for p in self.params.values() if p.state != CONFIRMED]

    def outgoing(self, now: float) -> list[bytes]:
        """PARAM_SET frames due at time ``now`` (s, monotonic)."""
        if self.target is None:
            return []
        out = []
        for p in self.params.values():
            if p.state in (CONFIRMED, REFUSED):
                continue
            if p.last_sent is not None and now - p.last_sent < self.retry_s:
                continue
            out.append(mav.pack_param_set(p.name, p.wanted, self._seq, *self.target))
            self._seq = (self._seq + 1) & 0xFF
            p.state, p.last_sent = WAITING, now
            p.sets_sent += 1
        return out

    def on_param_value(self, msg: mav.ParamValue, now: float | None = None) -> None:
        """A PARAM_VALUE from the sensor (at time ``now``, s): the read-back of a parameter we
        want, or another."""
        p = self.params.get(msg.param_id)
        if p is None:
            return
        p.reported = float(msg.param_value)
        if as_float32(p.reported) == p.wanted:
            if p.state != CONFIRMED:
                p.state, p.confirmed_at = CONFIRMED, now
            return
        if p.state == WAITING:           # the answer to our PARAM_SET: not taken
            p.refusals += 1
            p.state = REFUSED if p.refusals >= self.max_refusals else WAITING
        elif p.state == CONFIRMED:       # changed since (another host, or a reboot)
            p.state, p.last_sent = UNSENT, None

    def value(self, name: str) -> float | None:
        """The value the sensor last reported for a wanted parameter (None: not yet)."""
        p = self.params.get(name)
        return None if p is None else p.reported

    def rows(self) -> list[tuple[str, str]]:
        """("param NAME", description) per wanted parameter, for the diagnostics."""
        return [(f"param {p.name}", p.describe()) for p in self.params.values()]
