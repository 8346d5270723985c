"""surface_velocity_estimator: absolute surface velocity under each wheel from optic flow.

Wires :class:`~assembly_line_nav.sensing.surface_estimation.SurfaceVelocityEstimator` to ROS.
The robot's geometry has one source, ``robot_description`` (the URDF, parsed once at start-up by
common.robot_geometry at zero joint angles): the optic frames' mounting poses and the wheel
contact points, both in ``~base_frame``. The node does not look the mounts up through tf when
the URDF has them (they are fixed joints of the same URDF that robot_state_publisher publishes),
so it cannot disagree with it; a description without them (cob's raw3) gets them from tf once at
start-up (``launch/optic_frames.launch``, waited for up to 10 s). The line comes from
``~world_file``, the robot's absolute velocity and pose from ``~odom_topic``. Eq. 2b with the
rotation term turns each sensor's relative ground velocity into the absolute one; a steady-state
Kalman filter (the paper's 3 sigma = 1 cm/s process, 3 cm/s measurement noise) and a CUSUM
on/off detector estimate the belt; wheels whose contact point lies over the line get the belt
velocity, the others zero. A wheel on the line without a fresh trustworthy measurement over the
line is flagged ``stale`` (the controller then stops).

:ROS Parameters:
    ``~world_file`` (str, required): the hall's YAML (config/worlds/*.yaml), line in map.
    ``robot_description`` (str, required): URDF, for the optic mounts and the wheel contact
    points; every ``~sensors`` name must be a link of it below ``~base_frame``, or a frame on tf
    (``~base_frame`` -> name) when the description lacks it.
    ``~sensors`` (list of str, default [optic_fl, optic_bl, optic_br, optic_fr]): sensor frames;
    each is read from ``<name>/twist`` (and, when ``~quality_weight_zero_below`` or
    ``~quality_weight_full_at`` is set, ``<name>/opt_flow`` for its quality).
    ``~odom_topic`` (str, default ``/localization/odom``, the on-board fusion): nav_msgs/Odometry
    with the pose in map and the absolute twist in ``~base_frame``. Simulation sets
    ``/ground_truth/odom`` (launch/surface_sensing_sim.launch).
    ``~velocity_topic`` (str, default ``/scan_matcher/velocity``; empty: off): if set, the
    robot's absolute velocity for eq. 2b comes from this geometry_msgs/TwistWithCovarianceStamped
    in ``~base_frame`` and only the pose from ``~odom_topic``. It must be set whenever
    ``~odom_topic`` carries the rectified odometry's twist (``/localization/odom``): that twist
    is computed from this node's output, and eq. 2b on it cannot see its own error. Empty with
    ground truth (simulation).
    ``~scan_pose_topic`` (str, default ``/scan_matcher/pose``; empty: off): the scan matcher's
    per-scan pose (geometry_msgs/PoseWithCovarianceStamped in map); with the integrated flow of
    the sensors over the line it is the belt's displacement, on which a sequential test detects
    the line's starts and stops at the newest scan and the speed follows the ramp
    (sensing/line_motion_model.py). ``~motion_enabled`` (bool, true), ``~motion_pose_sigma_m``
    (float, 0.0012, m), ``~motion_threshold`` (float, 12, nats), ``~motion_on_speed_mps``
    (float, 0.20, m/s) and ``~motion_ramp_s`` (float, 1.0, s: the defaults until a cycle is
    learned), ``~motion_settle_s`` (float, 0.5, s), ``~motion_model_speed_sigma_mps`` (float,
    0.01, m/s), ``~motion_catch_up_s`` (float, 0.0, s; 0: off),
    ``~motion_pose_delay_s`` (float, 0.02, s), ``~motion_refit`` (bool, false): see
    config/surface_velocity_estimator.yaml.
    ``~velocity_timeout_s`` (float, default 0.4): a ``~velocity_topic`` sample is held for at
    most this long (the scan matcher's smoothed velocity is stamped about 0.16 s back), s.
    ``~base_frame`` (str, default ``base_footprint``): frame of the output and the twist.
    ``~publish_rate_hz`` (float, default 50): output rate, Hz (rospy.Timer on ROS time).
    ``~diagnostic_period`` (float, default 1.0): period of the /diagnostics report, s.
    ``~measurement_timeout_s`` (float, default 0.3): a wheel on the line is stale when the
    newest accepted over-line measurement and the start/stop watch's newest sample are older
    than this, s.
    ``~odom_timeout_s`` (float, default 0.2): an older robot pose makes every wheel stale, s.
    ``~process_sigma_mps`` (float, default 0.00333): process noise (1 sigma) per
    ``~process_period_s`` (float, default 0.01), m/s and s: the paper's 3 sigma = 1 cm/s.
    ``~measurement_sigma_mps`` (float, default 0.03): nominal measurement noise, m/s (sets the
    nominal gain; each measurement's own covariance is used in the update).
    ``~default_measurement_sigma_mps`` (float, default 0.03): used when a twist has no
    covariance (all zeros or negative), m/s.
    ``~min_measurement_sigma_mps`` (float, default 0.005): covariance floor, m/s.
    ``~quality_weight_zero_below`` (int 0..255, default 0) / ``~quality_weight_full_at`` (int
    0..255, default 0): a measurement weight from its ``opt_flow`` quality: 0 (rejected) below
    the first, rising from 0.1 to 1 up to the second (0 / 0: off; px4flow_node already gates on
    quality with its own ``~min_quality`` and inflates the covariance with it).
    ``~detect_speed_mps`` (float, default 0.05): smallest belt speed the on/off CUSUM detects.
    ``~detect_threshold`` (float, default 16): CUSUM threshold, nats.
    ``~bidirectional`` (bool, default true): also detect motion against the line's direction.
    ``~reset_on_change`` (bool, default true): restart the filter at a detected change.
    ``~gate_output_by_line_state`` (bool, default true): zero output while the line rests.
    ``~wheel_hysteresis_m`` (float, default 0.02): on-line band around the line's edge, m.
    ``~wheel_lead_s`` (float, default 0.12): the wheels' flags are those of their positions
    this far ahead along the robot's motion (a crossing wheel starts steering early), s.
    ``~sensor_margin_m`` (float, default 0.02): sensors this close to the edge are ignored, m.
    ``~cross_gate_sigma`` (float, default 5): reject a measurement whose velocity across the
    belt exceeds this many sigma.
    ``~max_plausible_speed_mps`` (float, default 1.0, > 0): refuse a measurement whose absolute
    surface speed (eq. 2b) exceeds this, m/s; 5 times the fastest line of the scenarios
    (0.20 m/s). The published velocity is a weighted mean of accepted measurements, so it never
    exceeds it either. Refusals are counted on ``/diagnostics`` (``rejected implausible`` per
    sensor and in total under ``line state``).
    ``~cross_line_sigma_mps`` (float, default 0.002): sigma across the belt in the output, m/s.
    ``~off_line_sigma_mps`` (float, default 0.001): sigma of the zero output off the line, m/s.
    ``~use_odom_covariance`` (bool, default true): add the odometry twist covariance.
    ``~line_edges_topic`` (str, default empty: the map's line from ``~world_file``): the belt's
    edges estimated online (assembly_line_nav/LineEdges, line_edge_estimator); each message
    replaces the line the wheels' and sensors' on-line tests use.
    ``~realtime_priority`` (int, 0..99, default 0): SCHED_FIFO priority of every thread of
    the node, 0 = the normal scheduler (ros/scheduling.py; launch/realtime.launch sets it).

:Threads: rospy runs each subscriber's callbacks, the timer and the diagnostics in threads of
    their own. One lock (``_lock``) guards the core and the node's counters; callbacks convert
    the message outside it and hold it only for the core call or the count; the diagnostics copy
    what they report under it (SensorStatus.snapshot) and format it outside. ``_quality`` is
    one int per sensor, replaced whole by its ``opt_flow`` callback and read by its ``twist``
    callback (a stale value is one frame old).

:ROS Subscribers:
    ``<sensor>/twist`` (geometry_msgs/TwistWithCovarianceStamped, frame ``<sensor>``): velocity
    of the ground relative to the sensor, in the sensor frame (px4flow_node).
    ``<sensor>/opt_flow`` (assembly_line_nav/OpticalFlowRaw): quality of the sensor's frames
    (only with the quality gate on).
    ``~odom_topic`` (nav_msgs/Odometry): robot pose in map, twist in ``~base_frame``.
    ``~velocity_topic`` (geometry_msgs/TwistWithCovarianceStamped, if set): robot twist.
    ``~scan_pose_topic`` (geometry_msgs/PoseWithCovarianceStamped, if set): scan poses.
    ``~line_edges_topic`` (assembly_line_nav/LineEdges, if set): the estimated belt edges.

:ROS Publishers:
    ``surface_velocity`` (assembly_line_nav/SurfaceVelocityArray, frame ``~base_frame``): per
    wheel (fl, bl, br, fr) absolute surface velocity, covariance, on_line, line_moving, stale;
    remapped to ``/base/surface_velocity`` by launch/surface_sensing.launch.
    ``~line_velocity`` (geometry_msgs/TwistWithCovarianceStamped, frame map): the filtered belt
    velocity (not zeroed at rest), for plots and bags.
    ``~line_velocity_raw`` (geometry_msgs/TwistWithCovarianceStamped, frame map): the fused,
    unfiltered measurement of each update that had one.
    ``/diagnostics``: per sensor rate, age, quality, sigma, counts; the line state; staleness.
"""
import math
import threading

