"""Wheel odometry rectified by the surface velocity (eq. 3 of the paper).

Every ``joint_states`` message gives the four steering angles and drive rates (matched by
joint name); each wheel's velocity over its floor is rectified by the absolute surface velocity
under it, ``v_rectified = v_encoder + v_surf`` (wheel_odometry.WheelOdometry), the body twist is
their weighted least-squares rigid motion, and the pose is integrated with the midpoint rule.
The nominal (encoder-only) odometry is integrated alongside, for comparison and for the fusion's
fallback. The surface velocity message nearest to each joint state's stamp is used
(rectified_odometry.RectifiedOdometry, a bounded history); without one within
``~surface_timeout_s`` the tick is unrectified: ``odom`` then carries the encoders' twist with
``~unrectified_std_mps`` added to its covariance, and ``odom_rectified_twist`` is not published
for it. That topic, not a covariance value, is the signal: the fusion trusts an odometry tick
only if a rectified twist with the same stamp arrived.

Threads: the two subscriber callbacks and the diagnostics timer share the core and the counters
under ``self.lock``; the callbacks convert their message outside it.

:ROS Parameters:
  ``robot_description`` (str, required, searched upwards): geometry (steering axes, radius).
  ``~odom_frame`` (odom), ``~base_frame`` (base_footprint).
  ``~publish_tf`` (bool, true): broadcast odom -> base_frame (exactly one node may own it;
  line_sim's ``~publish_ground_truth_tf`` must then be false).
  ``~encoder_velocity_std_mps`` (m/s, 0.005): per-wheel velocity noise of the encoders.
  ``~stale_surface_std_mps`` (m/s, 0.5): std given to a wheel on the line whose surface
  velocity is stale.
  ``~surface_timeout_s`` (s, 0.25): older surface velocity is not used.
  ``~unrectified_std_mps`` (m/s, 0.3): twist std added to ``odom`` while no surface velocity is
  available (an honest uncertainty for generic consumers, not a flag).
  ``~realtime_priority`` (int, 0..99, default 0): SCHED_FIFO priority of every thread of the
  node, 0 = the normal scheduler (ros/scheduling.py; launch/realtime.launch sets it).
  Unknown parameters, wrong types, NaN and values <= 0 stop the node (exit status 2).
:ROS Subscribers:
  ``joint_states`` (sensor_msgs/JointState), ``surface_velocity``
  (assembly_line_nav/SurfaceVelocityArray, base_footprint).
:ROS Publishers:
  ``odom_rectified_twist`` (geometry_msgs/TwistWithCovarianceStamped, base_frame): the eq. 3
  twist, published (before ``odom``, same stamp) only for ticks rectified by a surface velocity.
  ``odom`` (nav_msgs/Odometry: rectified when possible, pose in odom, twist in base_frame),
  ``odom_nominal`` (nav_msgs/Odometry: encoders only), ``/tf`` (odom -> base_frame),
  ``/diagnostics``.
"""
import threading

import numpy as np
import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TransformStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from assembly_line_nav.common.robot_geometry import GeometryError, parse_urdf
from assembly_line_nav.common.se2 import planar_covariance_6x6
from assembly_line_nav.localization.rectified_odometry import OdometryConfig, RectifiedOdometry
from assembly_line_nav.localization.wheel_odometry import SurfaceAtWheels
from assembly_line_nav.msg import SurfaceVelocityArray
from assembly_line_nav.ros.conversions import diagnostic_array, quaternion_msg
from assembly_line_nav.ros.node import node_main, set_realtime_priority
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.scheduling import read_realtime_priority


def read_config(params):
    """(frames and publish_tf as a dict, OdometryConfig) from a ParamReader; ConfigError."""
    node = dict(odom_frame=params.get('odom_frame', 'odom', str),
                base_frame=params.get('base_frame', 'base_footprint', str),
                publish_tf=params.get('publish_tf', True, bool))

    def positive(name, default, unit):
        return params.get(name, default, float, low=0.0, low_inclusive=False, unit=unit)
    cfg = OdometryConfig(
        encoder_velocity_std_mps=positive('encoder_velocity_std_mps', 0.005, 'm/s'),
        stale_surface_std_mps=positive('stale_surface_std_mps', 0.5, 'm/s'),
        surface_timeout_s=positive('surface_timeout_s', 0.25, 's'),
        unrectified_std_mps=positive('unrectified_std_mps', 0.3, 'm/s'))
    params.check_unknown()
    return node, cfg


