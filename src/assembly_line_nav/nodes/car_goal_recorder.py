"""car_goal_recorder: logs the car goal experiment's cars (truth and track) and the robot.

Runs beside experiment_recorder (included by experiments/car_goal_sim.launch) and writes, when
the run ends, ``<experiment_recorder output>_car_goal.npz`` with: ``truth_cars`` rows
[t, k, x, y, yaw] (line_sim's ground truth, car k in the order of its ``~cars``),
``tracked`` rows [t, id, x, y, yaw, vx, vy, wz, length, width, var_x, var_y, var_yaw] (the
tracker's /cars) and ``robot`` rows [t, x, y, yaw] (/ground_truth/odom).

:ROS Parameters:
    ``/experiment_recorder/output`` (str, required): the main log's path.
    No private parameters: any ``~`` parameter stops the node (exit status 2).
    Each stream keeps at most MAX_ROWS rows (beyond that, rows are counted and dropped).
:ROS Subscribers:
    ``/ground_truth/cars`` (geometry_msgs/PoseArray), ``/cars`` (assembly_line_nav/Cars),
    ``/ground_truth/odom`` (nav_msgs/Odometry).
"""
import threading

import numpy as np
import rospy
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import Odometry

from assembly_line_nav.msg import Cars
from assembly_line_nav.nodes.localization_recorder import log_beside_main, save_npz
from assembly_line_nav.ros.conversions import yaw_of
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error

#: Rows kept per stream (cars x 50 Hz x 20 min).
MAX_ROWS = 400000


def read_config(private, global_output):
    """The car goal log's path from the main log's path; ConfigError."""
    return log_beside_main(private, global_output, '_car_goal.npz')


class CarGoalRecorder:
    def __init__(self, output):
        self.output = output
        self.lock = threading.Lock()
        self.rows = {k: [] for k in ('truth_cars', 'tracked', 'robot')}
        self.saved = False
        self.dropped = 0
        rospy.Subscriber('/ground_truth/cars', PoseArray, self.on_truth, queue_size=200)
        rospy.Subscriber('/cars', Cars, self.on_cars, queue_size=200)
        rospy.Subscriber('/ground_truth/odom', Odometry, self.on_odom, queue_size=200)

    def append(self, key, row):
        if len(self.rows[key]) >= MAX_ROWS:
            self.dropped += 1
            return
        self.rows[key].append(row)

    def on_truth(self, msg):
        t = msg.header.stamp.to_sec()
        with self.lock:
            for k, p in enumerate(msg.poses):
                self.append('truth_cars', (t, k, p.position.x, p.position.y,
                                           yaw_of(p.orientation)))

    def on_cars(self, msg):
        t = msg.header.stamp.to_sec()
        with self.lock:
            for c in msg.cars:
                cov = c.pose_covariance
                self.append('tracked', (t, c.id, c.pose.position.x, c.pose.position.y,
                                        yaw_of(c.pose.orientation), c.velocity.x, c.velocity.y,
                                        c.velocity.z, c.size.x, c.size.y, cov[0], cov[4],
                                        cov[8]))

    def on_odom(self, msg):
        p = msg.pose.pose
        with self.lock:
            self.append('robot', (msg.header.stamp.to_sec(), p.position.x, p.position.y,
                                  yaw_of(p.orientation)))

    def save(self):
        with self.lock:
            if self.saved:
                return
            self.saved = True
            arrays = {k: np.array(v, dtype=float).reshape(len(v), -1 if v else 0)
                      for k, v in self.rows.items()}
            dropped = self.dropped
        if dropped:
            rospy.logwarn(f'car_goal_recorder: {dropped} rows beyond {MAX_ROWS} were dropped')
        save_npz(self.output, **arrays)


@node_main
def main():
    rospy.init_node('car_goal_recorder')
    try:
        output = read_config(ParamReader.from_ros(),
                             rospy.get_param('/experiment_recorder/output', ''))
    except ConfigError as exc:
        exit_on_config_error(exc)
    recorder = CarGoalRecorder(output)
    rospy.on_shutdown(recorder.save)
    rospy.spin()
