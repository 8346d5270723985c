"""experiment_recorder: logs the ground truth of one experiment run and ends the launch.

Launched with ``required="true"``: when sim time reaches ``~duration`` it writes the log and
exits, and roslaunch then shuts the whole run down. If sim time stops advancing for
``~wall_timeout`` seconds of wall time it writes what it has, marked incomplete, and exits too.

The log does not depend on how the recorder's threads were scheduled: each ground-truth stream
(and the command) keeps one row per stamp (line_sim repeats t0 until every node is up, for as
long as that takes), the run ends when all four ground-truth streams have reached ``~duration``
(each arrives on a thread of its own, so one may lag the others) and every array is cut at
``~duration``. The command's time is the stamp of the pose the path follower computed it from;
the command log ends one cycle before the duration (the last one is computed from the last
pose, and may or may not be in when the run ends).

:ROS Parameters:
    ``~duration`` (s sim, required): length of the run.
    ``~output`` (str, required): path of the .npz log.
    ``~wall_timeout`` (s wall, 30): give up when sim time stalls this long.
    ``~estimated_surface_topic`` (str, ``/base/surface_velocity``): the estimator's per-wheel
    output (logged as ``est_surface``; nothing publishes it under ideal sensing).
    ``~line_estimate_topic`` (str, ``/surface_velocity_estimator/line_velocity``) and
    ``~line_raw_topic`` (str, ``/surface_velocity_estimator/line_velocity_raw``): the filtered
    belt velocity and the fused unfiltered measurement (``line_estimate``, ``line_raw``).
    ``~encoder_topic`` (str, ``/ground_truth_encoder/surface_speed``): the treadmill encoder's
    belt speed (``encoder``).
    ``~optic_sensors`` (list of str, default []): optic-flow sensors whose ``/<name>/twist`` and
    ``/<name>/opt_flow`` are logged (``optic``, ``optic_raw``); empty: none (they are 100 Hz
    each, so only the scenarios that plot them ask for them).

:ROS Subscribers:
    ``/ground_truth/odom`` (nav_msgs/Odometry), ``/ground_truth/line_velocity``
    (geometry_msgs/TwistStamped), ``/ground_truth/wheel_effort`` (sensor_msgs/JointState),
    ``/ground_truth/surface_velocity`` (assembly_line_nav/SurfaceVelocityArray),
    ``/base/twist_controller/command_stamped`` (geometry_msgs/TwistStamped), ``/diagnostics``;
    ``~estimated_surface_topic`` (SurfaceVelocityArray), ``~line_estimate_topic`` and
    ``~line_raw_topic`` (geometry_msgs/TwistWithCovarianceStamped), ``~encoder_topic``
    (geometry_msgs/TwistStamped), ``/<sensor>/twist`` (TwistWithCovarianceStamped) and
    ``/<sensor>/opt_flow`` (assembly_line_nav/OpticalFlowRaw) for each of ``~optic_sensors``.

:ROS Publishers:
    none.
"""
import json
import math
import os
import threading
import time

import numpy as np
import rospy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from assembly_line_nav.msg import OpticalFlowRaw, SurfaceVelocityArray
from assembly_line_nav.ros.conversions import yaw_of
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import REQUIRED, ConfigError, ParamReader, exit_on_config_error

#: Columns of the sensing arrays (the original five keep their layout, see run_log.py).
SENSING_COLUMNS = {
    'est_surface': 21,   # t, on_line x4, line_moving x4, stale x4, (vx, vy) x4
    'line_estimate': 4,  # t, vx, vy (map), variance along the line (trace of the xy block)
    'line_raw': 4,       # the same for the fused unfiltered measurement
    'optic': 6,          # t, sensor index, vx, vy (sensor frame), var_x, var_y
    'optic_raw': 4,      # t (host receive stamp), sensor index, device time (s), quality
    'encoder': 2,        # t, belt speed (m/s)
}


DEFAULT_TOPICS = {
    'estimated_surface': '/base/surface_velocity',
    'line_estimate': '/surface_velocity_estimator/line_velocity',
    'line_raw': '/surface_velocity_estimator/line_velocity_raw',
    'encoder': '/ground_truth_encoder/surface_speed',
}


#: the streams line_sim publishes every cycle; the run ends when all have reached the duration
GROUND_TRUTH = ('odom', 'line', 'effort', 'surface')