def surface_of(msg, wheel_index):
    """SurfaceAtWheels of a SurfaceVelocityArray, or None if a wheel is missing or not finite."""
    n = len(wheel_index)
    v, var = np.zeros((n, 2)), np.zeros(n)
    on, stale, seen = np.zeros(n, bool), np.ones(n, bool), np.zeros(n, bool)
    for w in msg.wheels:
        i = wheel_index.get(w.wheel)
        if i is None:
            continue
        v[i] = (w.velocity.x, w.velocity.y)
        var[i] = 0.5 * (w.covariance[0] + w.covariance[3])
        on[i], stale[i], seen[i] = w.on_line, w.stale, True
    if not seen.all() or not np.all(np.isfinite(v)) or not np.all(np.isfinite(var)):
        return None
    return SurfaceAtWheels(v, var, on, stale)


class JointReader:
    """Steering angles and drive rates out of a JointState, by joint name (index cached)."""

    def __init__(self, steer_joints, drive_joints):
        self.steer_joints, self.drive_joints = list(steer_joints), list(drive_joints)
        self.index = None

    def read(self, msg):
        """(steer (N,), rates (N,)), or None if joints are missing or values not finite."""
        if self.index is None or self.index[2] != list(msg.name):
            try:
                self.index = ([msg.name.index(j) for j in self.steer_joints],
                              [msg.name.index(j) for j in self.drive_joints], list(msg.name))
            except ValueError:
                self.index = None
                return None
        s_idx, d_idx, _ = self.index
        try:
            steer = np.array([msg.position[i] for i in s_idx], dtype=float)
            rates = np.array([msg.velocity[i] for i in d_idx], dtype=float)
        except IndexError:
            return None
        if not (np.all(np.isfinite(steer)) and np.all(np.isfinite(rates))):
            return None
        return steer, rates


def odometry_msg(pose, pose_cov, twist_est, stamp, frame, child):
    msg = Odometry()
    msg.header.stamp, msg.header.frame_id = stamp, frame
    msg.child_frame_id = child
    msg.pose.pose.position.x, msg.pose.pose.position.y = pose[0], pose[1]
    msg.pose.pose.orientation = quaternion_msg(pose[2])
    msg.pose.covariance = planar_covariance_6x6(pose_cov)
    msg.twist.twist.linear.x, msg.twist.twist.linear.y = twist_est.twist[:2]
    msg.twist.twist.angular.z = twist_est.twist[2]
    msg.twist.covariance = planar_covariance_6x6(twist_est.covariance)
    return msg


