"""px4flow_node: one downward PX4Flow optic-flow sensor over serial (USB CDC or UART).

Reads MAVLink OPTICAL_FLOW / OPTICAL_FLOW_RAD frames with the package's own parser
(:mod:`assembly_line_nav.sensing.mavlink_flow`), converts the flow to the velocity of the ground
relative to the sensor with the *fixed mounting height* (not the sonar), and publishes it in the
sensor's frame. Axis convention: see :mod:`~assembly_line_nav.sensing.optical_flow_velocity`
(optic frame
x forward, y right, z down; the sensor's flow_x axis along +x, flow_y along +y). Survives
unplugging: the port is reopened with exponential backoff, the node never exits for a link
error. Run one instance per sensor, in the sensor's namespace (launch/px4flow.launch).

:ROS Parameters:
    ``~port`` (str, default ``/dev/ttyACM0``): serial device; prefer ``/dev/serial/by-path``
    names, all PX4Flows report the same USB serial number.
    ``~baud`` (int, default 115200): baud rate (ignored by USB CDC).
    ``~frame_id`` (str, default: last component of the node's namespace, e.g. ``optic_fl``):
    frame of the published twist; no leading slash.
    ``~mount_height_m`` (float, default 0.184): sensor height above the floor, m.
    ``~focal_length_px`` (float, default 666.67 = 16 mm lens / 24 um binned pixels): focal
    length in the pixels the flow is measured in. Alternatively give ``~focal_length_mm``
    together with ``~pixel_size_um`` (binned pitch: 24 um on a PX4Flow), not both forms.
    ``~min_quality`` (int 0..255, default 50): frames below this quality are not published on
    ``twist`` (they are counted; PX4Flow quality is 0 or >= 112 in steps of ~10).
    ``~velocity_sigma_mps`` (float, default 0.03): velocity noise (1 sigma) at quality 255,
    m/s; scaled by sqrt(255/quality) in the covariance.
    ``~max_period_s`` (float, default 0.5): frames covering a longer time are not used, s.
    ``~period_mode`` (str, default ``measured``): T from consecutive ``time_usec``
    (``measured``) or from their running mean (``smoothed``, for firmware stamping in ms).
    ``~reconnect_backoff_min_s`` / ``~reconnect_backoff_max_s`` (float, default 0.1 / 5.0):
    wait before reopening the port after a failure, doubled per failure up to the max, s.
    ``~silence_timeout_s`` (float, default 2.0): reopen the port after this long without a
    byte (wall time), s; 0 disables.
    ``~stale_timeout_s`` (float, default 0.5): diagnostics WARN after this long without a flow
    frame (wall time), s.
    ``~accept_mavlink_v2`` (bool, default true): accept MAVLink v2 frames too.

:ROS Subscribers:
    none (``/clock`` under ``/use_sim_time``).

:ROS Publishers:
    ``twist`` (geometry_msgs/TwistWithCovarianceStamped, frame ``~frame_id``): linear.x/y =
    velocity of the ground relative to the sensor, m/s; covariance row-major, x/y variance from
    the noise model, 1e6 for the unmeasured z and angular terms. Stamped with the host receive
    time (``rospy.Time.now()``, sim time under ``/use_sim_time``). Only frames that pass the
    quality gate and have a known period.
    ``opt_flow`` (assembly_line_nav/OpticalFlowRaw): the raw fields of every flow frame
    (OPTICAL_FLOW_RAD is expressed as equivalent deci-pixels), same stamp, for bags.
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): link state, rate, CRC errors, garbage
    bytes, length errors, unknown ids, sequence gaps, last quality, gated frames.
"""

from __future__ import annotations

import math
import re
import sys
import time

import diagnostic_updater
import rospy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import TwistWithCovarianceStamped

from assembly_line_nav.msg import OpticalFlowRaw
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.sensing import mavlink_flow as mav
from assembly_line_nav.sensing.optical_flow_velocity import (
    DEFAULT_FOCAL_LENGTH_PX,
    DEFAULT_MOUNT_HEIGHT_M,
    FlowVelocityConfig,
    FlowVelocityConverter,
    focal_length_px_from_mm,
    twist_covariance,
)
from assembly_line_nav.sensing.serial_link import ReconnectingSerialReader, pyserial_opener

