"""path_follower: follows a path of poses, then holds the goal, sending twists to the controller.

The stand-in for the paper's off-the-shelf planner (core: control.path_following). One
twist is computed per pose message, at the message's stamp; no pose, no twist (the controller's
command timeout then stops the base). With a car goal every pose is answered: a zero twist
(stand still) until the car is tracked and the start time has come, and while the car is lost,
so a simulator lock-stepped to the twists never waits in vain. Its gains do not depend on which
controller runs.

:ROS Parameters:
    Read by control.follower_params.read_config (types, units, bounds); a wrong type, a value
    out of bounds or an unknown name stops the node with one line naming it (exit status 2).
    ``~pose_topic`` (str, ``/localization/odom``): pose source, the on-board localization
    (launch/localization.launch); simulation launch files set ``/ground_truth/odom``.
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
    ``~car_goal`` ({car: id or ``nearest``, x_m, y_m, yaw_deg}, unset): a goal relative to a
    tracked car (control.car_goal): approach it across static floor and the line, then ride
    along; it replaces the waypoints. ``~car_goal_topic`` (str, ``''``): if set,
    assembly_line_nav/CarGoal messages set (replace) the car goal. ``~cars_topic`` (str,
    ``/cars``): the car tracker's output. ``~car_timeout_s`` (s, 1.0): a car not seen this long
    stops the base (zero twists). ``~car_k_integral`` (1/s^2, 0.5), ``~car_integral_zone_m``
    (m, 0.05), ``~car_integral_max_mps`` (m/s, 0.05): the hold's integral term near the goal.
    ``~car_lead_s`` (s, 0.04): the car's velocity fed forward is the one this long after the
    pose (the base's lag behind a twist), carried there with the car's acceleration: the slope
    of its tracked velocity over ``~car_accel_window_s`` (s, 0.2), bounded by
    ``~car_max_accel`` (m/s^2, 1.0).
    ``~actual_path_period`` (s sim, 0.5): sampling of the driven path for rviz;
    ``~actual_path_max_poses`` (int, 600): the driven path keeps the newest this many poses
    (5 min at 0.5 s), and is only built into a message while someone subscribes.
    ``~diagnostic_period`` (float, default 1.0): period of the /diagnostics report, s.
    ``~realtime_priority`` (int, 0..99, default 0): SCHED_FIFO priority of every thread of
    the node, 0 = the normal scheduler (ros/scheduling.py; launch/realtime.launch sets it).

:ROS Subscribers:
    ``~pose_topic`` (see above); ``~path_topic`` (nav_msgs/Path, optional);
    ``~cars_topic`` (assembly_line_nav/Cars) and ``~car_goal_topic`` (assembly_line_nav/CarGoal)
    with a car goal.

:ROS Publishers:
    ``base/twist_controller/command`` (geometry_msgs/Twist): the body twist.
    ``base/twist_controller/command_stamped`` (geometry_msgs/TwistStamped): the same twist,
    stamped with the pose's stamp (a lock-stepped controller waits for the one of its cycle).
    ``~path`` (nav_msgs/Path, latched): the desired path.
    ``~actual_path`` (nav_msgs/Path): the driven path, for rviz.
    ``/diagnostics``: cross-track error, progress, refused poses.

Threads and locks: the pose and the path callbacks run in threads of their own and both use
the session (control.path_following.FollowingSession) and the driven path; ``self.lock``
guards both, and the diagnostics task takes it to read them. Messages are built from copies
and published outside the lock.
"""
import threading

import rospy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg

from assembly_line_nav.control.car_goal import CarGoal, CarGoalFollower, CarState
from assembly_line_nav.control.follower_params import read_config
from assembly_line_nav.control.path_following import (
    DrivenPath,
    FollowingSession,
    Path,
    PathError,
)
from assembly_line_nav.msg import CarGoal as CarGoalMsg
from assembly_line_nav.msg import Cars
from assembly_line_nav.ros.conversions import quaternion_msg, yaw_of
from assembly_line_nav.ros.node import diagnostic_updater_for, node_main, set_realtime_priority
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.scheduling import read_realtime_priority

POSE_MESSAGES = {'odometry': Odometry, 'pose_with_covariance': PoseWithCovarianceStamped}

#: The twist of a car goal without a car (the controller holds the base where it is).
STAND_STILL = (0.0, 0.0, 0.0)


def pose_msg(x, y, yaw, frame, stamp):
    p = PoseStamped()
    p.header.frame_id = frame
    p.header.stamp = stamp
    p.pose.position.x, p.pose.position.y = float(x), float(y)
    p.pose.orientation = quaternion_msg(yaw)
    return p


def path_msg(poses, frame, stamp):
    """nav_msgs/Path of (x, y, yaw) poses, or of (t, x, y, yaw) ones stamped with their t."""
    msg = PathMsg()
    msg.header.frame_id = frame
    msg.header.stamp = stamp
    for pose in poses:
        t = rospy.Time.from_sec(pose[0]) if len(pose) == 4 else stamp
        msg.poses.append(pose_msg(*pose[-3:], frame, t))
    return msg


def car_states(msg):
    """CarStates of an assembly_line_nav/Cars message (each at the message's stamp)."""
    t = msg.header.stamp.to_sec()
    return [CarState(int(c.id), t, (c.pose.position.x, c.pose.position.y,
                                    yaw_of(c.pose.orientation)),
                     (c.velocity.x, c.velocity.y, c.velocity.z)) for c in msg.cars]


