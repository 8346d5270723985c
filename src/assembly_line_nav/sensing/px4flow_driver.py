"""The PX4Flow driver's decisions, without ROS: bytes in, flow samples out, and the link's status.

:class:`Px4FlowDriver` runs one sensor's stream through the MAVLink parser
(:mod:`~assembly_line_nav.sensing.mavlink_flow`) and the converter
(:mod:`~assembly_line_nav.sensing.optical_flow_velocity`), counts what happened to every flow
frame, and says what the node publishes: the raw fields of every stamped flow frame, and the
velocity of the frames that pass the gates. :meth:`Px4FlowDriver.status` turns the counters into
the diagnostics summary (level, message) and its key/value list. Times are passed in: ``rx_time``
is the host (ROS) time of the read that delivered a frame's last byte, ``wall`` a monotonic
clock for the link watchdogs and the parameter retries.

As the firmware behaves (PX4/Flow master):

* **One message per cycle.** The firmware sends OPTICAL_FLOW and then OPTICAL_FLOW_RAD of the
  same integration every cycle. OPTICAL_FLOW_RAD is used (its flow is integrated over the
  frames that matched and comes with that time, ``integration_time_us``; OPTICAL_FLOW sums
  zeros for the frames that did not and carries the last frame's quality). Once an
  OPTICAL_FLOW_RAD has been seen, OPTICAL_FLOW frames are duplicates: counted and dropped; a
  sensor that sends only OPTICAL_FLOW (older firmware) is read from those, also when
  OPTICAL_FLOW_RAD stops (after :data:`RAD_LOST_AFTER` OPTICAL_FLOW frames in a row).
  ``flow_message`` forces one of the two.
* **Stamps.** Each measurement is stamped at the middle of the interval it integrates, on the
  host clock: the sensor's ``time_usec`` (32-bit, wrapping, restarting at boot) through a
  :class:`~assembly_line_nav.sensing.sensor_clock.SensorClockFilter` fed with the receive
  times, minus half the integration time (OPTICAL_FLOW: half the period).
* **Firmware parameters.** The board boots with its defaults every time (10 Hz, image stream
  on): a :class:`~assembly_line_nav.sensing.px4flow_params.FirmwareConfigurator` sets the
  wanted values by PARAM_SET once the sensor's first frame arrived, confirms each by its
  PARAM_VALUE, and starts again on every reconnect (:meth:`Px4FlowDriver.reset`) and when the
  sensor clock says the board rebooted. :meth:`Px4FlowDriver.outgoing` gives the bytes to write.
* **Image stream.** DATA_TRANSMISSION_HANDSHAKE / ENCAPSULATED_DATA frames (``USB_SEND_VIDEO``
  1, ~90 kB/s) are parsed like any frame and only counted; flow frames between them are not
  lost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from assembly_line_nav.sensing import mavlink_flow as mav
from assembly_line_nav.sensing.optical_flow_velocity import (
    FlowVelocity,
    FlowVelocityConfig,
    FlowVelocityConverter,
    rad_flow_dpix,
)
from assembly_line_nav.sensing.px4flow_params import (
    CONFIRMED,
    RATE_PARAM,
    VIDEO_PARAM,
    FirmwareConfigurator,
)
from assembly_line_nav.sensing.sensor_clock import SensorClockFilter

#: Diagnostic levels (diagnostic_msgs/DiagnosticStatus OK, WARN, ERROR).
OK, WARN, ERROR = 0, 1, 2
INT16_MAX = 32767
#: Share of the frames since the last report that repeat the previous sequence number above
#: which the sender's counter is "stuck".
STUCK_SEQUENCE_SHARE = 0.5
COUNT_KEYS = ("flow_frames", "published", "low_quality", "no_period", "bad_period",
              "non_finite", "unstamped", "heartbeats", "bridged", "duplicates", "image_frames",
              "image_bytes", "parameter_values", "sensor_reboots")
#: OPTICAL_FLOW frames in a row without an OPTICAL_FLOW_RAD after which the sensor is taken to
#: send OPTICAL_FLOW only.
RAD_LOST_AFTER = 3
FLOW_MESSAGES = ("auto", "rad", "optical_flow")
#: Image frames this long after USB_SEND_VIDEO 0 was confirmed mean the stream is still on, s.
IMAGE_GRACE_S = 1.0


@dataclass(frozen=True)
class FlowSample:
    """One flow frame: its raw fields (OPTICAL_FLOW_RAD as equivalent deci-pixels in the optic
    axes) and its velocity. ``publish_raw``: it has a stamp; ``publish_twist``: and passed."""

    rx_time: float | None
    stamp: float | None      # host time of the middle of the integration interval
    time_usec: int
    sensor_id: int
    flow_x: int
    flow_y: int
    flow_comp_m_x: float
    flow_comp_m_y: float
    quality: int
    ground_distance: float
    velocity: FlowVelocity
    publish_raw: bool
    publish_twist: bool


def _int16(value: float) -> int:
    if not math.isfinite(value):
        return 0
    return int(max(-INT16_MAX, min(INT16_MAX, round(value))))


class Px4FlowDriver:
    """One sensor's stream: parser, converter, clock, firmware parameters, counters (see the
    module docstring).

    :param firmware_params: {name: value} to set on the sensor at every connect and reboot
        (empty: the sensor is left as it booted).
    :param param_retry_s: PARAM_SET repeated after this long without the wanted read-back, s.
    :param flow_message: ``auto``, ``rad`` or ``optical_flow`` (see the module docstring).
    :param clock_window_s: the clock filter's window, s.
    """

    def __init__(self, flow: FlowVelocityConfig, accept_v2: bool = True,
                 stale_timeout_s: float = 0.5, firmware_params: dict | None = None,
                 param_retry_s: float = 1.5, flow_message: str = "auto",
                 clock_window_s: float = 2.0):
        if flow_message not in FLOW_MESSAGES:
            raise ValueError(f"flow_message must be one of {FLOW_MESSAGES}, got {flow_message!r}")
        self.flow = flow
        self.stale_timeout_s = stale_timeout_s
        self.flow_message = flow_message
        self.parser = mav.MavlinkFlowParser(accept_v2=accept_v2)
        self.converter = FlowVelocityConverter(flow)
        self.clock = SensorClockFilter(window_s=clock_window_s)
        self.params = FirmwareConfigurator(dict(firmware_params or {}), retry_s=param_retry_s)
        self.counts = dict.fromkeys(COUNT_KEYS, 0)
        self.last_quality = -1
        self.last_flow_wall: float | None = None
        self.last_image_wall: float | None = None
        self.used_message = "none yet"
        self._rad_seen = False
        self._of_since_rad = 0
        # counters at the last status report, and its ROS time
        self._mark: dict | None = None

    def reset(self) -> None:
        """The link was (re)opened: forget partial frames, sequence, period and clock history,
        and set the firmware parameters again (a replugged board has rebooted)."""
        self.parser.reset()
        self.converter.reset()
        self.clock.reset()
        self.params.reset()
        self._rad_seen = False
        self._of_since_rad = 0

    def feed(self, data: bytes, rx_time: float | None, wall: float) -> list[FlowSample]:
        """Samples of the flow frames completed by one read."""
        return self._samples(self.parser.feed(data, rx_time), wall)

    def flush(self, wall: float) -> list[FlowSample]:
        """The link is idle: frames held behind a false start are released."""
        return self._samples(self.parser.flush(), wall)

    def outgoing(self, wall: float) -> list[bytes]:
        """Frames to write to the sensor now (PARAM_SET)."""
        return self.params.outgoing(wall)

    def _samples(self, frames, wall: float) -> list[FlowSample]:
        out = []
        for frame in frames:
            sample = self._sample(frame, wall)
            if sample is not None:
                out.append(sample)
        return out

    def _other_frame(self, frame: mav.MavlinkFrame, wall: float) -> None:
        """Frames that carry no flow: counted, parameters and identity taken."""
        msg = frame.message
        if isinstance(msg, mav.Heartbeat):
            self.counts["heartbeats"] += 1
            self.params.saw_sensor(frame.sysid, frame.compid)
        elif isinstance(msg, mav.ParamValue):
            self.counts["parameter_values"] += 1
            self.params.on_param_value(msg, wall)
        elif frame.msgid in mav.IMAGE_MSG_IDS:
            self.counts["image_frames"] += 1
            self.counts["image_bytes"] += frame.size
            self.last_image_wall = wall

    def _duplicate(self, msg) -> bool:
        """This flow frame is the other message of a cycle already used (or to be used)."""
        if isinstance(msg, mav.OpticalFlowRad):
            self._rad_seen, self._of_since_rad = True, 0
            return self.flow_message == "optical_flow"
        if self.flow_message != "auto":
            return self.flow_message == "rad"
        self._of_since_rad += 1
        return self._rad_seen and self._of_since_rad < RAD_LOST_AFTER

    def _observe_clock(self, frame: mav.MavlinkFrame, time_usec: int) -> None:
        """Feed the clock filter; a sensor clock that jumped means the board rebooted."""
        if self.clock.observe(time_usec, frame.rx_time):
            self.counts["sensor_reboots"] += 1
            self.converter.reset()
            self.params.reset()

    def _stamp(self, msg, result: FlowVelocity) -> float | None:
        """Host time of the middle of the message's integration interval."""
        end_us = self.clock.unwrap_us(msg.time_usec)
        if isinstance(msg, mav.OpticalFlowRad):
            half_us = 0.5 * msg.integration_time_us
        else:
            half_us = 0.5e6 * result.period_s if math.isfinite(result.period_s) else 0.0
        return self.clock.host_time(end_us - half_us)

    def _sample(self, frame: mav.MavlinkFrame, wall: float) -> FlowSample | None:
        msg = frame.message
        if not isinstance(msg, (mav.OpticalFlow, mav.OpticalFlowRad)):
            self._other_frame(frame, wall)
            return None
        if self._duplicate(msg):
            self.counts["duplicates"] += 1
            return None
        stamped = frame.rx_time is not None and frame.rx_time > 0.0
        if stamped:
            self._observe_clock(frame, msg.time_usec)
        self.params.saw_sensor(frame.sysid, frame.compid)
        result, raw = self._convert(frame, msg)
        self.counts["flow_frames"] += 1
        self.last_quality = result.quality
        self.last_flow_wall = wall
        if not stamped:
            self.counts["unstamped"] += 1   # sim time has not started: nothing to stamp with
        elif not result.valid:
            self.counts[result.reason] += 1
        else:
            self.counts["published"] += 1
        stamp = self._stamp(msg, result) if stamped else None
        return FlowSample(frame.rx_time, stamp, msg.time_usec, msg.sensor_id, raw[0], raw[1],
                          raw[2], raw[3], msg.quality, raw[4], result, stamped,
                          stamped and result.valid)

    def _convert(self, frame: mav.MavlinkFrame, msg) -> tuple[FlowVelocity, tuple]:
        bridged = self.converter.bridged
        if isinstance(msg, mav.OpticalFlow):
            self.used_message = "OPTICAL_FLOW"
            result = self.converter.convert_optical_flow(msg, frame.lost_before)
            raw = (msg.flow_x, msg.flow_y, msg.flow_comp_m_x, msg.flow_comp_m_y,
                   msg.ground_distance)
        else:
            self.used_message = "OPTICAL_FLOW_RAD"
            result = self.converter.convert_optical_flow_rad(msg)
            fx, fy = rad_flow_dpix(msg, self.flow.focal_length_px)
            raw = (_int16(fx), _int16(fy), 0.0, 0.0, msg.distance)
        self.counts["bridged"] += self.converter.bridged - bridged
        return result, raw

    # ----------------------------------------------------------------------------------------
    def configured_rate_hz(self) -> float | None:
        """The BFLOW_RATE this driver sets (None: it sets none)."""
        return self.params.wanted.get(RATE_PARAM)

    def param_summary(self) -> str:
        """``confirmed``, ``none wanted`` or the names not confirmed yet."""
        if not self.params.params:
            return "none wanted"
        pending = self.params.pending()
        if not pending:
            return "confirmed"
        return "not confirmed: " + ", ".join(f"{p.name} ({p.state})" for p in pending)

    def status(self, now: float, wall: float, link) -> tuple[int, str, list]:
        """(level, message, [(key, value), ...]) of the diagnostics at ROS time ``now``.

        :param link: the serial reader's :class:`~assembly_line_nav.sensing.serial_link.LinkStats`.
        """
        ps = self.parser.stats
        mark = dict(self.counts, time=now, frames_ok=ps.frames_ok, repeats=ps.seq_repeats)
        last, self._mark = self._mark, mark
        delta = {key: mark[key] - (last[key] if last else mark[key]) for key in mark}
        rate = valid_rate = image_rate = math.nan
        if last is not None and delta["time"] > 0:
            rate = delta["flow_frames"] / delta["time"]
            valid_rate = delta["published"] / delta["time"]
            image_rate = delta["image_bytes"] / delta["time"] / 1000.0
        age = None if self.last_flow_wall is None else wall - self.last_flow_wall
        level, message = self._summary(link, age, delta)
        values = [
            ("link state", "connected" if link.connected else "disconnected"),
            ("opens", link.opens), ("disconnects", link.disconnects),
            ("open failures", link.open_failures), ("silence reopens", link.silence_reopens),
            ("last link error", link.last_error),
            ("flow rate (Hz)", f"{rate:.1f}"), ("valid rate (Hz)", f"{valid_rate:.1f}"),
            ("seconds since flow frame", "never" if age is None else f"{age:.2f}"),
            ("last quality", self.last_quality), ("frames ok", ps.frames_ok),
            ("crc errors", ps.crc_errors), ("garbage bytes", ps.garbage_bytes),
            ("length errors", ps.length_errors), ("unknown ids", ps.unknown_ids),
            ("sequence gaps", ps.seq_gaps), ("sequence repeats", ps.seq_repeats),
        ]
        values += [(key.replace("_", " "), value) for key, value in self.counts.items()]
        values += self._firmware_rows(image_rate)
        return level, message, values

    def _firmware_rows(self, image_rate: float) -> list[tuple[str, object]]:
        rate = self.configured_rate_hz()
        offset = self.clock.offset_s
        rows = [("flow message", self.used_message),
                ("firmware params", self.param_summary()),
                ("configured rate (Hz)", "not set" if rate is None else f"{rate:g}"),
                ("image stream (kB/s)", f"{image_rate:.1f}"),
                ("clock offset (s)", "unknown" if offset is None else f"{offset:.6f}"),
                ("clock wraps", self.clock.wraps), ("clock restarts", self.clock.restarts)]
        return rows + self.params.rows()

    def _video_still_on(self) -> bool:
        """Image frames keep coming although USB_SEND_VIDEO 0 was read back (a second
        after it: the bytes already on their way are not held against it)."""
        video = self.params.params.get(VIDEO_PARAM)
        if video is None or video.state != CONFIRMED or video.wanted != 0.0:
            return False
        last, since = self.last_image_wall, video.confirmed_at
        return last is not None and since is not None and last > since + IMAGE_GRACE_S

    def _summary(self, link, age, delta) -> tuple[int, str]:
        """Level and message: the first of these that holds."""
        min_q = self.flow.min_quality
        stamped = delta["flow_frames"] - delta["unstamped"]
        if not link.connected:
            return ERROR, f"link down: {link.last_error or 'not opened'}"
        if age is None or age > self.stale_timeout_s:
            return WARN, "connected, no flow frames"
        if self.last_quality < min_q:
            return WARN, f"low quality {self.last_quality} < {min_q}"
        if stamped > 0 and delta["published"] == 0:
            reasons = ", ".join(f"{key.replace('_', ' ')} {delta[key]}" for key in
                                ("no_period", "bad_period", "non_finite") if delta[key])
            return ERROR, f"{stamped} flow frames but no velocity ({reasons})"
        if not self.params.confirmed:
            return WARN, "firmware parameters " + self.param_summary()
        if self._video_still_on():
            return WARN, f"image stream still on ({delta['image_frames']} image frames)"
        if delta["frames_ok"] > 0 and delta["repeats"] > STUCK_SEQUENCE_SHARE * delta["frames_ok"]:
            return WARN, (f"sequence number not advancing ({delta['repeats']} of "
                          f"{delta['frames_ok']} frames repeat it): losses found from time_usec")
        return OK, "streaming"
