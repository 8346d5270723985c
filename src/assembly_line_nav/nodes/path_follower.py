"""path_follower: follows a path of poses, then holds the goal, sending twists to the controller.

The stand-in for the paper's off-the-shelf planner (core: control.path_following). One
twist is computed per pose message, at the message's stamp; no pose, no twist (the controller's
command timeout then stops the base). Its gains do not depend on which controller runs.

:ROS Parameters:
    ``~pose_topic`` (str, ``/ground_truth/odom``): pose source.
    ``~pose_type`` (str, ``odometry``): ``odometry`` (nav_msgs/Odometry) or
    ``pose_with_covariance`` (geometry_msgs/PoseWithCovarianceStamped, e.g. localization).
    ``~waypoints`` (list of [x_m, y_m, yaw_deg], in ``~frame_id``): the path; one waypoint = hold.
    ``~path_topic`` (str, ``''``): if set, nav_msgs/Path messages replace the path (and restart
    its timing at their arrival).
    ``~start_time`` (s sim, 0.0): the path starts at max(this, first pose time); before it the
    robot holds the first waypoint.
    ``~frame_id`` (str, ``map``): frame of the waypoints and poses.
    ``~speed`` (m/s, 0.3), ``~max_accel`` (m/s^2, 0.5), ``~k_position`` (1/s, 1.5),
    ``~k_yaw`` (1/s, 1.5), ``~lookahead`` (m, 0.2), ``~max_linear_speed`` (m/s, 0.6),
    ``~max_angular_speed`` (rad/s, 0.6), ``~goal_tolerance`` (m, 0.01),
    ``~progress_window`` (m, 1.0).
    ``~actual_path_period`` (s sim, 0.5): sampling of the driven path for rviz.

:ROS Subscribers:
    ``~pose_topic`` (see above); ``~path_topic`` (nav_msgs/Path, optional).

:ROS Publishers:
    ``base/twist_controller/command`` (geometry_msgs/Twist): the body twist.
    ``base/twist_controller/command_stamped`` (geometry_msgs/TwistStamped): the same twist,
    stamped with the pose's stamp (a lock-stepped controller waits for the one of its cycle).
    ``~path`` (nav_msgs/Path, latched): the desired path.
    ``~actual_path`` (nav_msgs/Path): the driven path, for rviz.
    ``/diagnostics``: cross-track error, progress, refused poses.
"""
import math
import sys

import diagnostic_updater
import rospy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg

from assembly_line_nav.control.path_following import FollowerConfig, Path, PathError, PathFollower
from assembly_line_nav.ros.node import node_main

GAIN_KEYS = ('speed', 'max_accel', 'k_position', 'k_yaw', 'lookahead', 'max_linear_speed',
             'max_angular_speed', 'goal_tolerance', 'progress_window')


