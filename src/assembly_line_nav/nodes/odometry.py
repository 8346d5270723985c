"""Wheel odometry rectified by the surface velocity (eq. 3 of the paper).

Every ``joint_states`` message gives the four steering angles and drive rates (matched by
joint name); each wheel's velocity over its floor is rectified by the absolute surface velocity
under it, ``v_rectified = v_encoder + v_surf`` (wheel_odometry.WheelOdometry), the body twist is
their weighted least-squares rigid motion, and the pose is integrated with the midpoint rule.
The nominal (encoder-only) odometry is integrated alongside, for comparison and for the fusion's
fallback. Without a fresh surface velocity message the rectified odometry is the nominal one
and is flagged unrectified (large twist covariance), since on the line it is then wrong.

:ROS Parameters:
  ``robot_description`` (str, required, searched upwards): geometry (steering axes, radius).
  ``~odom_frame`` (odom), ``~base_frame`` (base_footprint).
  ``~publish_tf`` (bool, true): broadcast odom -> base_frame (exactly one node may own it;
  line_sim's ``~publish_ground_truth_tf`` must then be false).
  ``~encoder_velocity_std_mps`` (m/s, 0.005): per-wheel velocity noise of the encoders.
  ``~stale_surface_std_mps`` (m/s, 0.5): std given to a wheel on the line whose surface
  velocity is stale.
  ``~surface_timeout_s`` (s, 0.25): older surface velocity is not used.
  ``~unrectified_std_mps`` (m/s, 0.3): twist std added while no surface velocity is available.
:ROS Subscribers:
  ``joint_states`` (sensor_msgs/JointState), ``surface_velocity``
  (assembly_line_nav/SurfaceVelocityArray, base_footprint).
:ROS Publishers:
  ``odom`` (nav_msgs/Odometry: rectified, pose in odom, twist in base_frame),
  ``odom_nominal`` (nav_msgs/Odometry: encoders only), ``/tf`` (odom -> base_frame),
  ``/diagnostics``.
"""
import bisect
import math
import sys
import threading

import numpy as np
import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from assembly_line_nav.common.robot_geometry import GeometryError, parse_urdf
from assembly_line_nav.localization.wheel_odometry import (
    SurfaceAtWheels,
    TwistEstimate,
    WheelOdometry,
)
from assembly_line_nav.msg import SurfaceVelocityArray
from assembly_line_nav.ros.node import node_main


def cov6(cov3):
    c = np.diag([0.0, 0.0, 1e-6, 1e-6, 1e-6, 0.0])
    for i, a in enumerate((0, 1, 5)):
        for j, b in enumerate((0, 1, 5)):
            c[a, b] = cov3[i, j]
    return c.reshape(-1).tolist()


