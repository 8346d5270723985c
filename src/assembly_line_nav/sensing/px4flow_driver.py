"""The PX4Flow driver's decisions, without ROS: bytes in, flow samples out, and the link's status.

:class:`Px4FlowDriver` runs one sensor's stream through the MAVLink parser
(:mod:`~assembly_line_nav.sensing.mavlink_flow`) and the converter
(:mod:`~assembly_line_nav.sensing.optical_flow_velocity`), counts what happened to every flow
frame, and says what the node publishes: the raw fields of every stamped flow frame, and the
velocity of the frames that pass the gates. :meth:`Px4FlowDriver.status` turns the counters into
the diagnostics summary (level, message) and its key/value list. Times are passed in: ``rx_time``
is the host (ROS) time of the read that delivered a frame's last byte, ``wall`` a monotonic
clock for the link watchdogs.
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

#: Diagnostic levels (diagnostic_msgs/DiagnosticStatus OK, WARN, ERROR).
OK, WARN, ERROR = 0, 1, 2
INT16_MAX = 32767
#: Share of the frames since the last report that repeat the previous sequence number above
#: which the sender's counter is "stuck".
STUCK_SEQUENCE_SHARE = 0.5
COUNT_KEYS = ("flow_frames", "published", "low_quality", "no_period", "bad_period",
              "non_finite", "unstamped", "heartbeats", "bridged")


@dataclass(frozen=True)
class FlowSample:
    """One flow frame: its raw fields (OPTICAL_FLOW_RAD as equivalent deci-pixels in the optic
    axes) and its velocity. ``publish_raw``: it has a stamp; ``publish_twist``: and passed."""

    rx_time: float | None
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
    """One sensor's stream: parser, converter, counters (see the module docstring)."""

    def __init__(self, flow: FlowVelocityConfig, accept_v2: bool = True,
                 stale_timeout_s: float = 0.5):
        self.flow = flow
        self.stale_timeout_s = stale_timeout_s
        self.parser = mav.MavlinkFlowParser(accept_v2=accept_v2)
        self.converter = FlowVelocityConverter(flow)
        self.counts = dict.fromkeys(COUNT_KEYS, 0)
        self.last_quality = -1
        self.last_flow_wall: float | None = None
        # counters at the last status report, and its ROS time
        self._mark: dict | None = None

    def reset(self) -> None:
        """The link was (re)opened: forget partial frames, sequence and period history."""
        self.parser.reset()
        self.converter.reset()

    def feed(self, data: bytes, rx_time: float | None, wall: float) -> list[FlowSample]:
        """Samples of the flow frames completed by one read."""
        return self._samples(self.parser.feed(data, rx_time), wall)

    def flush(self, wall: float) -> list[FlowSample]:
        """The link is idle: frames held behind a false start are released."""
        return self._samples(self.parser.flush(), wall)

    def _samples(self, frames, wall: float) -> list[FlowSample]:
        out = []
        for frame in frames:
            sample = self._sample(frame, wall)
            if sample is not None:
                out.append(sample)
        return out

    def _sample(self, frame: mav.MavlinkFrame, wall: float) -> FlowSample | None:
        msg = frame.message
        if isinstance(msg, mav.Heartbeat):
            self.counts["heartbeats"] += 1
            return None
        bridged = self.converter.bridged
        if isinstance(msg, mav.OpticalFlow):
            result = self.converter.convert_optical_flow(msg, frame.lost_before)
            raw = (msg.flow_x, msg.flow_y, msg.flow_comp_m_x, msg.flow_comp_m_y,
                   msg.ground_distance)
        elif isinstance(msg, mav.OpticalFlowRad):
            result = self.converter.convert_optical_flow_rad(msg)
            fx, fy = rad_flow_dpix(msg, self.flow.focal_length_px)
            raw = (_int16(fx), _int16(fy), 0.0, 0.0, msg.distance)
        else:
            return None
        self.counts["bridged"] += self.converter.bridged - bridged
        self.counts["flow_frames"] += 1
        self.last_quality = result.quality
        self.last_flow_wall = wall
        stamped = frame.rx_time is not None and frame.rx_time > 0.0
        if not stamped:
            self.counts["unstamped"] += 1   # sim time has not started: nothing to stamp with
        elif not result.valid:
            self.counts[result.reason] += 1
        else:
            self.counts["published"] += 1
        return FlowSample(frame.rx_time, msg.time_usec, msg.sensor_id, raw[0], raw[1], raw[2],
                          raw[3], msg.quality, raw[4], result, stamped,
                          stamped and result.valid)

    # ----------------------------------------------------------------------------------------
    def status(self, now: float, wall: float, link) -> tuple[int, str, list]:
        """(level, message, [(key, value), ...]) of the diagnostics at ROS time ``now``.

        :param link: the serial reader's :class:`~assembly_line_nav.sensing.serial_link.LinkStats`.
        """
        ps = self.parser.stats
        mark = dict(self.counts, time=now, frames_ok=ps.frames_ok, repeats=ps.seq_repeats)
        last, self._mark = self._mark, mark
        delta = {key: mark[key] - (last[key] if last else mark[key]) for key in mark}
        rate = valid_rate = math.nan
        if last is not None and delta["time"] > 0:
            rate = delta["flow_frames"] / delta["time"]
            valid_rate = delta["published"] / delta["time"]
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
        return level, message, values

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
        if delta["frames_ok"] > 0 and delta["repeats"] > STUCK_SEQUENCE_SHARE * delta["frames_ok"]:
            return WARN, (f"sequence number not advancing ({delta['repeats']} of "
                          f"{delta['frames_ok']} frames repeat it): losses found from time_usec")
        return OK, "streaming"
