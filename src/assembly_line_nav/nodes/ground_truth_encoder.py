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
    ``~diagnostic_period`` (float, default 1.0): period of the /diagnostics report, s.
    Every parameter is checked at start-up (type, range, unknown names): a bad one stops the
    node with one line and exit status 2. A port that cannot be opened is logged (every 10 s
    while it stays so) and retried.

:ROS Subscribers:
    ``/clock`` under ``/use_sim_time`` only: the receive time of each read is the simulation
    time at that instant (:mod:`~assembly_line_nav.common.sim_clock`), not the last /clock.

:ROS Publishers:
    ``surface_speed`` (geometry_msgs/TwistStamped, frame ``~frame_id``): linear.x = belt
    surface speed along the belt, m/s; stamped with host (ROS) time.
    ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): link state, line rate, checksum errors,
    malformed lines, sequence gaps, device resets, last speed and its resolution.

Threads and signals: everything runs in the main thread's read loop. SIGINT/SIGTERM only set a
:class:`~assembly_line_nav.sensing.stop_request.StopRequest` (rospy's handler is disabled): the
loop ends, the port is closed, then rospy shuts down.
"""

from __future__ import annotations

import rospy
from geometry_msgs.msg import TwistStamped

from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.serial_node import SerialDriverNode
from assembly_line_nav.sensing.driver_config import EncoderConfig, read_encoder_config
from assembly_line_nav.sensing.encoder_driver import EncoderDriver
from assembly_line_nav.sensing.stop_request import StopRequest

NAME = "ground_truth_encoder"


class GroundTruthEncoderNode(SerialDriverNode):
    def __init__(self, cfg: EncoderConfig):
        super().__init__(NAME, cfg.link, EncoderDriver(cfg.estimator(), cfg.stamp_at_centre),
                         f"ground-truth encoder on {cfg.link.port}", "ground truth encoder")
        self.cfg = cfg
        self.pub = rospy.Publisher("surface_speed", TwistStamped, queue_size=10)

    def handle(self, data, wall):
        if not data:
            return
        for speed in self.driver.feed(data, self.ros_time_at(wall), wall):
            out = TwistStamped()
            out.header.frame_id = self.cfg.frame_id
            out.header.stamp = rospy.Time.from_sec(speed.stamp_s)
            out.twist.linear.x = speed.speed_mps
            self.pub.publish(out)
        for version in self.driver.boot_versions:
            rospy.loginfo("%s: device booted (protocol %d)", NAME, version)
        self.driver.boot_versions.clear()


@node_main
def main():
    rospy.init_node(NAME, disable_signals=True)   # SIGINT/SIGTERM: StopRequest below
    stop = StopRequest()
    stop.install()
    try:
        cfg = read_encoder_config(ParamReader.from_ros())
    except ConfigError as exc:
        exit_on_config_error(exc)
    node = GroundTruthEncoderNode(cfg)
    rospy.loginfo("%s: reading %s at %d baud", NAME, cfg.link.port, cfg.link.baud)
    node.spin(stop)