class OdometryNode:
    def __init__(self):
        key = rospy.search_param('robot_description')
        if key is None:
            raise GeometryError('robot_description is not set (launch/description.launch)')
        self.geometry = parse_urdf(rospy.get_param(key))
        self.odom_frame = rospy.get_param('~odom_frame', 'odom')
        self.base_frame = rospy.get_param('~base_frame', 'base_footprint')
        self.publish_tf = bool(rospy.get_param('~publish_tf', True))
        self.surface_timeout = float(rospy.get_param('~surface_timeout_s', 0.25))
        self.unrectified_var = float(rospy.get_param('~unrectified_std_mps', 0.3)) ** 2
        enc = float(rospy.get_param('~encoder_velocity_std_mps', 0.005))
        stale = float(rospy.get_param('~stale_surface_std_mps', 0.5))
        if not self.surface_timeout > 0 or not self.unrectified_var > 0:
            raise ValueError('~surface_timeout_s and ~unrectified_std_mps must be > 0')
        g = self.geometry
        self.rectified = WheelOdometry(g.steer_axes_xy, g.wheel_radius, enc, stale)
        self.nominal = WheelOdometry(g.steer_axes_xy, g.wheel_radius, enc, stale)
        self.wheel_index = {name: i for i, name in enumerate(g.wheel_names)}
        self.lock = threading.Lock()
        self.surface_t, self.surface_hist = [], []    # recent messages, by stamp
        self.joint_index = None
        self.counters = dict(joint_states=0, bad_joint_states=0, surface=0, bad_surface=0,
                             unrectified=0)
        self.odom_pub = rospy.Publisher('odom', Odometry, queue_size=10)
        self.nominal_pub = rospy.Publisher('odom_nominal', Odometry, queue_size=10)
        self.diag_pub = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=10)
        self.tf = tf2_ros.TransformBroadcaster() if self.publish_tf else None
        rospy.Subscriber('surface_velocity', SurfaceVelocityArray, self.on_surface,
                         queue_size=5, tcp_nodelay=True)
        rospy.Subscriber('joint_states', JointState, self.on_joints, queue_size=20,
                         tcp_nodelay=True)
        rospy.Timer(rospy.Duration(1.0), self.publish_diagnostics)
        rospy.loginfo('odometry up: %d wheels, publish_tf=%s', g.num_wheels, self.publish_tf)

    def on_surface(self, msg):
        n = self.geometry.num_wheels
        v, var = np.zeros((n, 2)), np.zeros(n)
        on, stale, seen = np.zeros(n, bool), np.ones(n, bool), np.zeros(n, bool)
        for w in msg.wheels:
            i = self.wheel_index.get(w.wheel)
            if i is None:
                continue
            v[i] = (w.velocity.x, w.velocity.y)
            var[i] = 0.5 * (w.covariance[0] + w.covariance[3])
            on[i], stale[i], seen[i] = w.on_line, w.stale, True
        if not seen.all() or not np.all(np.isfinite(v)) or not np.all(np.isfinite(var)):
            self.counters['bad_surface'] += 1
            rospy.logwarn_throttle(5.0, 'surface velocity lacks wheels or is not finite: '
                                   'ignored')
            return
        stamp = msg.header.stamp.to_sec() or rospy.get_time()
        with self.lock:
            if self.surface_t and stamp < self.surface_t[-1]:
                self.surface_t, self.surface_hist = [], []     # time jumped back
            self.surface_t.append(stamp)
            self.surface_hist.append(SurfaceAtWheels(v, var, on, stale))
            while self.surface_t[0] < stamp - 2.0:
                self.surface_t.pop(0)
                self.surface_hist.pop(0)
            self.counters['surface'] += 1

    def surface_at(self, t):
        """The surface velocity message nearest to ``t`` (joint states may lag behind in
        their queue), or None if none is within ~surface_timeout_s."""
        if not self.surface_t:
            return None
        i = bisect.bisect_left(self.surface_t, t)
        best = min((j for j in (i - 1, i) if 0 <= j < len(self.surface_t)),
                   key=lambda j: abs(self.surface_t[j] - t))
        if abs(self.surface_t[best] - t) > self.surface_timeout:
            return None
        return self.surface_hist[best]

    def read_joints(self, msg):
        g = self.geometry
        if self.joint_index is None or len(msg.name) != self.joint_index[2]:
            try:
                self.joint_index = ([msg.name.index(j) for j in g.steer_joints],
                                    [msg.name.index(j) for j in g.drive_joints], len(msg.name))
            except ValueError:
                self.joint_index = None
                return None
        s_idx, d_idx, _ = self.joint_index
        try:
            steer = np.array([msg.position[i] for i in s_idx])
            rates = np.array([msg.velocity[i] for i in d_idx])
        except IndexError:
            return None
        if not (np.all(np.isfinite(steer)) and np.all(np.isfinite(rates))):
            return None
        return steer, rates

    def on_joints(self, msg):
        joints = self.read_joints(msg)
        if joints is None:
            self.counters['bad_joint_states'] += 1
            rospy.logwarn_throttle(5.0, 'joint_states lacks the steering/drive joints or holds '
                                   'non-finite values: skipped')
            return
        steer, rates = joints
        stamp = msg.header.stamp if not msg.header.stamp.is_zero() else rospy.Time.now()
        t = stamp.to_sec()
        with self.lock:
            self.counters['joint_states'] += 1
            nominal = self.nominal.twist(steer, rates)
            surface = self.surface_at(t)
            if surface is not None:
                rect = self.rectified.twist(steer, rates, surface)
            else:
                self.counters['unrectified'] += 1
                rect = TwistEstimate(nominal.twist, nominal.covariance
                                     + np.eye(3) * self.unrectified_var, nominal.residual_rms,
                                     False)
            self.nominal.integrate(nominal, t)
            self.rectified.integrate(rect, t)
            self.publish(self.odom_pub, self.rectified, rect, stamp)
            self.publish(self.nominal_pub, self.nominal, nominal, stamp)
            if self.tf is not None:
                self.send_tf(self.rectified.pose, stamp)

    def publish(self, pub, odo, est, stamp):
        msg = Odometry()
        msg.header.stamp, msg.header.frame_id = stamp, self.odom_frame
        msg.child_frame_id = self.base_frame
        msg.pose.pose.position.x, msg.pose.pose.position.y = odo.pose[0], odo.pose[1]
        msg.pose.pose.orientation.z = math.sin(odo.pose[2] / 2)
        msg.pose.pose.orientation.w = math.cos(odo.pose[2] / 2)
        msg.pose.covariance = cov6(odo.covariance)
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = est.twist[0], est.twist[1]
        msg.twist.twist.angular.z = est.twist[2]
        msg.twist.covariance = cov6(est.covariance)
        pub.publish(msg)

    def send_tf(self, pose, stamp):
        msg = TransformStamped()
        msg.header.stamp, msg.header.frame_id = stamp, self.odom_frame
        msg.child_frame_id = self.base_frame
        msg.transform.translation.x, msg.transform.translation.y = pose[0], pose[1]
        msg.transform.rotation.z = math.sin(pose[2] / 2)
        msg.transform.rotation.w = math.cos(pose[2] / 2)
        self.tf.sendTransform(msg)

    def publish_diagnostics(self, _event):
        st = DiagnosticStatus(name='odometry', hardware_id='base')
        if self.counters['joint_states'] == 0:
            st.level, st.message = DiagnosticStatus.WARN, 'no joint states yet'
        elif not self.surface_t:
            st.level, st.message = DiagnosticStatus.WARN, 'no surface velocity: unrectified'
        else:
            st.level, st.message = DiagnosticStatus.OK, 'rectified (eq. 3)'
        values = dict(self.counters, distance_rectified=f'{self.rectified.distance:.3f}',
                      distance_nominal=f'{self.nominal.distance:.3f}')
        st.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[st])
        msg.header.stamp = rospy.Time.now()
        self.diag_pub.publish(msg)


@node_main
def main():
    rospy.init_node('odometry')
    try:
        OdometryNode()
    except (GeometryError, TypeError, ValueError) as exc:
        rospy.logfatal(f'odometry: bad configuration: {exc}')
        sys.exit(1)
    rospy.spin()
