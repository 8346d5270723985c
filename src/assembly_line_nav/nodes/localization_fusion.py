"""The pose the stack uses: scan-matcher poses fused with rectified wheel odometry.

A separate node (not inside the scan matcher) so that the matcher's heavy work never delays the
fast odometry-rate output, and so that either input can be replaced (pose_fusion.PoseFusion).
Prediction uses the rectified odometry while it is trustworthy, the nominal encoder odometry
only while all four wheels stand on static floor (checked against the line map at the current
estimate), else the scan matcher's velocity. Output at the odometry rate (or at the scan rate
when no odometry runs).

An odometry tick counts as rectified only if the odometry node published a rectified twist
(``odom_rectified_twist``) with the same stamp (pose_fusion.RectifiedPairing: a tick waits for
its twist until the next tick, so an unrectified one reaches the filter one tick late); the
covariance of ``odom`` is never read as a flag.

Threads: every subscriber callback and the diagnostics timer share the core, the pairing and
the counters under ``self.lock``; messages are converted and checked outside it.

:ROS Parameters:
  ``robot_description`` (str, required, searched upwards): the wheel positions.
  ``~world_file`` (str, required): hall description; its line decides "static floor".
  ``~line_edges_topic`` (str, default empty: the map's line): the belt's edges estimated online
  (assembly_line_nav/LineEdges, line_edge_estimator's ``/line_edges``); each message replaces
  the line the static-floor test uses.
  ``~map_frame`` (map), ``~base_frame`` (base_footprint).
  ``~fusion/*``: pose_fusion.FusionConfig (max_odom_age_s 0.2, max_scan_velocity_age_s 0.5,
  history_s 2, wheel_margin_m 0.05, no_source_std_mps 0.5, min_twist_std_mps 0.002,
  min_twist_std_radps 0.002, gate_chi2 50, max_rejections 10).
  ``~realtime_priority`` (int, 0..99, default 0): SCHED_FIFO priority of every thread of the
  node, 0 = the normal scheduler (ros/scheduling.py; launch/realtime.launch sets it).
  Unknown parameters (at any depth), wrong types and out-of-range values stop the node (exit 2).
:ROS Subscribers:
  ``odom`` (nav_msgs/Odometry, rectified when possible: the tick), ``odom_rectified_twist``
  (geometry_msgs/TwistWithCovarianceStamped: present only for rectified ticks),
  ``odom_nominal`` (nav_msgs/Odometry), ``scan_pose`` (geometry_msgs/PoseWithCovarianceStamped),
  ``scan_velocity`` (geometry_msgs/TwistWithCovarianceStamped), ``~line_edges_topic``
  (assembly_line_nav/LineEdges, if set).
:ROS Publishers:
  ``~odom`` (nav_msgs/Odometry: pose in map with covariance, twist in base_frame),
  ``/diagnostics``.
"""
import threading

import numpy as np
import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry

from assembly_line_nav.common.robot_geometry import GeometryError, parse_urdf
from assembly_line_nav.common.se2 import planar_covariance_3x3, planar_covariance_6x6
from assembly_line_nav.localization.pose_fusion import FusionConfig, PoseFusion, RectifiedPairing
from assembly_line_nav.localization.startup_files import load_world
from assembly_line_nav.localization.wheel_odometry import TwistEstimate
from assembly_line_nav.msg import LineEdges
from assembly_line_nav.ros.conversions import (
    diagnostic_array,
    line_of_edges,
    quaternion_msg,
    yaw_of,
)
from assembly_line_nav.ros.node import node_main, set_realtime_priority
from assembly_line_nav.ros.params import REQUIRED, ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.scheduling import read_realtime_priority


