"""px4flow_node: downward PX4Flow optic-flow sensors over serial (USB CDC or UART).

Reads MAVLink OPTICAL_FLOW / OPTICAL_FLOW_RAD frames with the package's own parser
(:mod:`assembly_line_nav.sensing.mavlink_flow`), converts the flow to the velocity of the ground
relative to the sensor with the *fixed mounting height* (not the sonar), and publishes it in the
sensor's frame. Axis convention: see :mod:`~assembly_line_nav.sensing.optical_flow_velocity`
(optic frame
x forward, y right, z down; the sensor's flow_x axis along +x, flow_y along +y). Survives
unplugging: the port is reopened with exponential backoff, the node never exits for a link
error.

One node drives one sensor, named by its namespace (``rosrun ... __ns:=optic_fl``), or every
sensor listed in ``~sensors``, each in a read thread of its own: launch/px4flow.launch runs one
node for all four, which saves three processes' ROS overhead on the robot's two cores (the
README has the measurement). The sensors are independent: one unplugged sensor does not stall
the others.

:ROS Parameters:
    ``~sensors`` (list of str, default unset = one sensor, named by the node's namespace): the
    sensors this node drives. Each sensor's parameters are the ones below, shared at ``~``
    and overridden in its group ``~<name>/`` (``~optic_fl/port``); ``~port`` and
    ``~frame_id`` are per sensor only, ``~diagnostic_period`` and ``~realtime_priority`` are
    shared only. Its topics are ``<name>/twist`` and ``<name>/opt_flow``.
    ``~port`` (str, default ``/dev/ttyACM0``): serial device; prefer ``/dev/serial/by-path``
    names, all PX4Flows report the same USB serial number.
    ``~baud`` (int, default 115200): baud rate (ignored by USB CDC).
    ``~frame_id`` (str, default: the sensor's name in ``~sensors``, else the last component of
    the node's namespace, e.g. ``optic_fl``): frame of the published twist; no leading slash.
    ``robot_description`` (str, searched upwards): the sensor's height above the floor is the
    height of the tf frame ``~frame_id`` above ``base_footprint`` in it; a description without
    that frame (cob's) takes it from tf (``launch/optic_frames.launch``, up to 10 s at start-up).
    ``~mount_height_m`` (float, no default): overrides that height, m (a sensor mounted off its
    described place); leave it unset to use the robot description.
    ``~focal_length_px`` (float, default 666.67 = 16 mm lens / 24 um binned pixels): focal
    length in the pixels the flow is measured in. Alternatively give ``~focal_length_mm``
    together with ``~pixel_size_um`` (binned pitch: 24 um on a PX4Flow), not both forms.
    ``~calibration_file`` (str, default ``''`` = none): the optic calibration
    (sensing/optic_calibration.py; ``make calibrate`` writes it): this sensor's ``scale`` and
    board ``yaw_deg`` correct the twist, ``v = R(yaw) v_measured / scale``.
    ``~min_quality`` (int 0..255, default 50): frames below this quality are not published on
    ``twist`` (they are counted; PX4Flow quality is 0 or >= 112 in steps of ~10).
    ``~velocity_sigma_mps`` (float, default: the paper's measurement sigma,
    ``surface_kalman.PAPER_MEASUREMENT_SIGMA_MPS``): velocity noise (1 sigma) at quality 255,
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
    ``~firmware_params`` (dict {name: value}, default ``{BFLOW_RATE: 110, USB_SEND_VIDEO: 0,
    BFLOW_GYRO_COM: 0}``): PX4Flow firmware parameters set by PARAM_SET once the sensor's
    first frame arrives after every (re)connect and every sensor reboot (the board forgets
    them at each boot), each confirmed by the PARAM_VALUE it answers with; writable firmware
    names only. ``~configure_firmware`` (bool, default true): false leaves the sensor as it
    booted (10 Hz, image stream on).
    ``~param_retry_s`` (float, default 1.5): PARAM_SET sent again after this long without the
    wanted value read back, s (the firmware reads its input once per second).
    ``~flow_message`` (str, default ``auto``): which message of each cycle is used:
    ``auto`` OPTICAL_FLOW_RAD when the sensor sends it, else OPTICAL_FLOW; ``rad``;
    ``optical_flow``. The other one of the cycle is counted as a duplicate and dropped.
    ``~clock_window_s`` (float, default 2.0): window of the sensor-to-host clock filter, s.
    ``~diagnostic_period`` (float, default 1.0): period of the /diagnostics report, s.
    ``~realtime_priority`` (int, 0..99, default 0): SCHED_FIFO priority of every thread of
    the process (all its sensors), 0 = the normal scheduler (ros/scheduling.py;
    launch/realtime.launch sets it).
    Every parameter is checked at start-up (type, range, unknown names): a bad one stops the
    node with one line and exit status 2.

:ROS Subscribers:
    ``/clock`` under ``/use_sim_time`` only (one subscriber for all the sensors): the receive
    time of each read is the simulation time at that instant
    (:mod:`~assembly_line_nav.common.sim_clock`), not the last /clock.

:ROS Publishers:
    Per sensor, in its namespace (``<name>/`` with ``~sensors``):
    ``twist`` (geometry_msgs/TwistWithCovarianceStamped, frame ``~frame_id``): linear.x/y =
    velocity of the ground relative to the sensor, m/s; covariance row-major, x/y variance from
    the noise model, 1e6 for the unmeasured z and angular terms. Stamped at the middle of the
    interval the message integrates, on the host clock (``rospy.Time``, sim time under
    ``/use_sim_time``): the sensor's ``time_usec`` mapped by a clock filter over the receive
    times (32-bit wrap and reboots handled, :mod:`~assembly_line_nav.sensing.sensor_clock`).
    Only frames that pass the quality gate and have a known period.
    ``opt_flow`` (assembly_line_nav/OpticalFlowRaw): the raw fields of every flow frame
    (OPTICAL_FLOW_RAD is expressed as equivalent deci-pixels), same stamp, for bags.
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray), one status per sensor named ``PX4Flow
    <frame_id>`` (after the node's name), hardware id ``PX4Flow on <port>``: link state, rate,
    CRC errors, garbage
    bytes, length errors, unknown ids, sequence gaps and repeats, last quality, gated frames,
    duplicates dropped, image frames, the clock offset, and per firmware parameter
    ``param NAME`` its state (confirmed / waiting / refused), the value wanted and the value
    read back, plus ``configured rate (Hz)``; ERROR for a link down or flow frames without
    any velocity, WARN for no frames, low quality, parameters not confirmed, an image stream
    still on, or a sequence number that does not advance.

Threads and signals: each sensor's reader, parser and diagnostics live in its own read loop's
thread (:func:`~assembly_line_nav.ros.serial_node.spin_drivers`); the main thread waits.
SIGINT/SIGTERM only set a :class:`~assembly_line_nav.sensing.stop_request.StopRequest`
(rospy's handler is disabled, and no shutdown hook touches a port): the loops end, the ports
are closed, then rospy shuts down. A loop that raises ends the node with exit status 1.
"""

