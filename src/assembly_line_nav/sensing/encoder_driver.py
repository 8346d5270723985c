"""The ground-truth encoder driver's decisions, without ROS: bytes in, stamped speeds out.

:class:`EncoderDriver` runs the Arduino's lines through :class:`EncoderLineParser` and
:class:`SurfaceSpeedEstimator` (:mod:`~assembly_line_nav.sensing.encoder_protocol`), restarts the
estimate when the device boots, decides each speed's stamp (the middle of the averaging window,
or the receive time) and makes the diagnostics summary. Times are passed in: ``rx_time`` is the
host (ROS) time of the read, ``wall`` a monotonic clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from assembly_line_nav.sensing.encoder_protocol import (
    EncoderBoot,
    EncoderLineParser,
    EncoderSample,
    SurfaceSpeedEstimator,
)
from assembly_line_nav.sensing.px4flow_driver import ERROR, OK, WARN

#: Diagnostics WARN after this long without a sample line (wall time), s.
STALE_SAMPLE_S = 0.5


@dataclass(frozen=True)
class StampedSpeed:
    """A belt speed (m/s) to publish with stamp ``stamp_s`` (host time, s)."""

    stamp_s: float
    speed_mps: float


class EncoderDriver:
    """One encoder's stream: parser, estimator, counters (see the module docstring)."""

    def __init__(self, estimator: SurfaceSpeedEstimator, stamp_at_centre: bool = True):
        self.estimator = estimator
        self.stamp_at_centre = stamp_at_centre
        self.parser = EncoderLineParser()
        self.samples = 0
        self.published = 0
        self.unstamped = 0
        self.last_speed = math.nan
        self.last_resolution = math.nan
        self.last_sample_wall: float | None = None
        self.boot_versions: list[int] = []   # protocol versions announced, for the node's log
        self._mark: tuple | None = None      # (ros time, samples) at the last status report

    def reset(self) -> None:
        """The link was (re)opened."""
        self.parser.reset()
        self.estimator.reset()

    def feed(self, data: bytes, rx_time: float, wall: float) -> list[StampedSpeed]:
        out = []
        for item in self.parser.feed(data, rx_time):
            if isinstance(item, EncoderBoot):
                self.boot_versions.append(item.version)
                self.estimator.reset()
            elif isinstance(item, EncoderSample):
                speed = self._speed(item, rx_time, wall)
                if speed is not None:
                    out.append(speed)
        return out

    def _speed(self, sample: EncoderSample, rx_time: float, wall: float) -> StampedSpeed | None:
        self.samples += 1
        self.last_sample_wall = wall
        speed = self.estimator.add(sample)
        if speed is None:
            return None
        self.last_speed = speed.speed_mps
        self.last_resolution = speed.resolution_mps
        if not rx_time > 0.0:
            self.unstamped += 1   # sim time has not started
            return None
        stamp = rx_time
        if self.stamp_at_centre and rx_time > speed.window_s / 2:
            stamp = rx_time - speed.window_s / 2
        self.published += 1
        return StampedSpeed(stamp, speed.speed_mps)

    def status(self, now: float, wall: float, link) -> tuple[int, str, list]:
        """(level, message, [(key, value), ...]) of the diagnostics at ROS time ``now``."""
        ps = self.parser.stats
        last, self._mark = self._mark, (now, self.samples)
        rate = math.nan
        if last is not None and now > last[0]:
            rate = (self.samples - last[1]) / (now - last[0])
        age = None if self.last_sample_wall is None else wall - self.last_sample_wall
        if not link.connected:
            level, message = ERROR, f"link down: {link.last_error or 'not opened'}"
        elif age is None or age > STALE_SAMPLE_S:
            level, message = WARN, "connected, no samples"
        else:
            level, message = OK, "streaming"
        values = [
            ("link state", "connected" if link.connected else "disconnected"),
            ("opens", link.opens), ("disconnects", link.disconnects),
            ("open failures", link.open_failures), ("last link error", link.last_error),
            ("line rate (Hz)", f"{rate:.1f}"), ("lines ok", ps.lines_ok),
            ("checksum errors", ps.checksum_errors),
            ("malformed lines", ps.malformed_lines + ps.overlong_lines),
            ("garbage bytes", ps.garbage_bytes), ("sequence gaps", ps.seq_gaps),
            ("device boots", ps.boots), ("estimate restarts", self.estimator.resets),
            ("published", self.published), ("unstamped", self.unstamped),
            ("last speed (m/s)", f"{self.last_speed:.4f}"),
            ("speed resolution (m/s)", f"{self.last_resolution:.5f}"),
        ]
        return level, message, values