def yaw_of(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def pose_msg(x, y, yaw, frame, stamp):
    p = PoseStamped()
    p.header.frame_id = frame
    p.header.stamp = stamp
    p.pose.position.x, p.pose.position.y = float(x), float(y)
    p.pose.orientation.z, p.pose.orientation.w = math.sin(yaw / 2), math.cos(yaw / 2)
    return p


class PathFollowerNode:
    def __init__(self):
        self.frame_id = rospy.get_param('~frame_id', 'map')
        cfg = {k: rospy.get_param(f'~{k}') for k in GAIN_KEYS if rospy.has_param(f'~{k}')}
        self.config = FollowerConfig.from_dict(cfg)
        waypoints = rospy.get_param('~waypoints', None)
        path_topic = rospy.get_param('~path_topic', '')
        if waypoints is None and not path_topic:
            raise PathError('set ~waypoints ([[x_m, y_m, yaw_deg], ...]) or ~path_topic')
        self.start_time = float(rospy.get_param('~start_time', 0.0))
        self.actual_period = float(rospy.get_param('~actual_path_period', 0.5))
        pose_type = rospy.get_param('~pose_type', 'odometry')
        types = {'odometry': Odometry, 'pose_with_covariance': PoseWithCovarianceStamped}
        if pose_type not in types:
            raise PathError(f'~pose_type must be one of {sorted(types)}, got {pose_type!r}')
        self.follower = None
        self.path = None
        self.refused = 0
        self.last = None
        self.actual = PathMsg()
        self.actual.header.frame_id = self.frame_id
        self.last_actual_t = -math.inf

        self.pub_cmd = rospy.Publisher('base/twist_controller/command', Twist, queue_size=1)
        # a queue, not the newest only: the experiment recorder logs every one
        self.pub_cmd_stamped = rospy.Publisher('base/twist_controller/command_stamped',
                                               TwistStamped, queue_size=10, tcp_nodelay=True)
        self.pub_path = rospy.Publisher('~path', PathMsg, queue_size=1, latch=True)
        self.pub_actual = rospy.Publisher('~actual_path', PathMsg, queue_size=1)
        self.updater = diagnostic_updater.Updater()
        self.updater.setHardwareID('path_follower')
        self.updater.add('tracking', self.diagnose)
        if waypoints is not None:
            try:
                wp = [[float(x), float(y), math.radians(float(yaw))] for x, y, yaw in waypoints]
            except (TypeError, ValueError):
                raise PathError(f'~waypoints must be [[x_m, y_m, yaw_deg], ...], got '
                                f'{waypoints!r}') from None
            self.set_path(Path(wp), None)
        if path_topic:
            rospy.Subscriber(path_topic, PathMsg, self.on_path, queue_size=1)
        rospy.Subscriber(rospy.get_param('~pose_topic', '/ground_truth/odom'), types[pose_type],
                         self.on_pose, queue_size=1)

    def set_path(self, path, start_time):
        self.path = path
        self.pending_start = start_time
        self.follower = None
        msg = PathMsg()
        msg.header.frame_id = self.frame_id
        msg.header.stamp = rospy.Time.now()
        msg.poses = [pose_msg(x, y, yaw, self.frame_id, msg.header.stamp)
                     for x, y, yaw in path.waypoints]
        self.pub_path.publish(msg)

    def on_path(self, msg):
        if msg.header.frame_id and msg.header.frame_id != self.frame_id:
            rospy.logerr_throttle(5.0, f'path in frame {msg.header.frame_id!r} refused: '
                                  f'expected {self.frame_id!r}')
            return
        try:
            path = Path([[p.pose.position.x, p.pose.position.y, yaw_of(p.pose.orientation)]
                         for p in msg.poses])
        except PathError as exc:
            rospy.logerr(f'path refused: {exc}')
            return
        self.set_path(path, rospy.get_time())

    def on_pose(self, msg):
        pose = msg.pose.pose
        t = msg.header.stamp.to_sec()
        if self.path is None:
            return
        if self.follower is None:
            start = max(self.start_time, t) if self.pending_start is None else self.pending_start
            self.follower = PathFollower(self.path, self.config, start)
        try:
            out = self.follower.update(t, (pose.position.x, pose.position.y,
                                           yaw_of(pose.orientation)))
        except PathError as exc:
            self.refused += 1
            rospy.logwarn_throttle(5.0, f'pose refused: {exc}')
            return
        cmd = Twist()
        cmd.linear.x, cmd.linear.y, cmd.angular.z = out.twist
        stamped = TwistStamped(twist=cmd)
        stamped.header.stamp = msg.header.stamp
        stamped.header.frame_id = 'base_footprint'
        # the stamped one first: line_sim (~wait_for_messages) waits for the plain one
        self.pub_cmd_stamped.publish(stamped)
        self.pub_cmd.publish(cmd)
        self.last = out
        if t - self.last_actual_t >= self.actual_period:
            self.last_actual_t = t
            self.actual.header.stamp = msg.header.stamp
            self.actual.poses.append(pose_msg(pose.position.x, pose.position.y,
                                              yaw_of(pose.orientation), self.frame_id,
                                              msg.header.stamp))
            self.pub_actual.publish(self.actual)
        self.updater.update()

    def diagnose(self, stat):
        if self.last is None:
            stat.summary(DiagnosticStatus.WARN, 'no pose yet')
        else:
            stat.summary(DiagnosticStatus.OK, 'goal reached' if self.last.goal_reached
                         else 'following')
            stat.add('cross-track error (m)', f'{self.last.cross_track_error:.4f}')
            stat.add('progress (m)', f'{self.last.progress:.3f}')
            stat.add('path length (m)', f'{self.path.length:.3f}')
        stat.add('refused poses', str(self.refused))
        return stat


@node_main
def main():
    rospy.init_node('path_follower')
    try:
        PathFollowerNode()
    except PathError as exc:
        rospy.logfatal(f'path_follower: bad configuration: {exc}')
        sys.exit(1)
    rospy.spin()
