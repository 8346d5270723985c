"""ground_truth_encoder: treadmill surface speed from an Arduino counting a quadrature encoder.

The encoder sits on a free wheel that rolls on the belt; the Arduino sketch in
``firmware/ground_truth_encoder`` sends ``$ENC,<seq>,<micros>,<ticks>*<crc>`` lines
(:mod:`assembly_line_nav.sensing.encoder_protocol`). The speed is the change of the cumulative count
over the device's own clock, so serial latency and lost lines do not bias it; counter wraps,
device resets (an Uno resets when the port opens) and gaps are handled. The port is reopened
with backoff after unplugging; the node never exits for a link error.

:ROS Parameters:
    ``~port`` (str, default ``/dev/ttyACM1``): serial device.
    ``~baud`` (int, default 115200): must match the sketch.
    ``~ticks_per_rev`` (float, default 2000): counts per wheel revolution as the sketch counts
    them (x4 decoding: 4 x encoder lines; 500-line encoder = 2000).
    ``~wheel_radius_m`` (float, default 0.025): radius of the measuring wheel, m.
    ``~frame_id`` (str, default ``line_belt``): frame whose +x is the belt's forward direction.
    ``~direction`` (int, +1 or -1, default +1): sign so that forward belt motion is positive.
    ``~window_s`` (float, default 0.1): speed averaged over at least this much device time, s.
    ``~max_sample_gap_s`` (float, default 0.5): longer gaps restart the estimate, s.
    ``~stamp_at_window_centre`` (bool, default true): stamp = receive time - window/2 (the
    middle of the interval the speed averages); false: the receive time.
    ``~reconnect_backoff_min_s`` / ``~reconnect_backoff_max_s`` (float, default 0.1 / 5.0):
    reopen backoff, s.
    ``~silence_timeout_s`` (float, default 2.0): reopen after this long without bytes, s.

:ROS Subscribers:
    none (``/clock`` under ``/use_sim_time``).

:ROS Publishers:
    ``surface_speed`` (geometry_msgs/TwistStamped, frame ``~frame_id``): linear.x = belt
    surface speed along the belt, m/s; stamped with host (ROS) time.
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): link state, line rate, checksum errors,
    malformed lines, sequence gaps, device resets, last speed and its resolution.
"""

from __future__ import annotations

import math
import re
import sys
import time

import diagnostic_updater
import rospy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import TwistStamped

from assembly_line_nav.ros.node import node_main
from assembly_line_nav.sensing.encoder_protocol import (
    EncoderBoot,
    EncoderLineParser,
    EncoderSample,
    SurfaceSpeedEstimator,
)
from assembly_line_nav.sensing.serial_link import ReconnectingSerialReader, pyserial_opener

FRAME_ID_RE = re.compile(r"^[A-Za-z0-9_]+(/[A-Za-z0-9_]+)*$")


class ConfigError(ValueError):
    """A parameter is missing or out of range; the message says what to fix."""


def _param(name, default, kind):
    value = rospy.get_param("~" + name, default)
    if kind is bool:
        if isinstance(value, bool):
            return value
        raise ConfigError(f"~{name} must be true or false, got {value!r}")
    try:
        return kind(value)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"~{name} must be a {kind.__name__}, got {value!r}") from exc


KNOWN_PARAMS = {
    "port", "baud", "ticks_per_rev", "wheel_radius_m", "frame_id", "direction", "window_s",
    "max_sample_gap_s", "stamp_at_window_centre", "reconnect_backoff_min_s",
    "reconnect_backoff_max_s", "silence_timeout_s", "diagnostic_period",
}


def read_config():
    unknown = sorted(set(rospy.get_param("~", {})) - KNOWN_PARAMS)
    if unknown:
        raise ConfigError(f"unknown parameters {unknown} (typo?); known: {sorted(KNOWN_PARAMS)}")
    cfg = {
        "port": _param("port", "/dev/ttyACM1", str),
        "baud": _param("baud", 115200, int),
        "frame_id": _param("frame_id", "line_belt", str),
        "stamp_at_centre": _param("stamp_at_window_centre", True, bool),
        "backoff_min_s": _param("reconnect_backoff_min_s", 0.1, float),
        "backoff_max_s": _param("reconnect_backoff_max_s", 5.0, float),
        "silence_timeout_s": _param("silence_timeout_s", 2.0, float),
    }
    if cfg["frame_id"].startswith("/") or not FRAME_ID_RE.match(cfg["frame_id"]):
        raise ConfigError(f"~frame_id {cfg['frame_id']!r} must be a tf frame name without a "
                          "leading '/'")
    if cfg["baud"] <= 0:
        raise ConfigError(f"~baud must be > 0, got {cfg['baud']}")
    try:
        cfg["estimator"] = SurfaceSpeedEstimator(
            ticks_per_rev=_param("ticks_per_rev", 2000.0, float),
            wheel_radius_m=_param("wheel_radius_m", 0.025, float),
            window_s=_param("window_s", 0.1, float),
            max_sample_gap_s=_param("max_sample_gap_s", 0.5, float),
            direction=_param("direction", 1, int))
        cfg["reader"] = ReconnectingSerialReader(
            pyserial_opener(cfg["port"], cfg["baud"]), backoff_min_s=cfg["backoff_min_s"],
            backoff_max_s=cfg["backoff_max_s"], silence_timeout_s=cfg["silence_timeout_s"])
    except ValueError as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(str(exc)) from exc
    return cfg