from __future__ import annotations

import time

import rospy
from geometry_msgs.msg import TwistWithCovarianceStamped

from assembly_line_nav.msg import OpticalFlowRaw
from assembly_line_nav.ros.node import node_main, set_realtime_priority
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.robot_description import lookup_frame
from assembly_line_nav.ros.scheduling import split_realtime_priority
from assembly_line_nav.ros.serial_node import SerialDriverNode, spin_drivers, subscribe_sim_clock
from assembly_line_nav.sensing.driver_config import (
    Px4FlowConfig,
    check_distinct_sensors,
    px4flow_sensor_params,
    px4flow_status_name,
    read_px4flow_config,
)
from assembly_line_nav.sensing.optic_calibration import (
    describe,
    diagnostic_values,
    read_node_calibration,
)
from assembly_line_nav.sensing.optical_flow_velocity import twist_covariance
from assembly_line_nav.sensing.px4flow_driver import FlowSample, Px4FlowDriver
from assembly_line_nav.sensing.stop_request import StopRequest


def read_configs():
    """(``~realtime_priority``, [(Px4FlowConfig, topic prefix, calibration file, its
    SensorCalibration)], one per sensor), validated; ConfigError (naming the sensor under
    ``~sensors``). The priority is the process's, like the report period."""
    key = rospy.search_param("robot_description")
    description = rospy.get_param(key) if key else None
    ns_tail = rospy.get_namespace().strip("/").split("/")[-1]
    priority, params = split_realtime_priority(rospy.get_param("~", {}))
    sensors = px4flow_sensor_params(params, ns_tail)
    out = []
    for name, prefix, params in sensors:
        try:
            reader = ParamReader(params)
            calibration_file = reader.get("calibration_file", "", str, allow_empty=True)
            cfg = read_px4flow_config(reader, name, description, lookup_frame)
            calibration = read_node_calibration(calibration_file, cfg.frame_id)
        except ConfigError as exc:
            raise (ConfigError(f"sensor {name}: {exc}") if prefix else exc) from None
        out.append((cfg, prefix, calibration_file, calibration))
    check_distinct_sensors([c[0] for c in out])
    return priority, out