def read_fusion_config(params):
    """pose_fusion.FusionConfig from the ``~fusion/*`` parameters; ConfigError."""
    defaults = FusionConfig()

    def positive(name, unit):
        return params.get(f'fusion/{name}', getattr(defaults, name), float, low=0.0,
                          low_inclusive=False, unit=unit)

    def non_negative(name, unit):
        return params.get(f'fusion/{name}', getattr(defaults, name), float, low=0.0, unit=unit)
    return FusionConfig(
        max_odom_age_s=positive('max_odom_age_s', 's'),
        max_scan_velocity_age_s=positive('max_scan_velocity_age_s', 's'),
        history_s=positive('history_s', 's'),
        wheel_margin_m=non_negative('wheel_margin_m', 'm'),
        no_source_std_mps=positive('no_source_std_mps', 'm/s'),
        min_twist_std_mps=non_negative('min_twist_std_mps', 'm/s'),
        min_twist_std_radps=non_negative('min_twist_std_radps', 'rad/s'),
        gate_chi2=positive('gate_chi2', ''),
        max_rejections=params.get('fusion/max_rejections', defaults.max_rejections, int,
                                  low=1))


def read_config(params):
    """(world file, map frame, base frame, FusionConfig, line edges topic) from a ParamReader;
    ConfigError."""
    world_file = params.get('world_file', REQUIRED, str)
    map_frame = params.get('map_frame', 'map', str)
    base_frame = params.get('base_frame', 'base_footprint', str)
    line_edges_topic = params.get('line_edges_topic', '', str, allow_empty=True)
    cfg = read_fusion_config(params)
    params.check_unknown()
    return world_file, map_frame, base_frame, cfg, line_edges_topic


def twist_of(msg):
    """(twist (3,), covariance (3, 3)) of a TwistWithCovariance."""
    t = msg.twist
    return np.array([t.linear.x, t.linear.y, t.angular.z]), planar_covariance_3x3(msg.covariance)


def finite(*arrays):
    return all(np.all(np.isfinite(a)) for a in arrays)