class GroundTruthEncoderNode:
    def __init__(self, cfg):
        self.cfg = cfg
        self.reader: ReconnectingSerialReader = cfg["reader"]
        self.estimator: SurfaceSpeedEstimator = cfg["estimator"]
        self.parser = EncoderLineParser()
        self.pub = rospy.Publisher("surface_speed", TwistStamped, queue_size=10)
        self.generation = 0
        self.was_connected = False
        self.samples = 0
        self.published = 0
        self.unstamped = 0
        self.last_speed = math.nan
        self.last_resolution = math.nan
        self.last_sample_wall: float | None = None
        self._rate_mark = (None, 0)
        self.updater = diagnostic_updater.Updater()
        self.updater.setHardwareID(f"ground-truth encoder on {cfg['port']}")
        self.updater.add("ground truth encoder", self.diagnose)
        rospy.on_shutdown(self.reader.close)

    def spin(self):
        while not rospy.is_shutdown():
            data = self.reader.read()
            if self.reader.generation != self.generation:
                self.generation = self.reader.generation
                self.parser.reset()
                self.estimator.reset()
                rospy.loginfo("ground_truth_encoder: opened %s", self.cfg["port"])
            if self.was_connected and not self.reader.connected:
                rospy.logwarn("ground_truth_encoder: link to %s lost (%s); reconnecting",
                              self.cfg["port"], self.reader.stats.last_error)
            self.was_connected = self.reader.connected
            if data:
                stamp = rospy.Time.now()
                for item in self.parser.feed(data, stamp.to_sec()):
                    self.handle(item, stamp)
            self.updater.update()

    def handle(self, item, stamp):
        if isinstance(item, EncoderBoot):
            rospy.loginfo("ground_truth_encoder: device booted (protocol %d)", item.version)
            self.estimator.reset()
            return
        if not isinstance(item, EncoderSample):
            return
        self.samples += 1
        self.last_sample_wall = time.monotonic()
        speed = self.estimator.add(item)
        if speed is None:
            return
        self.last_speed = speed.speed_mps
        self.last_resolution = speed.resolution_mps
        if stamp.is_zero():
            self.unstamped += 1
            return
        out = TwistStamped()
        out.header.frame_id = self.cfg["frame_id"]
        if self.cfg["stamp_at_centre"] and stamp.to_sec() > speed.window_s / 2:
            out.header.stamp = stamp - rospy.Duration.from_sec(speed.window_s / 2)
        else:
            out.header.stamp = stamp
        out.twist.linear.x = speed.speed_mps
        self.pub.publish(out)
        self.published += 1

    def diagnose(self, stat):
        ps = self.parser.stats
        ls = self.reader.stats
        now = rospy.Time.now().to_sec()
        t0, n0 = self._rate_mark
        rate = (self.samples - n0) / (now - t0) if t0 is not None and now > t0 else math.nan
        self._rate_mark = (now, self.samples)
        age = None if self.last_sample_wall is None else time.monotonic() - self.last_sample_wall
        if not self.reader.connected:
            stat.summary(DiagnosticStatus.ERROR, f"link down: {ls.last_error or 'not opened'}")
        elif age is None or age > 0.5:
            stat.summary(DiagnosticStatus.WARN, "connected, no samples")
        else:
            stat.summary(DiagnosticStatus.OK, "streaming")
        stat.add("port", self.cfg["port"])
        stat.add("link state", "connected" if self.reader.connected else "disconnected")
        stat.add("opens", ls.opens)
        stat.add("disconnects", ls.disconnects)
        stat.add("last link error", ls.last_error)
        stat.add("line rate (Hz)", f"{rate:.1f}")
        stat.add("lines ok", ps.lines_ok)
        stat.add("checksum errors", ps.checksum_errors)
        stat.add("malformed lines", ps.malformed_lines + ps.overlong_lines)
        stat.add("garbage bytes", ps.garbage_bytes)
        stat.add("sequence gaps", ps.seq_gaps)
        stat.add("device boots", ps.boots)
        stat.add("estimate restarts", self.estimator.resets)
        stat.add("published", self.published)
        stat.add("unstamped", self.unstamped)
        stat.add("last speed (m/s)", f"{self.last_speed:.4f}")
        stat.add("speed resolution (m/s)", f"{self.last_resolution:.5f}")
        return stat


@node_main
def main():
    rospy.init_node("ground_truth_encoder")
    try:
        cfg = read_config()
    except ConfigError as exc:
        rospy.logfatal("ground_truth_encoder: bad configuration: %s", exc)
        sys.exit(2)
    node = GroundTruthEncoderNode(cfg)
    rospy.loginfo("ground_truth_encoder: reading %s at %d baud", cfg["port"], cfg["baud"])
    node.spin()
