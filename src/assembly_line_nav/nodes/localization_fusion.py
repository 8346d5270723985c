"""The pose the stack uses: scan-matcher poses fused with rectified wheel odometry.

A separate node (not inside the scan matcher) so that the matcher's heavy work never delays the
fast odometry-rate output, and so that either input can be replaced (pose_fusion.PoseFusion).
Prediction uses the rectified odometry while it is trustworthy, the nominal encoder odometry
only while all four wheels stand on static floor (checked against the line map at the current
estimate), else the scan matcher's velocity. Output at the odometry rate (or at the scan rate
when no odometry runs).

:ROS Parameters:
  ``robot_description`` (str, required, searched upwards): the wheel positions.
  ``~world_file`` (str, required): hall description; its line decides "static floor".
  ``~map_frame`` (map), ``~base_frame`` (base_footprint).
  ``~unrectified_twist_var`` (m^2/s^2, 0.01): rectified odometry whose twist variance exceeds
  this is taken as unrectified (the odometry node inflates it when surface data is missing).
  ``~fusion/*``: pose_fusion.FusionConfig (max_odom_age_s 0.2, max_scan_velocity_age_s 0.5,
  history_s 2, wheel_margin_m 0.05, no_source_std_mps 0.5, min_twist_std_mps 0.002,
  min_twist_std_radps 0.002, gate_chi2 50, max_rejections 10).
:ROS Subscribers:
  ``odom`` (nav_msgs/Odometry, rectified), ``odom_nominal`` (nav_msgs/Odometry),
  ``scan_pose`` (geometry_msgs/PoseWithCovarianceStamped), ``scan_velocity``
  (geometry_msgs/TwistWithCovarianceStamped).
:ROS Publishers:
  ``~odom`` (nav_msgs/Odometry: pose in map with covariance, twist in base_frame),
  ``/diagnostics``.
"""
import math
import sys
import threading

import numpy as np
import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry

from assembly_line_nav.common.line_world import World, WorldConfigError
from assembly_line_nav.common.robot_geometry import GeometryError, parse_urdf
from assembly_line_nav.localization.pose_fusion import FusionConfig, PoseFusion
from assembly_line_nav.localization.wheel_odometry import TwistEstimate
from assembly_line_nav.ros.node import node_main

IDX = (0, 1, 5)


def cov3(flat):
    c = np.asarray(flat, dtype=float).reshape(6, 6)
    return c[np.ix_(IDX, IDX)]


def cov6(c3):
    c = np.diag([0.0, 0.0, 1e-6, 1e-6, 1e-6, 0.0])
    c[np.ix_(IDX, IDX)] = c3
    return c.reshape(-1).tolist()


