"""Start-up configuration of the two serial sensor drivers (px4flow_node, ground_truth_encoder).

Each ``read_*_config`` takes a :class:`~assembly_line_nav.ros.params.ParamReader` of the node's
private parameters (a plain dict in tests, ``ParamReader.from_ros()`` in the node), reads every
parameter strictly (types, bounds, NaN/infinity, empty strings, unknown names) and returns a
frozen config, or raises :class:`~assembly_line_nav.ros.params.ConfigError` naming the parameter,
the value and what is allowed. The PX4Flow's mounting height comes from the robot description
(the height of the sensor's tf frame above ``base_footprint``, which lies on the floor) unless
``~mount_height_m`` overrides it.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from assembly_line_nav.common.robot_geometry import GeometryError, parse_urdf
from assembly_line_nav.ros.params import (
    DIAGNOSTIC_PERIOD_PARAM,
    ConfigError,
    ParamReader,
    coerce,
    read_diagnostic_period,
)
from assembly_line_nav.ros.scheduling import REALTIME_PRIORITY_PARAM
from assembly_line_nav.sensing.encoder_protocol import SurfaceSpeedEstimator
from assembly_line_nav.sensing.optical_flow_velocity import (
    DEFAULT_FOCAL_LENGTH_PX,
    FULL_QUALITY,
    FlowVelocityConfig,
    focal_length_px_from_mm,
)
from assembly_line_nav.sensing.px4flow_driver import FLOW_MESSAGES
from assembly_line_nav.sensing.px4flow_params import FIRMWARE_PARAMS
from assembly_line_nav.sensing.surface_kalman import PAPER_MEASUREMENT_SIGMA_MPS

FRAME_ID_RE = re.compile(r"^[A-Za-z0-9_]+(/[A-Za-z0-9_]+)*$")
#: A sensor's name in ``~sensors``: one ROS name component (its topics' namespace).
SENSOR_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
#: The px4flow_node's status on /diagnostics is named this plus the sensor's frame id
#: (diagnostic_updater puts the node's name and ': ' in front); preflight finds it by that.
PX4FLOW_STATUS_PREFIX = "PX4Flow "
#: The highest plausible mounting height of a downward optic-flow sensor, m.
MAX_MOUNT_HEIGHT_M = 2.0
#: What px4flow_node sets on every connect unless ~firmware_params says otherwise (the same
#: as config/px4flow.yaml, which explains the choice): BFLOW_RATE 110 Hz gives one message
#: every 4th camera frame (100 Hz at 400 frames/s), the image stream off, no gyro compensation.
DEFAULT_FIRMWARE_PARAMS = {"BFLOW_RATE": 110.0, "USB_SEND_VIDEO": 0.0, "BFLOW_GYRO_COM": 0.0}
#: Highest BFLOW_RATE worth asking for: the firmware sends at most one message per camera
#: frame (about 400 frames/s).
MAX_FLOW_RATE_HZ = 400.0
_WRITABLE = {name for name, _, writable in FIRMWARE_PARAMS if writable}


@dataclass(frozen=True)
class LinkConfig:
    """Serial port and reconnection (both drivers)."""

    port: str
    baud: int
    backoff_min_s: float
    backoff_max_s: float
    silence_timeout_s: float
    diagnostic_period_s: float


@dataclass(frozen=True)
class Px4FlowConfig:
    link: LinkConfig
    frame_id: str
    flow: FlowVelocityConfig
    stale_timeout_s: float
    accept_v2: bool
    mount_height_source: str   # "robot_description", "tf" or "~mount_height_m"
    firmware_params: dict = None     # {name: value} set by PARAM_SET at every connect
    param_retry_s: float = 1.5
    flow_message: str = "auto"
    clock_window_s: float = 2.0


@dataclass(frozen=True)
class EncoderConfig:
    link: LinkConfig
    frame_id: str
    ticks_per_rev: float
    wheel_radius_m: float
    window_s: float
    max_sample_gap_s: float
    direction: int
    stamp_at_centre: bool

    def estimator(self) -> SurfaceSpeedEstimator:
        return SurfaceSpeedEstimator(self.ticks_per_rev, self.wheel_radius_m, self.window_s,
                                     self.max_sample_gap_s, self.direction)


def check_frame_id(frame_id: str) -> str:
    if frame_id.startswith("/"):
        raise ConfigError(f"~frame_id {frame_id!r}: drop the leading '/' (tf2 rejects it)")
    if not FRAME_ID_RE.match(frame_id):
        raise ConfigError(f"~frame_id {frame_id!r} must be a non-empty tf frame name "
                          "(letters, digits, '_', '/' between parts)")
    return frame_id


def read_link_config(reader: ParamReader, default_port: str) -> LinkConfig:
    get = reader.get
    backoff_min = get("reconnect_backoff_min_s", 0.1, float, low=0.0, low_inclusive=False,
                      unit="s")
    link = LinkConfig(
        port=get("port", default_port, str),
        baud=get("baud", 115200, int, low=1),
        backoff_min_s=backoff_min,
        backoff_max_s=get("reconnect_backoff_max_s", 5.0, float, low=backoff_min, unit="s"),
        silence_timeout_s=get("silence_timeout_s", 2.0, float, low=0.0, unit="s"),
        diagnostic_period_s=read_diagnostic_period(reader))
    return link


def mount_height_from_description(urdf_xml: str | None, frame_id: str,
                                  lookup_frame=None) -> tuple[float, str]:
    """(height (m) of ``frame_id`` above ``base_footprint`` (the floor), its source): the robot
    description, or ``lookup_frame(frame_id) -> FramePose`` (tf: launch/optic_frames.launch)
    when the description lacks the frame (cob's) and it is given."""
    if urdf_xml is None:
        raise ConfigError("robot_description is not set (launch/description.launch), and "
                          "~mount_height_m does not override the sensor height")
    source = "robot_description"
    try:
        geometry = parse_urdf(urdf_xml)
        if frame_id not in geometry.frames and lookup_frame is not None:
            frame, source = lookup_frame(frame_id), "tf"
        else:
            frame = geometry.frame(frame_id)
    except GeometryError as exc:
        raise ConfigError(f"sensor height of ~frame_id {frame_id!r}: {exc}") from None
    height = float(frame.xyz[2])
    if not 0.0 < height <= MAX_MOUNT_HEIGHT_M:
        raise ConfigError(f"frame {frame_id!r} is {height} m above base_footprint in {source}: "
                          f"a sensor height must be in (0, {MAX_MOUNT_HEIGHT_M}] m")
    return height, source


def _focal_length_px(reader: ParamReader) -> float:
    has_px = reader.has("focal_length_px")
    has_mm = reader.has("focal_length_mm"), reader.has("pixel_size_um")
    positive = dict(low=0.0, low_inclusive=False)
    if has_px and any(has_mm):
        raise ConfigError("give either ~focal_length_px or ~focal_length_mm with "
                          "~pixel_size_um, not both")
    if any(has_mm):
        if not all(has_mm):
            raise ConfigError("~focal_length_mm and ~pixel_size_um must be given together")
        return focal_length_px_from_mm(reader.get("focal_length_mm", None, float, **positive),
                                       reader.get("pixel_size_um", None, float, **positive))
    return reader.get("focal_length_px", DEFAULT_FOCAL_LENGTH_PX, float, **positive)


def read_firmware_params(reader: ParamReader) -> dict:
    """``~firmware_params``: {firmware parameter name: value}, each a writable parameter of
    the PX4Flow firmware with a finite value (BFLOW_RATE in (0, 400] Hz, switches 0 or 1)."""
    values = reader.get("firmware_params", DEFAULT_FIRMWARE_PARAMS, dict)
    out = {}
    for name, value in values.items():
        if name not in _WRITABLE:
            raise ConfigError(f"~firmware_params: {name!r} is not a writable PX4Flow firmware "
                              f"parameter (known: {', '.join(sorted(_WRITABLE))})")
        key = f"firmware_params/{name}"
        if name == "BFLOW_RATE":
            out[name] = coerce(key, value, float, low=0.0, low_inclusive=False,
                               high=MAX_FLOW_RATE_HZ, unit="Hz")
        elif name in ("USB_SEND_VIDEO", "BFLOW_GYRO_COM"):
            out[name] = coerce(key, value, float, choices=(0.0, 1.0))
        else:
            out[name] = coerce(key, value, float)
    return out


def px4flow_status_name(frame_id: str) -> str:
    """The name of a sensor's status in the px4flow_node's /diagnostics (after the node's)."""
    return PX4FLOW_STATUS_PREFIX + frame_id


def _overlay(shared: dict, own: dict) -> dict:
    """``shared`` with ``own``'s values in its place; nested groups are overlaid key by key."""
    out = dict(shared)
    for key, value in own.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _overlay(out[key], value)
        else:
            out[key] = value
    return out


def px4flow_sensor_params(params: dict, default_name: str) -> list[tuple[str, str, dict]]:
    """[(sensor name, topic prefix, its private parameters)] of one px4flow_node.

    Without ``~sensors`` the node drives one sensor named ``default_name`` (its namespace's last
    part) with every parameter, and publishes ``twist``/``opt_flow`` in its own namespace.
    With ``~sensors`` (a list of names) it drives each one, in a thread of its own: a sensor's
    parameters are the shared ones (every key that is not a sensor's name) overlaid by its group
    ``~<name>/...`` (``~optic_fl/port``; ``~port`` and ``~frame_id`` only there), its
    ``~frame_id`` defaults to its name (the caller passes the name as the default), and it
    publishes ``<name>/twist`` and ``<name>/opt_flow``. One process then serves all four
    sensors, which saves three processes' ROS overhead (measured in the README). The report
    period is the process's: ``~diagnostic_period`` cannot be set per sensor.
    """
    if not isinstance(params, dict):
        raise ConfigError(f"the private parameters must be a mapping, got {params!r}")
    if "sensors" not in params:
        return [(default_name, "", params)]
    names = params["sensors"]
    if (not isinstance(names, list) or not names
            or not all(isinstance(n, str) and SENSOR_NAME_RE.match(n) for n in names)):
        raise ConfigError("~sensors must be a non-empty list of sensor names (letters, digits, "
                          f"'_'; e.g. [optic_fl, optic_bl]), got {names!r}")
    if len(set(names)) != len(names):
        raise ConfigError(f"~sensors names a sensor twice: {names!r}")
    shared = {k: v for k, v in params.items() if k != "sensors" and k not in names}
    for key in ("port", "frame_id"):
        if key in shared:
            raise ConfigError(f"~{key}: with ~sensors each sensor has its own "
                              f"(~{names[0]}/{key}, ...)")
    out = []
    for name in names:
        own = params.get(name, {})
        if not isinstance(own, dict):
            raise ConfigError(f"~{name} must be a mapping of {name}'s parameters "
                              f"(~{name}/port, ...), got {own!r}")
        for key, why in ((DIAGNOSTIC_PERIOD_PARAM, "report together"),
                         (REALTIME_PRIORITY_PARAM, "share one process")):
            if key in own:
                raise ConfigError(f"~{name}/{key}: the sensors of one node {why}; set ~{key} "
                                  "once")
        out.append((name, name + "/", _overlay(shared, own)))
    return out


def check_distinct_sensors(configs: list[Px4FlowConfig]) -> None:
    """ConfigError when two sensors of one node share a port or a frame."""
    for what, values in (("~port", [c.link.port for c in configs]),
                         ("~frame_id", [c.frame_id for c in configs])):
        twice = sorted({v for v in values if values.count(v) > 1})
        if twice:
            raise ConfigError(f"{what} {', '.join(twice)} is given to more than one sensor "
                              "of ~sensors")


def read_px4flow_config(reader: ParamReader, default_frame_id: str,
                        robot_description: str | None, lookup_frame=None) -> Px4FlowConfig:
    """The px4flow_node's configuration; ConfigError on any bad or unknown parameter."""
    get = reader.get
    link = read_link_config(reader, "/dev/ttyACM0")
    frame_id = check_frame_id(get("frame_id", default_frame_id, str))
    height = get("mount_height_m", None, float, low=0.0, low_inclusive=False,
                 high=MAX_MOUNT_HEIGHT_M, unit="m")
    source = "~mount_height_m"
    if height is None:
        height, source = mount_height_from_description(robot_description, frame_id,
                                                       lookup_frame)
    flow = FlowVelocityConfig(
        mount_height_m=height, focal_length_px=_focal_length_px(reader),
        min_quality=get("min_quality", 50, int, low=0, high=FULL_QUALITY),
        sigma_mps=get("velocity_sigma_mps", PAPER_MEASUREMENT_SIGMA_MPS, float, low=0.0,
                      low_inclusive=False, unit="m/s"),
        max_period_s=get("max_period_s", 0.5, float, low=0.0, low_inclusive=False, unit="s"),
        period_mode=get("period_mode", "measured", str, choices=("measured", "smoothed")))
    config = Px4FlowConfig(
        link=link, frame_id=frame_id, flow=flow,
        stale_timeout_s=get("stale_timeout_s", 0.5, float, low=0.0, low_inclusive=False,
                            unit="s"),
        accept_v2=get("accept_mavlink_v2", True, bool), mount_height_source=source,
        firmware_params=(read_firmware_params(reader)
                         if get("configure_firmware", True, bool) else {}),
        param_retry_s=get("param_retry_s", 1.5, float, low=0.0, low_inclusive=False, unit="s"),
        flow_message=get("flow_message", "auto", str, choices=FLOW_MESSAGES),
        clock_window_s=get("clock_window_s", 2.0, float, low=0.0, low_inclusive=False,
                           unit="s"))
    reader.check_unknown()
    return config


def read_encoder_config(reader: ParamReader) -> EncoderConfig:
    """The ground_truth_encoder's configuration; ConfigError on any bad or unknown parameter."""
    get = reader.get
    positive = dict(low=0.0, low_inclusive=False)
    link = read_link_config(reader, "/dev/ttyACM1")
    config = EncoderConfig(
        link=link, frame_id=check_frame_id(get("frame_id", "line_belt", str)),
        ticks_per_rev=get("ticks_per_rev", 2000.0, float, **positive),
        wheel_radius_m=get("wheel_radius_m", 0.025, float, unit="m", **positive),
        window_s=get("window_s", 0.1, float, unit="s", **positive),
        max_sample_gap_s=get("max_sample_gap_s", 0.5, float, unit="s", **positive),
        direction=int(get("direction", 1, float, choices=(-1, 1))),
        stamp_at_centre=get("stamp_at_window_centre", True, bool))
    reader.check_unknown()
    return config
