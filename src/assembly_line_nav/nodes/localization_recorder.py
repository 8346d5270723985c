"""localization_recorder: logs the localization outputs of one experiment run.

Runs beside experiment_recorder (included by experiments/localization_sim.launch) and writes,
when the run ends, ``<experiment_recorder output>_localization.npz`` with: the scan matcher's
pose (with x, y, yaw variances and the degeneracy flag) and velocity, the fused
/localization/odom, the rectified /odom and nominal /odom_nominal, and the ground truth (so
that the evaluation can pair the two logs).

:ROS Parameters:
    ``/experiment_recorder/output`` (str, required): the main log's path.
    No private parameters: any ``~`` parameter stops the node (exit status 2).
    Each stream keeps at most MAX_ROWS rows (beyond that, rows are counted and dropped).
:ROS Subscribers:
    ``/scan_matcher/pose``, ``/scan_matcher/velocity``, ``/scan_matcher/degenerate``,
    ``/localization/odom``, ``/odom``, ``/odom_nominal``, ``/ground_truth/odom``.
"""
import os
import threading

import numpy as np
import rospy
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import Bool

from assembly_line_nav.ros.conversions import yaw_of
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error

#: Rows kept per stream: 20 min at 200 Hz, far beyond an experiment run.
MAX_ROWS = 240000


def log_beside_main(private, global_output, suffix):
    """The path of a side log, ``<main log without .npz><suffix>``, from the main log's path
    (``/experiment_recorder/output``); ``private`` is a ParamReader of ``~`` (the side
    recorders have no parameters). ConfigError. Shared by the experiments' side recorders."""
    private.check_unknown()
    if not isinstance(global_output, str) or not global_output:
        raise ConfigError('/experiment_recorder/output must be the main log path, got '
                          f'{global_output!r}')
    base = global_output[:-4] if global_output.endswith('.npz') else global_output
    return base + suffix


def save_npz(path, **arrays):
    """Write the arrays to ``path`` atomically (a reader never sees half a file)."""
    tmp = path + '.tmp.npz'
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def read_config(private, global_output):
    """The localization log's path from the main log's path; ConfigError."""
    return log_beside_main(private, global_output, '_localization.npz')


class LocalizationRecorder:
    def __init__(self, output):
        self.output = output
        self.lock = threading.Lock()
        self.rows = {k: [] for k in ('scan_pose', 'scan_velocity', 'fused', 'odom',
                                     'odom_nominal', 'truth')}
        self.degenerate = False
        self.saved = False
        self.dropped = 0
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

    def append(self, key, row):
        """Keep ``row`` in stream ``key`` (caller holds the lock), unless the stream is full."""
        if len(self.rows[key]) >= MAX_ROWS:
            self.dropped += 1
            return
        self.rows[key].append(row)

    def on_pose(self, msg):
        p, c = msg.pose.pose, msg.pose.covariance
        with self.lock:
            self.append('scan_pose', (msg.header.stamp.to_sec(), p.position.x,
                                           p.position.y, yaw_of(p.orientation), c[0], c[7],
                                           c[35], float(self.degenerate)))

    def on_vel(self, msg):
        t = msg.twist.twist
        with self.lock:
            self.append('scan_velocity', (msg.header.stamp.to_sec(), t.linear.x,
                                               t.linear.y, t.angular.z))

    def on_odom(self, msg, key):
        p, t = msg.pose.pose, msg.twist.twist
        with self.lock:
            self.append(key, (msg.header.stamp.to_sec(), p.position.x, p.position.y,
                                   yaw_of(p.orientation), t.linear.x, t.linear.y, t.angular.z))

    def save(self):
        with self.lock:
            if self.saved:
                return
            self.saved = True
            # (rows, columns); a stream that recorded nothing is an empty (0, 0) array
            arrays = {k: np.array(v, dtype=float).reshape(len(v), -1 if v else 0)
                      for k, v in self.rows.items()}
            dropped = self.dropped
        if dropped:
            rospy.logwarn(f'localization_recorder: {dropped} rows beyond {MAX_ROWS} per stream '
                          'were dropped')
        save_npz(self.output, **arrays)


@node_main
def main():
    rospy.init_node('localization_recorder')
    try:
        output = read_config(ParamReader.from_ros(),
                             rospy.get_param('/experiment_recorder/output', ''))
    except ConfigError as exc:
        exit_on_config_error(exc)
    recorder = LocalizationRecorder(output)
    rospy.on_shutdown(recorder.save)
    rospy.spin()
