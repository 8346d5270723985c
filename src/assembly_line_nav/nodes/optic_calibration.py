"""optic_calibration: records a short drive on static floor, then fits each PX4Flow's scale and
board yaw (sensing/optic_calibration.py) and writes the calibration file the px4flow_node loads
(``~calibration_file`` of launch/px4flow.launch). Issue 11 item 5.

Drive the robot on static floor (not on a moving line) forward, sideways and turning on the
spot while the node records (``launch/optic_calibration.launch`` starts it; in simulation
``make experiment SCENARIO=optic_calibration`` drives the path). After ``~record_s`` of ROS time
from the first reference message it fits, writes ``~output_file`` and exits 0; a drive that
cannot calibrate a sensor (not both axes, no turns, too few samples, a poor fit) writes nothing,
logs one line per refused sensor saying what to do and exits 1. A bad parameter exits 2.

:ROS Parameters (defaults in config/optic_calibration_tool.yaml):
  ``~sensors`` (list of str, the four optic frames): the sensors, each publishing
  ``<sensor>/twist``.
  ``~reference_topic`` (str, ``/scan_matcher/velocity``): the robot's velocity;
  ``~reference_type`` (str, ``twist``: geometry_msgs/TwistWithCovarianceStamped in
  ``~base_frame``, the scan matcher's; ``odometry``: nav_msgs/Odometry, twist in its child
  frame, e.g. ``/ground_truth/odom`` in simulation).
  ``~base_frame`` (str, ``base_footprint``): the frame of the reference twist; the optic frames
  are taken in it from ``robot_description`` (or tf when it lacks them).
  ``~record_s`` (float, 40.0): how long to record, s of ROS time.
  ``~output_file`` (str, required): where to write the calibration (YAML).
  ``~use_sensor_clock`` (bool, true): re-stamp the twists from the sensor's clock (the
  ``time_usec`` of ``<sensor>/opt_flow``, published with the same stamp).
  ``~applied_calibration_file`` (str, ''): the calibration the px4flow_node applied while
  recording (their ``~calibration_file``; '' = none): the result is composed with it.
  ``~fit/{min_lag_s -0.2, max_lag_s 0.3, lag_step_s 0.005, lag_window_s 0.0, outlier_k 4.0,
  outlier_rounds 4, max_outlier_fraction 0.2, min_samples 100, min_axis_rms_mps 0.05,
  min_yaw_rate_rms_radps 0.1, max_residual_ratio 0.5, min_scale 0.5, max_scale 2.0}``: the
  fit's knobs
  (sensing.optic_calibration.CalibrationSettings).
  ``~diagnostic_period_s`` (float, 1.0).
:ROS Subscribers:
  ``<sensor>/twist`` (geometry_msgs/TwistWithCovarianceStamped), ``<sensor>/opt_flow``
  (assembly_line_nav/OpticalFlowRaw, with ``~use_sensor_clock``), ``~reference_topic``.
:ROS Publishers:
  ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): recording progress, then the result.

Threads: the callbacks append to per-topic lists under ``self.lock``; the main thread waits,
then copies them and fits.
"""
import datetime
import os
import sys
import threading
import time

import numpy as np
import rospy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistWithCovarianceStamped
from nav_msgs.msg import Odometry

from assembly_line_nav.msg import OpticalFlowRaw
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.robot_description import lookup_frames
from assembly_line_nav.sensing import optic_calibration as oc
from assembly_line_nav.sensing.estimator_params import read_geometry, read_sensors

#: exit status of a drive that could not calibrate (a bad configuration is 2)
REFUSED_EXIT_STATUS = 1

_FIT_FIELDS = (('min_lag_s', float), ('max_lag_s', float), ('lag_step_s', float),
               ('lag_window_s', float),
               ('outlier_k', float), ('outlier_rounds', int), ('max_outlier_fraction', float),
               ('min_samples', int), ('min_axis_rms_mps', float),
               ('min_yaw_rate_rms_radps', float), ('max_residual_ratio', float),
               ('min_scale', float), ('max_scale', float))