class Recorder:
    def __init__(self, duration, output, wall_timeout, topics=None, optic_sensors=()):
        self.duration = duration
        self.output = output
        self.wall_timeout = wall_timeout
        self.topics = dict(DEFAULT_TOPICS, **(topics or {}))
        self.optic_sensors = list(optic_sensors)
        self.lock = threading.Lock()
        self.odom, self.line, self.effort, self.surface, self.command = [], [], [], [], []
        self.sensing = {key: [] for key in SENSING_COLUMNS}
        self.effort_names = []
        self.diagnostics = {}
        self.saved = False
        self.last_progress_wall = time.monotonic()
        self.last_t = -1.0
        # newest stamp logged per ground-truth stream and of the command
        self.newest = dict.fromkeys((*GROUND_TRUTH, 'command'), -math.inf)
        q = 100
        rospy.Subscriber('/ground_truth/odom', Odometry, self.on_odom, queue_size=q)
        rospy.Subscriber('/ground_truth/line_velocity', TwistStamped, self.on_line, queue_size=q)
        rospy.Subscriber('/ground_truth/wheel_effort', JointState, self.on_effort, queue_size=q)
        rospy.Subscriber('/ground_truth/surface_velocity', SurfaceVelocityArray,
                         self.on_surface, queue_size=q)
        rospy.Subscriber('/base/twist_controller/command_stamped', TwistStamped,
                         self.on_command, queue_size=q)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=q)
        rospy.Subscriber(self.topics['estimated_surface'], SurfaceVelocityArray,
                         self.on_est_surface, queue_size=q)
        for key in ('line_estimate', 'line_raw'):
            rospy.Subscriber(self.topics[key], TwistWithCovarianceStamped, self.on_line_twist,
                             callback_args=key, queue_size=q)
        rospy.Subscriber(self.topics['encoder'], TwistStamped, self.on_encoder, queue_size=q)
        for index, name in enumerate(self.optic_sensors):
            rospy.Subscriber(f'/{name}/twist', TwistWithCovarianceStamped, self.on_optic,
                             callback_args=index, queue_size=q)
            rospy.Subscriber(f'/{name}/opt_flow', OpticalFlowRaw, self.on_optic_raw,
                             callback_args=index, queue_size=q)

    def _log(self, stream, rows, row):
        """Append row (its stamp first) unless saved or not newer than the stream's last row;
        call with self.lock held. True when appended."""
        if self.saved or not row[0] > self.newest[stream]:
            return False
        self.newest[stream] = row[0]
        rows.append(row)
        return True

    def _check_end(self):
        """Save once every ground-truth stream has reached the duration."""
        with self.lock:
            done = all(self.newest[k] >= self.duration for k in GROUND_TRUTH)
        if done:
            self.save(complete=True)

    def on_odom(self, msg):
        t = msg.header.stamp.to_sec()
        p, tw = msg.pose.pose, msg.twist.twist
        with self.lock:
            if t > self.last_t:
                self.last_t = t
                self.last_progress_wall = time.monotonic()
            self._log('odom', self.odom, (t, p.position.x, p.position.y, yaw_of(p.orientation),
                                          tw.linear.x, tw.linear.y, tw.angular.z))
        self._check_end()

    def on_line(self, msg):
        with self.lock:
            self._log('line', self.line, (msg.header.stamp.to_sec(), msg.twist.linear.x,
                                          msg.twist.linear.y))
        self._check_end()

    def on_effort(self, msg):
        with self.lock:
            if not self.effort_names:
                self.effort_names = list(msg.name)
            if list(msg.name) == self.effort_names:
                self._log('effort', self.effort, (msg.header.stamp.to_sec(), *msg.effort))
        self._check_end()

    def on_surface(self, msg):
        with self.lock:
            self._log('surface', self.surface, (
                msg.header.stamp.to_sec(), *[float(w.on_line) for w in msg.wheels],
                *[c for w in msg.wheels for c in (w.velocity.x, w.velocity.y)]))
        self._check_end()

    def on_command(self, msg):
        v, w = msg.twist.linear, msg.twist.angular
        with self.lock:
            self._log('command', self.command, (msg.header.stamp.to_sec(), v.x, v.y, w.z))

    def _append(self, key, row):
        with self.lock:
            if not self.saved:
                self.sensing[key].append(row)

    def on_est_surface(self, msg):
        w = msg.wheels
        if len(w) != 4:
            return
        self._append('est_surface', (msg.header.stamp.to_sec(), *[float(x.on_line) for x in w],
                                     *[float(x.line_moving) for x in w],
                                     *[float(x.stale) for x in w],
                                     *[c for x in w for c in (x.velocity.x, x.velocity.y)]))

    def on_line_twist(self, msg, key):
        v, c = msg.twist.twist.linear, msg.twist.covariance
        self._append(key, (msg.header.stamp.to_sec(), v.x, v.y, c[0] + c[7]))

    def on_encoder(self, msg):
        self._append('encoder', (msg.header.stamp.to_sec(), msg.twist.linear.x))

    def on_optic(self, msg, index):
        v, c = msg.twist.twist.linear, msg.twist.covariance
        self._append('optic', (msg.header.stamp.to_sec(), float(index), v.x, v.y, c[0], c[7]))

    def on_optic_raw(self, msg, index):
        self._append('optic_raw', (msg.header.stamp.to_sec(), float(index),
                                   msg.time_usec * 1e-6, float(msg.quality)))

    def on_diagnostics(self, msg):
        with self.lock:
            for status in msg.status:
                self.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

    def save(self, complete):
        with self.lock:
            if self.saved:
                return
            self.saved = True
            meta = {'complete': complete, 'duration': self.duration,
                    'last_sim_time': self.last_t, 'effort_names': self.effort_names,
                    'diagnostics': self.diagnostics, 'optic_sensors': self.optic_sensors,
                    'topics': self.topics}
            arrays = {
                'odom': np.array(self.odom, dtype=float).reshape(-1, 7),
                'line': np.array(self.line, dtype=float).reshape(-1, 3),
                'effort': np.array(self.effort, dtype=float).reshape(
                    -1, 1 + len(self.effort_names)),
                'surface': np.array(self.surface, dtype=float).reshape(-1, 13),
                'command': np.array(self.command, dtype=float).reshape(-1, 4),
            }
            for key, columns in SENSING_COLUMNS.items():
                arrays[key] = np.array(self.sensing[key], dtype=float).reshape(-1, columns)
            # every stream cut at the duration, however far its thread had got
            arrays = {k: a[a[:, 0] <= self.duration] for k, a in arrays.items()}
            arrays['command'] = arrays['command'][arrays['command'][:, 0] < self.duration]
        os.makedirs(os.path.dirname(os.path.abspath(self.output)), exist_ok=True)
        tmp = self.output + '.tmp.npz'
        np.savez(tmp, meta=json.dumps(meta), **arrays)
        os.replace(tmp, self.output)
        rospy.loginfo('experiment_recorder: %s run logged to %s (%d poses, sim time %.2f s)',
                      'complete' if complete else 'INCOMPLETE', self.output,
                      len(arrays['odom']), self.last_t)
        rospy.signal_shutdown('experiment finished')

    def watch(self):
        while not rospy.is_shutdown() and not self.saved:
            time.sleep(0.2)
            if time.monotonic() - self.last_progress_wall > self.wall_timeout:
                rospy.logerr('experiment_recorder: sim time stalled at %.2f s for %.0f s wall; '
                             'saving an incomplete log', self.last_t, self.wall_timeout)
                self.save(complete=False)


def read_config(params):
    """Recorder arguments from a ParamReader; raises ConfigError."""
    duration = params.get('duration', REQUIRED, float, low=0.0, low_inclusive=False, unit='s')
    output = params.get('output', REQUIRED, str)
    wall_timeout = params.get('wall_timeout', 30.0, float, low=0.0, low_inclusive=False,
                              unit='s')
    topics = {key: params.get(f'{key}_topic', default, str)
              for key, default in DEFAULT_TOPICS.items()}
    optic_sensors = params.get('optic_sensors', [], list)
    if not all(isinstance(n, str) and n and not n.startswith('/') for n in optic_sensors):
        raise ConfigError('~optic_sensors must be a list of sensor names without a leading '
                          f'slash (e.g. [optic_fl]), got {optic_sensors!r}')
    params.check_unknown()
    return dict(duration=duration, output=output, wall_timeout=wall_timeout, topics=topics,
                optic_sensors=optic_sensors)


@node_main
def main():
    rospy.init_node('experiment_recorder')
    try:
        recorder = Recorder(**read_config(ParamReader.from_ros()))
    except ConfigError as exc:
        exit_on_config_error(exc)
    rospy.on_shutdown(lambda: recorder.save(complete=False))
    recorder.watch()