class PathFollowerNode:
    def __init__(self, config):
        self.config = config
        self.frame_id = config.frame_id
        self.car_follower = None
        self.robot_xy = (0.0, 0.0)
        self.lock = threading.Lock()
        self.session = FollowingSession(config.follower, config.start_time)
        self.driven = DrivenPath(config.actual_path_period, config.actual_path_max_poses)

        self.pub_cmd = rospy.Publisher('base/twist_controller/command', Twist, queue_size=1)
        # a queue, not the newest only: the experiment recorder logs every one
        self.pub_cmd_stamped = rospy.Publisher('base/twist_controller/command_stamped',
                                               TwistStamped, queue_size=10, tcp_nodelay=True)
        self.pub_path = rospy.Publisher('~path', PathMsg, queue_size=1, latch=True)
        self.pub_actual = rospy.Publisher('~actual_path', PathMsg, queue_size=1)
        self.updater = diagnostic_updater_for('path_follower', config.diagnostic_period_s)
        self.updater.add('tracking', self.diagnose)
        if config.path is not None:
            self.set_path(config.path, None)
        if config.path_topic:
            rospy.Subscriber(config.path_topic, PathMsg, self.on_path, queue_size=1)
        if config.car_goal is not None:
            self.set_car_goal(config.car_goal)
        if config.car_goal is not None or config.car_goal_topic:
            rospy.Subscriber(config.cars_topic, Cars, self.on_cars, queue_size=1)
        if config.car_goal_topic:
            rospy.Subscriber(config.car_goal_topic, CarGoalMsg, self.on_car_goal, queue_size=1)
        rospy.Subscriber(config.pose_topic, POSE_MESSAGES[config.pose_type], self.on_pose,
                         queue_size=1)

    def set_car_goal(self, goal):
        with self.lock:
            c = self.config
            self.car_follower = CarGoalFollower(goal, c.follower, c.start_time, c.car_timeout_s,
                                                c.car_k_integral, c.car_integral_zone_m,
                                                c.car_integral_max_mps, c.car_lead_s,
                                                c.car_accel_window_s, c.car_max_accel)
        rospy.loginfo(f'path_follower: car goal {goal}')

    def on_car_goal(self, msg):
        try:
            goal = CarGoal(msg.car.strip(), msg.x, msg.y, msg.yaw)
        except PathError as exc:
            rospy.logerr(f'car goal refused: {exc}')
            return
        self.set_car_goal(goal)

    def on_cars(self, msg):
        if msg.header.frame_id and msg.header.frame_id != self.frame_id:
            rospy.logerr_throttle(5.0, f'cars in frame {msg.header.frame_id!r} refused: '
                                  f'expected {self.frame_id!r}')
            return
        cars = car_states(msg)
        with self.lock:
            if self.car_follower is not None:
                self.car_follower.set_cars(cars, self.robot_xy)

    def set_path(self, path, start_time):
        with self.lock:
            self.session.set_path(path, start_time)
        self.pub_path.publish(path_msg(path.waypoints, self.frame_id, rospy.Time.now()))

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
        position = msg.pose.pose.position
        pose = (position.x, position.y, yaw_of(msg.pose.pose.orientation))
        t = msg.header.stamp.to_sec()
        with self.lock:
            self.robot_xy = pose[:2]
            try:
                twist = self.twist_at(t, pose)
            except PathError as exc:
                rospy.logwarn_throttle(5.0, f'pose refused: {exc}')
                return
            kept = twist is not None and self.driven.add(t, pose)
            driven = list(self.driven.poses) if kept else None
        if twist is None:
            return
        cmd = Twist()
        cmd.linear.x, cmd.linear.y, cmd.angular.z = twist
        stamped = TwistStamped(twist=cmd)
        stamped.header.stamp = msg.header.stamp
        stamped.header.frame_id = 'base_footprint'
        # the stamped one first: line_sim (~wait_for_messages) waits for the plain one
        self.pub_cmd_stamped.publish(stamped)
        self.pub_cmd.publish(cmd)
        if driven is not None and self.pub_actual.get_num_connections() > 0:
            self.pub_actual.publish(path_msg(driven, self.frame_id, msg.header.stamp))
        self.updater.update()

    def twist_at(self, t, pose):
        """The body twist for the pose at t (under self.lock): the car goal's when one is set
        (zero while it has none: before its car is tracked and its start, the car lost), else
        the path's (None without a path)."""
        if self.car_follower is not None:
            twist = self.car_follower.update(t, pose)
            return STAND_STILL if twist is None else twist
        out = self.session.update(t, pose)
        return None if out is None else out.twist

    def diagnose(self, stat):
        with self.lock:
            last, path, refused = self.session.last, self.session.path, self.session.refused
            car = self.car_follower
            if car is not None:
                last, path = car.last, car.path
                stat.add('car goal', str(car.goal))
                stat.add('car id', str(car.car_id))
        if last is None:
            stat.summary(DiagnosticStatus.WARN, 'no pose yet')
        else:
            stat.summary(DiagnosticStatus.OK, 'goal reached' if last.goal_reached
                         else 'following')
            stat.add('cross-track error (m)', f'{last.cross_track_error:.4f}')
            stat.add('progress (m)', f'{last.progress:.3f}')
            stat.add('path length (m)', f'{path.length:.3f}')
        stat.add('refused poses', str(refused))
        return stat


@node_main
def main():
    rospy.init_node('path_follower')
    try:
        params = ParamReader.from_ros()
        priority = read_realtime_priority(params)
        config = read_config(params)
        set_realtime_priority(priority)
        PathFollowerNode(config)
    except ConfigError as exc:
        exit_on_config_error(exc)
    rospy.spin()