class OdometryNode:
    def __init__(self, node_cfg, cfg):
        key = rospy.search_param('robot_description')
        if key is None:
            raise GeometryError('robot_description is not set (launch/description.launch)')
        g = parse_urdf(rospy.get_param(key))
        self.odom_frame, self.base_frame = node_cfg['odom_frame'], node_cfg['base_frame']
        self.core = RectifiedOdometry(g.steer_axes_xy, g.wheel_radius, cfg)
        self.wheel_index = {name: i for i, name in enumerate(g.wheel_names)}
        self.joints = JointReader(g.steer_joints, g.drive_joints)
        self.lock = threading.Lock()
        self.counters = dict(joint_states=0, bad_joint_states=0, surface=0, bad_surface=0,
                             unrectified=0)
        self.rect_pub = rospy.Publisher('odom_rectified_twist', TwistWithCovarianceStamped,
                                        queue_size=10)
        self.odom_pub = rospy.Publisher('odom', Odometry, queue_size=10)
        self.nominal_pub = rospy.Publisher('odom_nominal', Odometry, queue_size=10)
        self.diag_pub = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=10)
        self.tf = tf2_ros.TransformBroadcaster() if node_cfg['publish_tf'] else None
        rospy.Subscriber('surface_velocity', SurfaceVelocityArray, self.on_surface,
                         queue_size=5, tcp_nodelay=True)
        rospy.Subscriber('joint_states', JointState, self.on_joints, queue_size=20,
                         tcp_nodelay=True)
        rospy.Timer(rospy.Duration(1.0), self.publish_diagnostics)
        rospy.loginfo('odometry up: %d wheels, publish_tf=%s', g.num_wheels,
                      node_cfg['publish_tf'])

    def on_surface(self, msg):
        surface = surface_of(msg, self.wheel_index)
        if surface is None:
            with self.lock:
                self.counters['bad_surface'] += 1
            rospy.logwarn_throttle(5.0, 'surface velocity lacks wheels or is not finite: '
                                   'ignored')
            return
        stamp = msg.header.stamp.to_sec() or rospy.get_time()
        with self.lock:
            self.core.add_surface(stamp, surface)
            self.counters['surface'] += 1

    def on_joints(self, msg):
        try:
            self.take_joints(msg)
        except rospy.ROSException:
            if not rospy.is_shutdown():
                raise
            # a joint state in flight while rospy shuts down: its publishers are closed

    def take_joints(self, msg):
        joints = self.joints.read(msg)
        if joints is None:
            with self.lock:
                self.counters['bad_joint_states'] += 1
            rospy.logwarn_throttle(5.0, 'joint_states lacks the steering/drive joints or holds '
                                   'non-finite values: skipped')
            return
        stamp = msg.header.stamp if not msg.header.stamp.is_zero() else rospy.Time.now()
        with self.lock:
            self.counters['joint_states'] += 1
            tick = self.core.tick(stamp.to_sec(), *joints)
            self.counters['unrectified'] += int(not tick.rectified)
            if tick.rectified:
                self.publish_rectified_twist(tick.rectified_twist, stamp)
            rect, nominal = self.core.rectified, self.core.nominal
            self.odom_pub.publish(odometry_msg(rect.pose, rect.covariance, tick.rectified_twist,
                                               stamp, self.odom_frame, self.base_frame))
            self.nominal_pub.publish(odometry_msg(nominal.pose, nominal.covariance,
                                                  tick.nominal_twist, stamp, self.odom_frame,
                                                  self.base_frame))
            if self.tf is not None:
                self.send_tf(rect.pose, stamp)

    def publish_rectified_twist(self, est, stamp):
        msg = TwistWithCovarianceStamped()
        msg.header.stamp, msg.header.frame_id = stamp, self.base_frame
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = est.twist[:2]
        msg.twist.twist.angular.z = est.twist[2]
        msg.twist.covariance = planar_covariance_6x6(est.covariance)
        self.rect_pub.publish(msg)

    def send_tf(self, pose, stamp):
        msg = TransformStamped()
        msg.header.stamp, msg.header.frame_id = stamp, self.odom_frame
        msg.child_frame_id = self.base_frame
        msg.transform.translation.x, msg.transform.translation.y = pose[0], pose[1]
        msg.transform.rotation = quaternion_msg(pose[2])
        self.tf.sendTransform(msg)

    def publish_diagnostics(self, _event):
        with self.lock:
            counters = dict(self.counters)
            have_surface = len(self.core.surface) > 0
            values = dict(counters, distance_rectified=f'{self.core.rectified.distance:.3f}',
                          distance_nominal=f'{self.core.nominal.distance:.3f}')
        if counters['joint_states'] == 0:
            level, message = DiagnosticStatus.WARN, 'no joint states yet'
        elif not have_surface:
            level, message = DiagnosticStatus.WARN, 'no surface velocity: unrectified'
        else:
            level, message = DiagnosticStatus.OK, 'rectified (eq. 3)'
        self.diag_pub.publish(diagnostic_array('odometry', 'base', level, message, values,
                                               rospy.Time.now()))


@node_main
def main():
    rospy.init_node('odometry')
    try:
        params = ParamReader.from_ros()
        priority = read_realtime_priority(params)
        config = read_config(params)
        set_realtime_priority(priority)
        OdometryNode(*config)
    except (ConfigError, GeometryError) as exc:
        exit_on_config_error(exc)
    rospy.spin()