def read_fit_settings(params):
    """``~fit/...`` as CalibrationSettings; ConfigError naming the parameter."""
    defaults = oc.CalibrationSettings()
    values = {name: params.get(f'fit/{name}', getattr(defaults, name), kind)
              for name, kind in _FIT_FIELDS}
    try:
        return oc.CalibrationSettings(**values)
    except ValueError as exc:
        raise ConfigError(f'~fit/{str(exc).split()[0]}: {exc}') from None


def read_config(params, robot_description, lookup=None):
    """The node's configuration as a dict; ConfigError on any bad or unknown parameter."""
    positive = {'low': 0.0, 'low_inclusive': False}
    cfg = {
        'sensors': read_sensors(params),
        'reference_topic': params.get('reference_topic', '/scan_matcher/velocity', str),
        'reference_type': params.get('reference_type', 'twist', str,
                                     choices=('twist', 'odometry')),
        'base_frame': params.get('base_frame', 'base_footprint', str),
        'record_s': params.get('record_s', 40.0, float, unit='s', **positive),
        'output_file': params.get('output_file', None, str),
        'use_sensor_clock': params.get('use_sensor_clock', True, bool),
        'applied_file': params.get('applied_calibration_file', '', str, allow_empty=True),
        'fit': read_fit_settings(params),
        'diagnostic_period_s': params.get('diagnostic_period_s', 1.0, float, unit='s',
                                          **positive),
    }
    if cfg['output_file'] is None:
        raise ConfigError('~output_file is required (a string: where to write the calibration)')
    directory = os.path.dirname(os.path.abspath(cfg['output_file']))
    if not os.path.isdir(directory):
        raise ConfigError(f'~output_file: the directory {directory} does not exist')
    try:
        cfg['applied'] = {name: oc.sensor_calibration(cfg['applied_file'], name)
                          for name in cfg['sensors']}
    except oc.CalibrationFileError as exc:
        raise ConfigError(f'~applied_calibration_file: {exc}') from None
    params.check_unknown()
    geometry = read_geometry(robot_description, cfg['base_frame'], cfg['sensors'], lookup)
    cfg['frames'] = {name: (geometry.frame(name).xyz[:2], geometry.frame(name).rotation)
                     for name in cfg['sensors']}
    return cfg