class FusionNode:
    def __init__(self, world_file, map_frame, base_frame, cfg, line_edges_topic=''):
        key = rospy.search_param('robot_description')
        if key is None:
            raise GeometryError('robot_description is not set (launch/description.launch)')
        geometry = parse_urdf(rospy.get_param(key))
        world = load_world('world_file', world_file)
        self.map_width = world.line.width
        self.core = PoseFusion(geometry.steer_axes_xy, (world.line,), cfg)
        self.pairing = RectifiedPairing()
        self.map_frame, self.base_frame = map_frame, base_frame
        self.lock = threading.Lock()
        self.counters = dict(odom=0, odom_rectified=0, scan_poses=0, scan_poses_refused=0,
                             bad_inputs=0, line_updates=0)
        self.pending_nominal = None
        self.last_odom_stamp = None
        self.last_published = None
        self.pub = rospy.Publisher('~odom', Odometry, queue_size=10)
        self.diag_pub = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=10)
        for topic, kind, callback in (
                ('odom_rectified_twist', TwistWithCovarianceStamped, self.on_rectified),
                ('odom_nominal', Odometry, self.on_nominal), ('odom', Odometry, self.on_odom),
                ('scan_pose', PoseWithCovarianceStamped, self.on_scan_pose),
                ('scan_velocity', TwistWithCovarianceStamped, self.on_scan_velocity)):
            rospy.Subscriber(topic, kind, callback, queue_size=20, tcp_nodelay=True)
        self.line_edges_topic = line_edges_topic
        if line_edges_topic:
            rospy.Subscriber(line_edges_topic, LineEdges, self.on_line_edges, queue_size=1)
        rospy.Timer(rospy.Duration(1.0), self.publish_diagnostics)

    def on_line_edges(self, msg):
        try:
            line = line_of_edges(msg, self.map_width)
        except ValueError as exc:
            rospy.logwarn_throttle(5.0, f'localization_fusion: line edges ignored: {exc}')
            return
        with self.lock:
            self.core.zones = (line,)
            self.counters['line_updates'] += 1

    def refuse(self, what):
        with self.lock:
            self.counters['bad_inputs'] += 1
        rospy.logwarn_throttle(5.0, f'non-finite {what}: ignored')

    def on_rectified(self, msg):
        twist, cov = twist_of(msg.twist)
        if not finite(twist, cov):
            return self.refuse('rectified twist')
        with self.lock:
            self.use_ticks(self.pairing.add_rectified(msg.header.stamp.to_sec(), twist, cov))

    def on_nominal(self, msg):
        twist, cov = twist_of(msg.twist)
        if not finite(twist, cov):
            return self.refuse('nominal odometry')
        with self.lock:
            self.pending_nominal = TwistEstimate(twist, cov, 0.0, False)

    def on_odom(self, msg):
        twist, cov = twist_of(msg.twist)
        if not finite(twist, cov):
            return self.refuse('odometry')
        with self.lock:
            self.counters['odom'] += 1
            self.use_ticks(self.pairing.add_tick(msg.header.stamp.to_sec(), twist, cov))

    def use_ticks(self, ticks):
        """Feed the odometry ticks the pairing made ready (under the lock)."""
        for stamp, tick in ticks:
            self.counters['odom_rectified'] += int(tick.rectified)
            self.core.add_odometry(stamp, rectified=tick, nominal=self.pending_nominal)
            self.last_odom_stamp = stamp
            if self.core.initialised:
                self.publish()

    def on_scan_velocity(self, msg):
        twist, cov = twist_of(msg.twist)
        if not finite(twist, cov):
            return self.refuse('scan velocity')
        with self.lock:
            self.core.add_scan_velocity(msg.header.stamp.to_sec(), twist, cov)

    def on_scan_pose(self, msg):
        p = msg.pose.pose
        pose = np.array([p.position.x, p.position.y, yaw_of(p.orientation)])
        cov = planar_covariance_3x3(msg.pose.covariance)
        if not finite(pose, cov):
            return self.refuse('scan pose')
        stamp = msg.header.stamp.to_sec()
        with self.lock:
            self.counters['scan_poses'] += 1
            if not self.core.add_scan_pose(stamp, pose, cov):
                self.counters['scan_poses_refused'] += 1
            odom_alive = (self.last_odom_stamp is not None
                          and stamp - self.last_odom_stamp < self.core.cfg.max_odom_age_s)
            if not odom_alive:
                self.publish()

    def publish(self):
        """Publish the estimate, stamped with the time it is valid for (a late input never
        moves the state back, so this can be newer than the message just handled)."""
        if self.core.stamp == self.last_published:
            return
        self.last_published = self.core.stamp
        pose, pcov, twist, tcov, _ = self.core.estimate()
        msg = Odometry()
        msg.header.stamp, msg.header.frame_id = rospy.Time.from_sec(self.core.stamp), self.map_frame
        msg.child_frame_id = self.base_frame
        msg.pose.pose.position.x, msg.pose.pose.position.y = pose[0], pose[1]
        msg.pose.pose.orientation = quaternion_msg(pose[2])
        msg.pose.covariance = planar_covariance_6x6(pcov)
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = twist[0], twist[1]
        msg.twist.twist.angular.z = twist[2]
        msg.twist.covariance = planar_covariance_6x6(tcov)
        self.pub.publish(msg)

    def publish_diagnostics(self, _event):
        with self.lock:
            initialised, source = self.core.initialised, self.core.source
            values = dict(self.counters, **{f'source_{k}': v
                                            for k, v in self.core.source_counts.items()})
        if not initialised:
            level, message = DiagnosticStatus.WARN, 'waiting for a scan pose'
        else:
            level, message = DiagnosticStatus.OK, f'predicting with {source}'
        self.diag_pub.publish(diagnostic_array('localization_fusion', 'base', level, message,
                                               values, rospy.Time.now()))


@node_main
def main():
    rospy.init_node('localization_fusion')
    try:
        params = ParamReader.from_ros()
        priority = read_realtime_priority(params)
        config = read_config(params)
        set_realtime_priority(priority)
        FusionNode(*config)
    except (ConfigError, GeometryError) as exc:
        exit_on_config_error(exc)
    rospy.spin()