FRAME_ID_RE = re.compile(r"^[A-Za-z0-9_]+(/[A-Za-z0-9_]+)*$")
INT16_MAX = 32767


class ConfigError(ValueError):
    """A parameter is missing or out of range; the message says what to fix."""


def _param(name: str, default, kind):
    value = rospy.get_param("~" + name, default)
    try:
        if kind is bool:
            if not isinstance(value, bool):
                raise TypeError
            return value
        if kind is int and isinstance(value, float) and not value.is_integer():
            raise TypeError
        return kind(value)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"~{name} must be a {kind.__name__}, got {value!r}") from exc


def check_frame_id(frame_id: str) -> str:
    if frame_id.startswith("/"):
        raise ConfigError(f"~frame_id {frame_id!r}: drop the leading '/' (tf2 rejects it)")
    if not FRAME_ID_RE.match(frame_id):
        raise ConfigError(f"~frame_id {frame_id!r} must be a non-empty tf frame name "
                          "(letters, digits, '_', '/' between parts)")
    return frame_id


KNOWN_PARAMS = {
    "port", "baud", "frame_id", "mount_height_m", "focal_length_px", "focal_length_mm",
    "pixel_size_um", "min_quality", "velocity_sigma_mps", "max_period_s",
    "reconnect_backoff_min_s", "reconnect_backoff_max_s", "silence_timeout_s", "stale_timeout_s",
    "accept_mavlink_v2", "diagnostic_period", "period_mode",
}


def read_config():
    """All parameters, validated; raises ConfigError."""
    unknown = sorted(set(rospy.get_param("~", {})) - KNOWN_PARAMS)
    if unknown:
        raise ConfigError(f"unknown parameters {unknown} (typo?); known: {sorted(KNOWN_PARAMS)}")
    ns_tail = rospy.get_namespace().strip("/").split("/")[-1]
    cfg = {
        "port": _param("port", "/dev/ttyACM0", str),
        "baud": _param("baud", 115200, int),
        "frame_id": check_frame_id(_param("frame_id", ns_tail, str)),
        "backoff_min_s": _param("reconnect_backoff_min_s", 0.1, float),
        "backoff_max_s": _param("reconnect_backoff_max_s", 5.0, float),
        "silence_timeout_s": _param("silence_timeout_s", 2.0, float),
        "stale_timeout_s": _param("stale_timeout_s", 0.5, float),
        "accept_v2": _param("accept_mavlink_v2", True, bool),
    }
    if not cfg["port"]:
        raise ConfigError("~port must name a serial device, e.g. /dev/ttyACM0")
    if cfg["baud"] <= 0:
        raise ConfigError(f"~baud must be > 0, got {cfg['baud']}")
    if cfg["stale_timeout_s"] <= 0:
        raise ConfigError(f"~stale_timeout_s must be > 0, got {cfg['stale_timeout_s']}")
    has_px = rospy.has_param("~focal_length_px")
    has_mm = rospy.has_param("~focal_length_mm") or rospy.has_param("~pixel_size_um")
    if has_px and has_mm:
        raise ConfigError("give either ~focal_length_px or ~focal_length_mm with "
                          "~pixel_size_um, not both")
    if has_mm:
        if not (rospy.has_param("~focal_length_mm") and rospy.has_param("~pixel_size_um")):
            raise ConfigError("~focal_length_mm and ~pixel_size_um must be given together")
        try:
            focal_px = focal_length_px_from_mm(_param("focal_length_mm", 16.0, float),
                                               _param("pixel_size_um", 24.0, float))
        except ValueError as exc:
            raise ConfigError(str(exc)) from exc
    else:
        focal_px = _param("focal_length_px", DEFAULT_FOCAL_LENGTH_PX, float)
    try:
        cfg["flow"] = FlowVelocityConfig(
            focal_length_px=focal_px,
            mount_height_m=_param("mount_height_m", DEFAULT_MOUNT_HEIGHT_M, float),
            min_quality=_param("min_quality", 50, int),
            sigma_mps=_param("velocity_sigma_mps", 0.03, float),
            max_period_s=_param("max_period_s", 0.5, float),
            period_mode=_param("period_mode", "measured", str))
    except ValueError as exc:
        raise ConfigError(f"flow parameters: {exc}") from exc
    if not 0 < cfg["backoff_min_s"] <= cfg["backoff_max_s"]:
        raise ConfigError("need 0 < ~reconnect_backoff_min_s <= ~reconnect_backoff_max_s, got "
                          f"{cfg['backoff_min_s']} and {cfg['backoff_max_s']}")
    if cfg["silence_timeout_s"] < 0:
        raise ConfigError(f"~silence_timeout_s must be >= 0, got {cfg['silence_timeout_s']}")
    return cfg


