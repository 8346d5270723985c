"""localization_recorder: logs the localization outputs of one experiment run.

Runs beside experiment_recorder (included by experiments/localization_sim.launch) and writes,
when the run ends, ``<experiment_recorder output>_localization.npz`` with: the scan matcher's
pose (with x, y, yaw variances and the degeneracy flag) and velocity, the fused
/localization/odom, the rectified /odom and nominal /odom_nominal, and the ground truth (so
that the evaluation can pair the two logs).

:ROS Parameters:
    ``/experiment_recorder/output`` (str, required): the main log's path.
:ROS Subscribers:
    ``/scan_matcher/pose``, ``/scan_matcher/velocity``, ``/scan_matcher/degenerate``,
    ``/localization/odom``, ``/odom``, ``/odom_nominal``, ``/ground_truth/odom``.
"""
import math
import os
import sys
import threading

import numpy as np
import rospy
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool

from assembly_line_nav.ros.node import node_main


def yaw_of(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


class LocalizationRecorder:
    def __init__(self, output):
        self.output = output
        self.lock = threading.Lock()
        self.rows = {k: [] for k in ('scan_pose', 'scan_velocity', 'fused', 'odom',
                                     'odom_nominal', 'truth')}
        self.degenerate = False
        self.saved = False
        q = 200
        rospy.Subscriber('/scan_matcher/pose', PoseWithCovarianceStamped, self.on_pose,
                         queue_size=q)
        rospy.Subscriber('/scan_matcher/velocity', TwistWithCovarianceStamped, self.on_vel,
                         queue_size=q)
        rospy.Subscriber('/scan_matcher/degenerate', Bool, self.on_degenerate, queue_size=q)
        for topic, key in (('/localization/odom', 'fused'), ('/odom', 'odom'),
                           ('/odom_nominal', 'odom_nominal'), ('/ground_truth/odom', 'truth')):
            rospy.Subscriber(topic, Odometry, self.on_odom, callback_args=key, queue_size=q)

    def on_degenerate(self, msg):
        self.degenerate = msg.data

    def on_pose(self, msg):
        p, c = msg.pose.pose, msg.pose.covariance
        with self.lock:
            self.rows['scan_pose'].append((msg.header.stamp.to_sec(), p.position.x,
                                           p.position.y, yaw_of(p.orientation), c[0], c[7],
                                           c[35], float(self.degenerate)))

    def on_vel(self, msg):
        t = msg.twist.twist
        with self.lock:
            self.rows['scan_velocity'].append((msg.header.stamp.to_sec(), t.linear.x,
                                               t.linear.y, t.angular.z))

    def on_odom(self, msg, key):
        p, t = msg.pose.pose, msg.twist.twist
        with self.lock:
            self.rows[key].append((msg.header.stamp.to_sec(), p.position.x, p.position.y,
                                   yaw_of(p.orientation), t.linear.x, t.linear.y, t.angular.z))

    def save(self):
        with self.lock:
            if self.saved:
                return
            self.saved = True
            arrays = {k: np.array(v, dtype=float).reshape(len(v), -1) for k, v in
                      self.rows.items()}
        tmp = self.output + '.tmp.npz'
        np.savez(tmp, **arrays)
        os.replace(tmp, self.output)


@node_main
def main():
    rospy.init_node('localization_recorder')
    main_output = rospy.get_param('/experiment_recorder/output', '')
    if not main_output:
        rospy.logfatal('localization_recorder: /experiment_recorder/output is not set')
        sys.exit(1)
    base = main_output[:-4] if main_output.endswith('.npz') else main_output
    recorder = LocalizationRecorder(base + '_localization.npz')
    rospy.on_shutdown(recorder.save)
    rospy.spin()