class Px4FlowNode(SerialDriverNode):
    def __init__(self, cfg: Px4FlowConfig, calibration, calibration_text="", topic_prefix="",
                 sim_clock=None):
        driver = Px4FlowDriver(cfg.flow, cfg.accept_v2, cfg.stale_timeout_s,
                               firmware_params=cfg.firmware_params,
                               param_retry_s=cfg.param_retry_s, flow_message=cfg.flow_message,
                               clock_window_s=cfg.clock_window_s)
        super().__init__(cfg.frame_id, cfg.link, driver, f"PX4Flow on {cfg.link.port}",
                         px4flow_status_name(cfg.frame_id), sim_clock=sim_clock)
        self.cfg = cfg
        self.calibration, self.calibration_text = calibration, calibration_text
        self.twist_pub = rospy.Publisher(topic_prefix + "twist", TwistWithCovarianceStamped,
                                         queue_size=10)
        self.raw_pub = rospy.Publisher(topic_prefix + "opt_flow", OpticalFlowRaw, queue_size=50)

    def handle(self, data, wall):
        if data:
            samples = self.driver.feed(data, self.ros_time_at(wall), wall)
        elif self.reader.connected:
            samples = self.driver.flush(wall)  # idle link: release frames behind a false start
        else:
            samples = []
        for sample in samples:
            self.publish(sample)

    def publish(self, sample: FlowSample):
        if not sample.publish_raw or sample.stamp is None:
            return
        stamp = rospy.Time.from_sec(max(sample.stamp, 1e-9))
        raw = OpticalFlowRaw()
        raw.header.stamp = stamp
        raw.header.frame_id = self.cfg.frame_id
        raw.time_usec = sample.time_usec
        raw.sensor_id = sample.sensor_id
        raw.flow_x, raw.flow_y = sample.flow_x, sample.flow_y
        raw.flow_comp_m_x, raw.flow_comp_m_y = sample.flow_comp_m_x, sample.flow_comp_m_y
        raw.quality = sample.quality
        raw.ground_distance = sample.ground_distance
        self.raw_pub.publish(raw)
        if not sample.publish_twist:
            return
        out = TwistWithCovarianceStamped()
        out.header.stamp = stamp
        out.header.frame_id = self.cfg.frame_id
        vx, vy = self.calibration.correct(sample.velocity.vx, sample.velocity.vy)
        out.twist.twist.linear.x, out.twist.twist.linear.y = vx, vy
        out.twist.covariance = twist_covariance(
            self.calibration.correct_variance(sample.velocity.variance))
        self.twist_pub.publish(out)

    def diagnose(self, stat):
        level, message, values = self.driver.status(rospy.Time.now().to_sec(), time.monotonic(),
                                                    self.reader.stats)
        stat.summary(level, message)
        stat.add("port", self.cfg.link.port)
        stat.add("calibration", self.calibration_text)
        for key, value in diagnostic_values(self.calibration):
            stat.add(key, value)
        for key, value in values:
            stat.add(key, value)
        return stat


@node_main
def main():
    rospy.init_node("px4flow_node", disable_signals=True)   # SIGINT/SIGTERM: StopRequest below
    stop = StopRequest()
    stop.install()
    try:
        priority, configs = read_configs()
    except ConfigError as exc:
        exit_on_config_error(exc)
    set_realtime_priority(priority)
    sim_clock = subscribe_sim_clock()
    nodes = []
    for cfg, prefix, calibration_file, calibration in configs:
        node = Px4FlowNode(cfg, calibration, describe(calibration, calibration_file), prefix,
                           sim_clock)
        rospy.loginfo("px4flow_node %s: calibration %s", cfg.frame_id, node.calibration_text)
        rospy.loginfo("px4flow_node %s: reading %s at %d baud, h=%.3f m (%s), f=%.1f px, "
                      "min quality %d, firmware parameters set on connect: %s, topics %s",
                      cfg.frame_id, cfg.link.port, cfg.link.baud, cfg.flow.mount_height_m,
                      cfg.mount_height_source, cfg.flow.focal_length_px, cfg.flow.min_quality,
                      cfg.firmware_params or "none", node.twist_pub.resolved_name)
        nodes.append(node)
    spin_drivers(nodes, stop)