class Px4FlowNode:
    def __init__(self, cfg):
        self.cfg = cfg
        self.frame_id = cfg["frame_id"]
        self.parser = mav.MavlinkFlowParser(accept_v2=cfg["accept_v2"])
        self.converter = FlowVelocityConverter(cfg["flow"])
        self.reader = ReconnectingSerialReader(
            pyserial_opener(cfg["port"], cfg["baud"]), backoff_min_s=cfg["backoff_min_s"],
            backoff_max_s=cfg["backoff_max_s"], silence_timeout_s=cfg["silence_timeout_s"])
        self.twist_pub = rospy.Publisher("twist", TwistWithCovarianceStamped, queue_size=10)
        self.raw_pub = rospy.Publisher("opt_flow", OpticalFlowRaw, queue_size=50)
        self.generation = 0
        self.was_connected = False
        self.counts = {"flow_frames": 0, "published": 0, "low_quality": 0, "no_period": 0,
                       "bad_period": 0, "non_finite": 0, "unstamped": 0, "heartbeats": 0}
        self.last_quality = -1
        self.last_flow_wall: float | None = None
        self._rate_mark = (None, 0, 0)  # (ros time s, flow frames, published) at last report
        self.updater = diagnostic_updater.Updater()
        self.updater.setHardwareID(f"PX4Flow on {cfg['port']}")
        self.updater.add("PX4Flow " + self.frame_id, self.diagnose)
        rospy.on_shutdown(self.reader.close)

    # ----------------------------------------------------------------------------------------
    def spin(self):
        while not rospy.is_shutdown():
            data = self.reader.read()
            self._track_link()
            if data:
                stamp = rospy.Time.now()
                frames = self.parser.feed(data, stamp.to_sec())
            elif self.reader.connected:
                frames = self.parser.flush()  # idle link: no candidate frame can still complete
                stamp = rospy.Time.from_sec(frames[0].rx_time) if frames else None
            else:
                frames = []
            for frame in frames:
                self.handle(frame, stamp)
            self.updater.update()

    def _track_link(self):
        if self.reader.generation != self.generation:
            self.generation = self.reader.generation
            self.parser.reset()
            self.converter.reset()
            rospy.loginfo("%s: opened %s", self.frame_id, self.cfg["port"])
        connected = self.reader.connected
        if self.was_connected and not connected:
            rospy.logwarn("%s: link to %s lost (%s); reconnecting", self.frame_id,
                          self.cfg["port"], self.reader.stats.last_error)
            self.updater.force_update()
        elif not connected and self.reader.stats.last_error.startswith("open"):
            rospy.logwarn_throttle(10.0, f"{self.frame_id}: cannot open {self.cfg['port']} "
                                         f"({self.reader.stats.last_error}); retrying")
        self.was_connected = connected

    def handle(self, frame: mav.MavlinkFrame, stamp):
        msg = frame.message
        if isinstance(msg, mav.Heartbeat):
            self.counts["heartbeats"] += 1
            return
        if isinstance(msg, mav.OpticalFlow):
            result = self.converter.convert_optical_flow(msg, frame.lost_before)
            raw = self.raw_message(msg.time_usec, msg.sensor_id, msg.flow_x, msg.flow_y,
                                   msg.flow_comp_m_x, msg.flow_comp_m_y, msg.quality,
                                   msg.ground_distance)
        elif isinstance(msg, mav.OpticalFlowRad):
            result = self.converter.convert_optical_flow_rad(msg)
            f10 = 10.0 * self.cfg["flow"].focal_length_px
            raw = self.raw_message(msg.time_usec, msg.sensor_id,
                                   _int16(-msg.integrated_y * f10), _int16(msg.integrated_x * f10),
                                   0.0, 0.0, msg.quality, msg.distance)
        else:
            return
        self.counts["flow_frames"] += 1
        self.last_quality = result.quality
        self.last_flow_wall = time.monotonic()
        if stamp is None or stamp.is_zero():
            self.counts["unstamped"] += 1  # sim time has not started: nothing to stamp with
            return
        raw.header.stamp = stamp
        self.raw_pub.publish(raw)
        if not result.valid:
            self.counts[result.reason] += 1
            return
        out = TwistWithCovarianceStamped()
        out.header.stamp = stamp
        out.header.frame_id = self.frame_id
        out.twist.twist.linear.x = result.vx
        out.twist.twist.linear.y = result.vy
        out.twist.covariance = twist_covariance(result.variance)
        self.twist_pub.publish(out)
        self.counts["published"] += 1

    def raw_message(self, time_usec, sensor_id, flow_x, flow_y, comp_x, comp_y, quality,
                    ground_distance):
        raw = OpticalFlowRaw()
        raw.header.frame_id = self.frame_id
        raw.time_usec = time_usec
        raw.sensor_id = sensor_id
        raw.flow_x = flow_x
        raw.flow_y = flow_y
        raw.flow_comp_m_x = comp_x
        raw.flow_comp_m_y = comp_y
        raw.quality = quality
        raw.ground_distance = ground_distance
        return raw

    # ----------------------------------------------------------------------------------------
    def diagnose(self, stat):
        ps = self.parser.stats
        ls = self.reader.stats
        now = rospy.Time.now().to_sec()
        t0, frames0, pub0 = self._rate_mark
        frames, pub = self.counts["flow_frames"], self.counts["published"]
        rate = valid_rate = math.nan
        if t0 is not None and now > t0:
            rate = (frames - frames0) / (now - t0)
            valid_rate = (pub - pub0) / (now - t0)
        self._rate_mark = (now, frames, pub)
        age = None if self.last_flow_wall is None else time.monotonic() - self.last_flow_wall
        min_q = self.cfg["flow"].min_quality
        if not self.reader.connected:
            stat.summary(DiagnosticStatus.ERROR, f"link down: {ls.last_error or 'not opened'}")
        elif age is None or age > self.cfg["stale_timeout_s"]:
            stat.summary(DiagnosticStatus.WARN, "connected, no flow frames")
        elif self.last_quality < min_q:
            stat.summary(DiagnosticStatus.WARN, f"low quality {self.last_quality} < {min_q}")
        else:
            stat.summary(DiagnosticStatus.OK, "streaming")
        stat.add("port", self.cfg["port"])
        stat.add("link state", "connected" if self.reader.connected else "disconnected")
        stat.add("opens", ls.opens)
        stat.add("disconnects", ls.disconnects)
        stat.add("open failures", ls.open_failures)
        stat.add("silence reopens", ls.silence_reopens)
        stat.add("last link error", ls.last_error)
        stat.add("flow rate (Hz)", f"{rate:.1f}")
        stat.add("valid rate (Hz)", f"{valid_rate:.1f}")
        stat.add("seconds since flow frame", "never" if age is None else f"{age:.2f}")
        stat.add("last quality", self.last_quality)
        stat.add("frames ok", ps.frames_ok)
        stat.add("crc errors", ps.crc_errors)
        stat.add("garbage bytes", ps.garbage_bytes)
        stat.add("length errors", ps.length_errors)
        stat.add("unknown ids", ps.unknown_ids)
        stat.add("sequence gaps", ps.seq_gaps)
        for key, value in self.counts.items():
            stat.add(key.replace("_", " "), value)
        return stat


def _int16(value: float) -> int:
    if not math.isfinite(value):
        return 0
    return int(max(-INT16_MAX, min(INT16_MAX, round(value))))


@node_main
def main():
    rospy.init_node("px4flow_node")
    try:
        cfg = read_config()
    except ConfigError as exc:
        rospy.logfatal("px4flow_node: bad configuration: %s", exc)
        sys.exit(2)
    node = Px4FlowNode(cfg)
    rospy.loginfo("px4flow_node %s: reading %s at %d baud, h=%.3f m, f=%.1f px, min quality %d",
                  cfg["frame_id"], cfg["port"], cfg["baud"], cfg["flow"].mount_height_m,
                  cfg["flow"].focal_length_px, cfg["flow"].min_quality)
    node.spin()