import numpy as np
import rospy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry

from assembly_line_nav.common.se2 import planar_covariance_3x3
from assembly_line_nav.msg import (
    LineEdges,
    OpticalFlowRaw,
    SurfaceVelocityArray,
    WheelSurfaceVelocity,
)
from assembly_line_nav.ros.conversions import line_of_edges, yaw_of
from assembly_line_nav.ros.node import (
    diagnostic_updater_for,
    node_main,
    set_realtime_priority,
    wait_for_clock,
)
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.robot_description import lookup_frames
from assembly_line_nav.ros.scheduling import read_realtime_priority
from assembly_line_nav.sensing.estimator_params import read_config
from assembly_line_nav.sensing.surface_estimation import (
    IMPLAUSIBLE,
    REJECT_REASONS,
    SurfaceVelocityEstimator,
)


class SurfaceVelocityEstimatorNode:
    def __init__(self, cfg):
        self.cfg = cfg
        self.base_frame = cfg.base_frame
        self.world = cfg.world
        geometry = cfg.geometry
        self.wheel_names = geometry.wheel_names
        self._lock = threading.Lock()
        self.core = SurfaceVelocityEstimator(geometry.wheel_names, geometry.steer_axes_xy,
                                             self.world.line, cfg.estimator)
        self.sensors = cfg.sensors
        for name in self.sensors:
            frame = geometry.frame(name)
            self.core.set_sensor_pose(name, frame.rotation, frame.xyz)
        self._quality = dict.fromkeys(self.sensors)
        # the quality gate off (px4flow_node gates and weights already): opt_flow is not read,
        # which spares deserialising 100 messages a second per sensor
        est = cfg.estimator
        self.uses_quality = est.quality_weight_zero_below > 0 or est.quality_weight_full_at > 0
        self._wrong_frame = dict.fromkeys(self.sensors, 0)
        self._odom_rejected = 0
        self._line_updates = 0
        self._last_t = None
        self._last = None

        self.pub = rospy.Publisher('surface_velocity', SurfaceVelocityArray, queue_size=5)
        self.pub_line = rospy.Publisher('~line_velocity', TwistWithCovarianceStamped,
                                        queue_size=5)
        self.pub_raw = rospy.Publisher('~line_velocity_raw', TwistWithCovarianceStamped,
                                       queue_size=5)
        self.updater = diagnostic_updater_for('surface_velocity_estimator',
                                              cfg.diagnostic_period_s)
        self.updater.add('line state', self._diag_line)
        self.updater.add('line motion (scan poses)', self._diag_motion)
        for name in self.sensors:
            self.updater.add(f'sensor {name}', lambda stat, n=name: self._diag_sensor(stat, n))
        self.subs = [rospy.Subscriber(cfg.odom_topic, Odometry, self._on_odom,
                                      queue_size=20)] + self._robot_subscribers(cfg)
        if cfg.line_edges_topic:
            self.subs.append(rospy.Subscriber(cfg.line_edges_topic, LineEdges,
                                              self._on_line_edges, queue_size=1))
        for name in self.sensors:
            self.subs.append(rospy.Subscriber(f'{name}/twist', TwistWithCovarianceStamped,
                                              self._on_twist, callback_args=name,
                                              queue_size=20))
            if self.uses_quality:
                self.subs.append(rospy.Subscriber(f'{name}/opt_flow', OpticalFlowRaw,
                                                  self._on_opt_flow, callback_args=name,
                                                  queue_size=20))
        self.timer = rospy.Timer(rospy.Duration(1.0 / cfg.rate_hz), self._on_timer)
        rospy.on_shutdown(self._on_shutdown)
        rospy.loginfo(f'surface_velocity_estimator: {len(self.sensors)} sensors, line '
                      f'{self.world.line.length:g} x {self.world.line.width:g} m, pose from '
                      f'{cfg.odom_topic}, velocity from '
                      f'{cfg.velocity_topic or cfg.odom_topic}, output at '
                      f'{cfg.rate_hz:g} Hz')

    def _robot_subscribers(self, cfg):
        """The separate velocity and the scan poses, those that are set."""
        subs = []
        if cfg.velocity_topic:
            subs.append(rospy.Subscriber(cfg.velocity_topic, TwistWithCovarianceStamped,
                                         self._on_velocity, queue_size=20))
        if cfg.scan_pose_topic and cfg.estimator.motion.enabled:
            subs.append(rospy.Subscriber(cfg.scan_pose_topic, PoseWithCovarianceStamped,
                                         self._on_scan_pose, queue_size=20))
        return subs

    # ------------------------------------------------------------------------- inputs
    def _on_opt_flow(self, msg, name):
        self._quality[name] = int(msg.quality)

    def _on_twist(self, msg, name):
        frame = msg.header.frame_id.lstrip('/')
        if frame and frame != name:
            with self._lock:
                self._wrong_frame[name] += 1
            rospy.logwarn_throttle(5.0, f'surface_velocity_estimator: {name}/twist is in frame '
                                   f'{frame!r}, expected {name!r}: dropped')
            return
        c = msg.twist.covariance
        cov = np.array([[c[0], c[1]], [c[6], c[7]]])
        v = msg.twist.twist.linear
        quality = self._quality[name]
        with self._lock:
            self.core.add_measurement(name, msg.header.stamp.to_sec(), (v.x, v.y), cov, quality)

    def _on_scan_pose(self, msg):
        frame = msg.header.frame_id.lstrip('/')
        if frame and frame != self.world.frame_id:
            self._drop_robot_state(f'scan pose is in {frame!r}, expected '
                                   f'{self.world.frame_id!r}: dropped')
            return
        p = msg.pose.pose
        with self._lock:
            ok = self.core.add_scan_pose(msg.header.stamp.to_sec(),
                                         (p.position.x, p.position.y, yaw_of(p.orientation)))
        if not ok:
            self._drop_robot_state('non-finite scan pose dropped')

    def _on_line_edges(self, msg):
        try:
            line = line_of_edges(msg, self.world.line.width)
        except ValueError as exc:
            rospy.logwarn_throttle(5.0, f'surface_velocity_estimator: line edges ignored: {exc}')
            return
        with self._lock:
            self.core.set_line(line)
            self._line_updates += 1

    def _on_odom(self, msg):
        child = msg.child_frame_id.lstrip('/')
        if child and child != self.base_frame:
            self._drop_robot_state(f'odometry twist is in {child!r}, expected '
                                   f'{self.base_frame!r}: dropped')
            return
        p = msg.pose.pose
        tw = msg.twist.twist
        cov = self._planar_twist_cov(msg.twist)
        with self._lock:
            ok = self.core.add_robot_state(msg.header.stamp.to_sec(),
                                           (p.position.x, p.position.y, yaw_of(p.orientation)),
                                           (tw.linear.x, tw.linear.y, tw.angular.z), cov)
        if not ok:
            self._drop_robot_state('non-finite odometry dropped')

    def _drop_robot_state(self, why):
        with self._lock:
            self._odom_rejected += 1
        rospy.logwarn_throttle(5.0, f'surface_velocity_estimator: {why}')

    def _planar_twist_cov(self, twist_with_cov):
        """(3, 3) covariance of (vx, vy, wz), or None (unused, or all zeros: unknown)."""
        if not self.cfg.use_odom_covariance:
            return None
        c = planar_covariance_3x3(twist_with_cov.covariance)
        return c if np.any(c) else None

    def _on_velocity(self, msg):
        frame = msg.header.frame_id.lstrip('/')
        if frame and frame != self.base_frame:
            self._drop_robot_state(f'velocity is in {frame!r}, expected {self.base_frame!r}: '
                                   'dropped')
            return
        tw = msg.twist.twist
        cov = self._planar_twist_cov(msg.twist)
        with self._lock:
            ok = self.core.add_robot_velocity(msg.header.stamp.to_sec(),
                                              (tw.linear.x, tw.linear.y, tw.angular.z), cov)
        if not ok:
            self._drop_robot_state('non-finite velocity dropped')

    # ------------------------------------------------------------------------- output
    def _on_timer(self, _event):
        now = rospy.Time.now()
        if now.is_zero():
            return
        t = now.to_sec()
        with self._lock:
            resets = self.core.time_resets
            self._last_t = t
            est = self.core.update(t)
            self._last = est
            events, self.core.motion_events = self.core.motion_events, []
            reset = self.core.time_resets != resets
        if reset:
            rospy.logwarn('surface_velocity_estimator: time jumped backwards: reset')
        for t_event, what, ramp in events:
            rospy.loginfo(f'surface_velocity_estimator: line {ramp.kind} {what} at '
                          f'{t_event:.3f} s: onset {ramp.t0:.3f} s, {ramp.v_from:.3f} -> '
                          f'{ramp.v_to:.3f} m/s over {ramp.ramp_s:.2f} s')
        self.pub.publish(self._to_msg(est, now))
        self._publish_line(est, now)
        self.updater.update()

    def _to_msg(self, est, stamp):
        msg = SurfaceVelocityArray()
        msg.header.stamp = stamp
        msg.header.frame_id = self.base_frame
        for i, name in enumerate(est.wheel_names):
            w = WheelSurfaceVelocity()
            w.wheel = name
            w.velocity.x, w.velocity.y = float(est.velocity[i, 0]), float(est.velocity[i, 1])
            w.covariance = [float(v) for v in est.covariance[i].reshape(-1)]
            w.on_line = bool(est.on_line[i])
            w.line_moving = bool(est.line_moving[i])
            w.stale = bool(est.stale[i])
            msg.wheels.append(w)
        return msg

    def _line_twist(self, speed, var, stamp):
        msg = TwistWithCovarianceStamped()
        msg.header.stamp = stamp
        msg.header.frame_id = self.world.frame_id
        d = self.world.line.direction
        msg.twist.twist.linear.x, msg.twist.twist.linear.y = float(speed * d[0]), float(
            speed * d[1])
        cov = np.zeros((6, 6))
        cov[:2, :2] = var * np.outer(d, d)
        msg.twist.covariance = [float(v) for v in cov.reshape(-1)]
        return msg

    def _publish_line(self, est, stamp):
        self.pub_line.publish(self._line_twist(est.line_speed, est.line_speed_var, stamp))
        if math.isfinite(est.raw_speed):
            self.pub_raw.publish(self._line_twist(est.raw_speed, est.raw_speed_var, stamp))

    # ------------------------------------------------------------------------- health
    def _diag_line(self, stat):
        with self._lock:
            est = self._last
            det = self.core.detector
            changes = det.changes
            implausible = sum(s.rejected[IMPLAUSIBLE] for s in self.core.sensors.values())
            odom_rejected = self._odom_rejected
            line_updates, line = self._line_updates, self.core.line
        stat.add('line from', f'{self.cfg.line_edges_topic} ({line_updates} updates)'
                 if self.cfg.line_edges_topic else 'the map (~world_file)')
        stat.add('line centre, width (m)', f'({line.center[0]:.4f}, {line.center[1]:.4f}), '
                 f'{line.width:.4f}')
        if est is None:
            stat.summary(DiagnosticStatus.WARN, 'no estimate yet')
            return stat
        stat.add('line moving', str(est.line_state_moving))
        stat.add('line speed (m/s)', f'{est.line_speed:.4f}')
        stat.add('line speed sigma (m/s)', f'{math.sqrt(est.line_speed_var):.4f}')
        stat.add('detector changes', str(changes))
        stat.add('rejected implausible (all sensors)', str(implausible))
        stat.add('newest over-line measurement age (s)', f'{est.line_age_s:.3f}')
        stat.add('odometry fresh', str(est.odom_fresh))
        stat.add('odometry dropped', str(odom_rejected))
        # (no zip(strict=): Python 3.8 on the robot)
        on_line = [n for i, n in enumerate(est.wheel_names) if est.on_line[i]]
        stat.add('on line', ' '.join(on_line) or 'none')
        stale = [n for i, n in enumerate(est.wheel_names) if est.stale[i]]
        stat.add('stale', ' '.join(stale) or 'none')
        if not est.odom_fresh:
            stat.summary(DiagnosticStatus.ERROR, 'no fresh robot pose: all stale')
        elif stale:
            stat.summary(DiagnosticStatus.ERROR, 'wheel on the line without a fresh '
                         'measurement over the line: stale')
        else:
            stat.summary(DiagnosticStatus.OK, 'line ' + ('moving' if est.line_state_moving
                                                        else 'at rest'))
        return stat

    def _diag_motion(self, stat):
        with self._lock:
            tracker, poses = self.core.tracker, self.core.scan_poses
            ramp, learner = tracker.ramp, tracker.learner
            values = (poses, len(tracker.belt.t), tracker.belt.gaps, tracker.belt.skipped,
                      tracker.detections,
                      tracker.last_statistic, learner.on_speed, learner.start_ramp_s,
                      learner.stop_ramp_s, learner.cycles)
            mode = 'filter' if ramp is None else f'{ramp.kind} ramp from {ramp.t0:.3f} s'
        names = ('scan poses', 'displacement samples', 'displacement gaps',
                 'poses ahead of the flow (dropped)', 'detections',
                 'test statistic (nats)', 'learned on-speed (m/s)', 'learned start ramp (s)',
                 'learned stop ramp (s)', 'learned cycles')
        for key, value in zip(names, values):
            stat.add(key, f'{value:.4f}' if isinstance(value, float) else str(value))
        stat.add('mode', mode)
        if not self.cfg.scan_pose_topic or not self.cfg.estimator.motion.enabled:
            stat.summary(DiagnosticStatus.OK, 'off')
        elif poses == 0:
            stat.summary(DiagnosticStatus.WARN, f'no scan pose on {self.cfg.scan_pose_topic}')
        else:
            stat.summary(DiagnosticStatus.OK, mode)
        return stat

    def _diag_sensor(self, stat, name):
        cfg = self.cfg.estimator
        with self._lock:
            s = self.core.sensors.get(name)
            s = None if s is None else s.snapshot()
            t = self._last_t
            wrong_frame = self._wrong_frame[name]
        if s is None or s.last_stamp is None:
            stat.summary(DiagnosticStatus.ERROR, 'no measurement received')
            return stat
        age = s.age(t) if t is not None else math.inf
        stat.add('rate (Hz)', f'{s.rate_hz:.1f}')
        stat.add('age (s)', f'{age:.3f}')
        stat.add('last quality', str(s.last_quality) if self.uses_quality
                 else 'not read (quality gate off)')
        stat.add('sigma (m/s)', f'{s.last_sigma_mps:.4f}' if s.last_sigma_mps else 'n/a')
        stat.add('over line', str(s.over_line))
        stat.add('last status', str(s.last_status))
        stat.add('accepted', str(s.accepted))
        stat.add('floor checks', str(s.floor))
        stat.add('edge', str(s.edge))
        for reason in REJECT_REASONS:
            stat.add(f'rejected {reason}', str(s.rejected[reason]))
        stat.add('wrong frame', str(wrong_frame))
        stat.add('consistency (NIS, ~1 healthy)', f'{s.consistency:.2f}')
        nominal = cfg.filter.measurement_sigma_mps
        if age > cfg.measurement_timeout_s:
            stat.summary(DiagnosticStatus.WARN, f'dropped out: no measurement for {age:.2f} s')
        elif s.last_status in REJECT_REASONS:
            stat.summary(DiagnosticStatus.WARN, f'last measurement rejected: {s.last_status}')
        elif s.last_sigma_mps and s.last_sigma_mps > 2.0 * nominal:
            stat.summary(DiagnosticStatus.WARN, f'down-weighted: sigma {s.last_sigma_mps:.3f} '
                         'm/s (low quality)')
        elif s.consistency > 4.0:
            stat.summary(DiagnosticStatus.WARN, 'inconsistent with the belt/floor model')
        else:
            stat.summary(DiagnosticStatus.OK, 'ok')
        return stat

    def _on_shutdown(self):
        self.timer.shutdown()


@node_main
def main():
    rospy.init_node('surface_velocity_estimator')
    try:
        params = ParamReader.from_ros()
        priority = read_realtime_priority(params)
        cfg = read_config(params, rospy.get_param('robot_description', None), lookup_frames)
    except ConfigError as exc:
        exit_on_config_error(exc)
    set_realtime_priority(priority)
    wait_for_clock()
    SurfaceVelocityEstimatorNode(cfg)
    rospy.spin()