def yaw_of(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


class FusionNode:
    def __init__(self):
        key = rospy.search_param('robot_description')
        if key is None:
            raise GeometryError('robot_description is not set (launch/description.launch)')
        geometry = parse_urdf(rospy.get_param(key))
        world_file = rospy.get_param('~world_file', '')
        if not world_file:
            raise ValueError('~world_file is required (the line decides "static floor")')
        world = World.load(world_file)
        cfg = rospy.get_param('~fusion', {})
        if not isinstance(cfg, dict):
            raise ValueError('~fusion must be a dictionary')
        self.core = PoseFusion(geometry.steer_axes_xy, (world.line,), FusionConfig(**cfg))
        self.map_frame = rospy.get_param('~map_frame', 'map')
        self.base_frame = rospy.get_param('~base_frame', 'base_footprint')
        self.unrect_var = float(rospy.get_param('~unrectified_twist_var', 0.01))
        self.lock = threading.Lock()
        self.counters = dict(odom=0, scan_poses=0, scan_poses_refused=0, bad_inputs=0)
        self.pending_nominal = None
        self.pub = rospy.Publisher('~odom', Odometry, queue_size=10)
        self.diag_pub = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=10)
        rospy.Subscriber('odom_nominal', Odometry, self.on_nominal, queue_size=20,
                         tcp_nodelay=True)
        rospy.Subscriber('odom', Odometry, self.on_odom, queue_size=20, tcp_nodelay=True)
        rospy.Subscriber('scan_pose', PoseWithCovarianceStamped, self.on_scan_pose,
                         queue_size=10, tcp_nodelay=True)
        rospy.Subscriber('scan_velocity', TwistWithCovarianceStamped, self.on_scan_velocity,
                         queue_size=10, tcp_nodelay=True)
        rospy.Timer(rospy.Duration(1.0), self.publish_diagnostics)
        self.last_odom_stamp = None
        self.last_published = None

    @staticmethod
    def twist_of(msg):
        t = msg.twist.twist
        twist = np.array([t.linear.x, t.linear.y, t.angular.z])
        return twist, cov3(msg.twist.covariance)

    def on_nominal(self, msg):
        twist, cov = self.twist_of(msg)
        if not (np.all(np.isfinite(twist)) and np.all(np.isfinite(cov))):
            self.counters['bad_inputs'] += 1
            return
        with self.lock:
            self.pending_nominal = TwistEstimate(twist, cov, 0.0, False)

    def on_odom(self, msg):
        twist, cov = self.twist_of(msg)
        if not (np.all(np.isfinite(twist)) and np.all(np.isfinite(cov))):
            self.counters['bad_inputs'] += 1
            rospy.logwarn_throttle(5.0, 'non-finite odometry: ignored')
            return
        rectified = TwistEstimate(twist, cov, 0.0, bool(cov[0, 0] <= self.unrect_var))
        stamp = msg.header.stamp
        with self.lock:
            self.counters['odom'] += 1
            self.core.add_odometry(stamp.to_sec(), rectified=rectified,
                                   nominal=self.pending_nominal)
            self.last_odom_stamp = stamp.to_sec()
            if self.core.initialised:
                self.publish()

    def on_scan_velocity(self, msg):
        t = msg.twist.twist
        twist = np.array([t.linear.x, t.linear.y, t.angular.z])
        cov = cov3(msg.twist.covariance)
        if not (np.all(np.isfinite(twist)) and np.all(np.isfinite(cov))):
            self.counters['bad_inputs'] += 1
            return
        with self.lock:
            self.core.add_scan_velocity(msg.header.stamp.to_sec(), twist, cov)

    def on_scan_pose(self, msg):
        p = msg.pose.pose
        pose = np.array([p.position.x, p.position.y, yaw_of(p.orientation)])
        cov = cov3(msg.pose.covariance)
        if not (np.all(np.isfinite(pose)) and np.all(np.isfinite(cov))):
            self.counters['bad_inputs'] += 1
            rospy.logwarn_throttle(5.0, 'non-finite scan pose: ignored')
            return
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
        stamp = rospy.Time.from_sec(self.core.stamp)
        pose, pcov, twist, tcov, _ = self.core.estimate()
        msg = Odometry()
        msg.header.stamp, msg.header.frame_id = stamp, self.map_frame
        msg.child_frame_id = self.base_frame
        msg.pose.pose.position.x, msg.pose.pose.position.y = pose[0], pose[1]
        msg.pose.pose.orientation.z = math.sin(pose[2] / 2)
        msg.pose.pose.orientation.w = math.cos(pose[2] / 2)
        msg.pose.covariance = cov6(pcov)
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = twist[0], twist[1]
        msg.twist.twist.angular.z = twist[2]
        msg.twist.covariance = cov6(tcov)
        self.pub.publish(msg)

    def publish_diagnostics(self, _event):
        st = DiagnosticStatus(name='localization_fusion', hardware_id='base')
        if not self.core.initialised:
            st.level, st.message = DiagnosticStatus.WARN, 'waiting for a scan pose'
        else:
            st.level = DiagnosticStatus.OK
            st.message = f'predicting with {self.core.source}'
        values = dict(self.counters, **{f'source_{k}': v
                                        for k, v in self.core.source_counts.items()})
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = rospy.Time.now()
        self.diag_pub.publish(msg)


@node_main
def main():
    rospy.init_node('localization_fusion')
    try:
        FusionNode()
    except (GeometryError, WorldConfigError, TypeError, ValueError) as exc:
        rospy.logfatal(f'localization_fusion: bad configuration: {exc}')
        sys.exit(1)
    rospy.spin()