class OpticCalibrationNode:
    def __init__(self, cfg):
        self.cfg = cfg
        self.lock = threading.Lock()
        self.reference = []                      # (t, vx, vy, wz)
        self.twists = {name: [] for name in cfg['sensors']}
        self.raw = {name: [] for name in cfg['sensors']}      # (stamp, sensor time s)
        self.started = None                      # ROS time of the first reference message
        self.diag_pub = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=10)
        kind = Odometry if cfg['reference_type'] == 'odometry' else TwistWithCovarianceStamped
        self.subs = [rospy.Subscriber(cfg['reference_topic'], kind, self._on_reference,
                                      queue_size=50)]
        for name in cfg['sensors']:
            self.subs.append(rospy.Subscriber(f'{name}/twist', TwistWithCovarianceStamped,
                                              self._on_twist, callback_args=name,
                                              queue_size=50))
            if cfg['use_sensor_clock']:
                self.subs.append(rospy.Subscriber(f'{name}/opt_flow', OpticalFlowRaw,
                                                  self._on_raw, callback_args=name,
                                                  queue_size=50))

    def _on_reference(self, msg):
        twist = msg.twist.twist
        with self.lock:
            t = msg.header.stamp.to_sec()
            if self.reference and t <= self.reference[-1][0]:
                return                           # a repeated or older stamp: skip it
            if self.started is None:
                self.started = t
            self.reference.append((t, twist.linear.x, twist.linear.y, twist.angular.z))

    def _on_twist(self, msg, name):
        with self.lock:
            self.twists[name].append((msg.header.stamp.to_sec(), msg.twist.twist.linear.x,
                                      msg.twist.twist.linear.y))

    def _on_raw(self, msg, name):
        with self.lock:
            self.raw[name].append((msg.header.stamp.to_sec(), msg.time_usec * 1e-6))

    def elapsed(self):
        with self.lock:
            if self.started is None:
                return 0.0
            return max(0.0, rospy.Time.now().to_sec() - self.started)

    def snapshot(self):
        with self.lock:
            ref = np.array(self.reference, dtype=float).reshape(-1, 4)
            meas = {n: np.array(v, dtype=float).reshape(-1, 3) for n, v in self.twists.items()}
            raw = {n: np.array(v, dtype=float).reshape(-1, 2) for n, v in self.raw.items()}
        measurements = {n: (a[:, 0], a[:, 1:3]) for n, a in meas.items()}
        clocks = {n: (a[:, 0], a[:, 1]) for n, a in raw.items()} \
            if self.cfg['use_sensor_clock'] else None
        return ref, measurements, clocks

    def publish_status(self, level, message, values=()):
        status = DiagnosticStatus(level=level, name='optic_calibration', message=message,
                                  hardware_id='optic-flow sensors')
        status.values = [KeyValue(str(k), str(v)) for k, v in values]
        array = DiagnosticArray(status=[status])
        array.header.stamp = rospy.Time.now()
        self.diag_pub.publish(array)

    def record(self):
        """Wait until ``~record_s`` has been recorded (or shutdown); progress on diagnostics."""
        period = self.cfg['diagnostic_period_s']
        next_report = 0.0
        while not rospy.is_shutdown() and self.elapsed() < self.cfg['record_s']:
            now = time.monotonic()
            if now >= next_report:
                next_report = now + period
                with self.lock:
                    counts = [(n, len(v)) for n, v in self.twists.items()]
                    counts.append(('reference', len(self.reference)))
                self.publish_status(DiagnosticStatus.OK, f'recording: {self.elapsed():.1f} of '
                                    f'{self.cfg["record_s"]:g} s', counts)
            time.sleep(0.05)

    def fit_and_write(self):
        """Fit and write the file; (exit status, one line)."""
        ref, measurements, clocks = self.snapshot()
        cfg = self.cfg
        try:
            fits = oc.calibrate(measurements, ref[:, 0], ref[:, 1:4], cfg['frames'], cfg['fit'],
                                cfg['applied'], clocks)
        except oc.CalibrationRefusedError as exc:
            self.publish_status(DiagnosticStatus.ERROR, f'refused: {exc}')
            return REFUSED_EXIT_STATUS, f'calibration refused, nothing written: {exc}'
        header = (f'Optic-flow calibration (px4flow_node ~calibration_file), written by the '
                  f'optic_calibration node on {datetime.datetime.now().isoformat(" ", "seconds")}'
                  f'\nfrom {cfg["record_s"]:g} s of {cfg["reference_topic"]}; scale = effective '
                  'focal length / focal_length_px, yaw_deg = the board\'s yaw about optic z'
                  + (f'\n(composed with {cfg["applied_file"]})' if cfg['applied_file'] else ''))
        with open(cfg['output_file'], 'w', encoding='utf-8') as f:
            f.write(oc.calibration_yaml(fits, header))
        summary = ', '.join(f'{n} scale {fit.calibration.scale:.4f} yaw '
                            f'{fit.calibration.yaw_deg:.2f} deg (lag {fit.lag_s * 1e3:.0f} ms, '
                            f'{fit.inliers}/{fit.samples})' for n, fit in fits.items())
        self.publish_status(DiagnosticStatus.OK, f'written {cfg["output_file"]}')
        return 0, f'wrote {cfg["output_file"]}: {summary}'


@node_main
def main():
    rospy.init_node('optic_calibration')
    try:
        cfg = read_config(ParamReader.from_ros(), rospy.get_param('robot_description', None),
                          lookup_frames)
    except ConfigError as exc:
        exit_on_config_error(exc)
    node = OpticCalibrationNode(cfg)
    rospy.loginfo('optic_calibration: recording %g s of %s and %s; drive forward, sideways and '
                  'turning on static floor', cfg['record_s'], cfg['reference_topic'],
                  ', '.join(f'{n}/twist' for n in cfg['sensors']))
    node.record()
    if rospy.is_shutdown():
        return
    status, line = node.fit_and_write()
    (rospy.loginfo if status == 0 else rospy.logerr)('optic_calibration: %s', line)
    time.sleep(0.2)                               # let the last diagnostics go out
    rospy.signal_shutdown('calibration done')
    sys.exit(status)
