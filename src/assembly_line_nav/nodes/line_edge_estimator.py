"""line_edge_estimator: where the belt's edges really are, learnt from the optic-flow sensors.

Wires :class:`~assembly_line_nav.sensing.line_edge_estimation.LineEdgeEstimator` to ROS. Each
px4flow_node's twist (the ground's velocity relative to the sensor) is made absolute with the
robot's velocity (eq. 2b); a change of its along-line component between still floor and moving
belt, while the sensor crosses the line, is an observation of the edge it crossed at the
sensor's position in the map (from the fused pose and its covariance). Each edge starts at the
map's (``~world_file``) with ``~prior_sigma_m``. Consumers (surface_velocity_estimator's
``~line_edges_topic``) take the estimated line from ``line_edges``.

:ROS Parameters:
    ``~world_file`` (str, required): the hall's YAML (config/worlds/*.yaml): the map's line.
    ``robot_description`` (str, required): URDF with the optic frames below ``~base_frame``
    (else from tf, as surface_velocity_estimator).
    ``~sensors`` (list of str, default [optic_fl, optic_bl, optic_br, optic_fr]): each read from
    ``<name>/twist``.
    ``~odom_topic`` (str, default ``/localization/odom``): pose in map with covariance.
    ``~velocity_topic`` (str, default ``/scan_matcher/velocity``; empty: the odometry's twist):
    the robot's absolute twist in ``~base_frame`` for eq. 2b.
    ``~line_velocity_topic`` (str, default ``/surface_velocity_estimator/line_velocity``;
    empty: none): the belt's estimated velocity in map; while it says the line rests, nothing
    is observed.
    ``~base_frame`` (str, default ``base_footprint``).
    ``~publish_rate_hz`` (float, default 10): processing and ``line_edges`` rate, Hz.
    ``~marker_period_s`` (float, default 0.5): rviz markers every so often, s.
    ``~diagnostic_period`` (float, default 1.0): period of the /diagnostics report, s.
    The core's parameters (EdgeEstimatorConfig, config/line_edge_estimator.yaml): ``~prior_sigma_m``
    (0.05 m), ``~prior_slope_sigma`` (0.005 m/m), ``~process_sigma_m`` (1e-4 m/sqrt(s)),
    ``~gate_sigma`` (4), ``~min_line_speed_mps`` (0.05), ``~detect_threshold`` (16 nats),
    ``~default_flow_sigma_mps`` (0.03), ``~min_flow_sigma_mps`` (0.01), ``~max_sample_gap_s``
    (0.05), ``~min_state_samples`` (8), ``~detect_window_s`` (0.5), ``~min_crossing_speed_mps``
    (0.03), ``~max_edge_distance_m`` (0.15), ``~line_end_margin_m`` (0.5),
    ``~observation_floor_sigma_m`` (0.003), ``~flow_delay_s`` (0), ``~state_timeout_s``
    (0.5), ``~default_pose_sigma_m`` (0.01), ``~default_yaw_sigma_rad`` (0.005),
    ``~rest_sigma_mps`` (0.02).

:ROS Subscribers:
    ``<sensor>/twist`` (geometry_msgs/TwistWithCovarianceStamped), ``~odom_topic``
    (nav_msgs/Odometry), ``~velocity_topic`` (geometry_msgs/TwistWithCovarianceStamped),
    ``~line_velocity_topic`` (geometry_msgs/TwistWithCovarianceStamped).
:ROS Publishers:
    ``line_edges`` (assembly_line_nav/LineEdges): offsets, sigmas, slopes, counts per edge.
    ``~markers`` (visualization_msgs/MarkerArray): each estimated edge as a line (green at
    sigma <= 5 mm to red at the prior's sigma), the map's edges grey.
    ``/diagnostics``: per edge offset, sigma, observations; per sensor switches and outcomes.
:Threads: the callbacks and the timer share the core under ``_lock``.
"""
import math
import threading

import numpy as np
import rospy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import Point, TwistWithCovarianceStamped
from nav_msgs.msg import Odometry
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from assembly_line_nav.common.se2 import planar_covariance_3x3
from assembly_line_nav.msg import LineEdges
from assembly_line_nav.ros.conversions import yaw_of
from assembly_line_nav.ros.node import diagnostic_updater_for, node_main, wait_for_clock
from assembly_line_nav.ros.params import (
    REQUIRED,
    ConfigError,
    ParamReader,
    exit_on_config_error,
    read_diagnostic_period,
)
from assembly_line_nav.ros.robot_description import lookup_frames
from assembly_line_nav.sensing.estimator_params import load_world, read_geometry, read_sensors
from assembly_line_nav.sensing.line_edge_estimation import (
    EDGE_NAMES,
    OUTCOMES,
    EdgeEstimatorConfig,
    LineEdgeEstimator,
)

_POSITIVE = {'low': 0.0, 'low_inclusive': False}
_NON_NEGATIVE = {'low': 0.0}
#: EdgeEstimatorConfig field -> (type, checks, unit) of its ``~`` parameter (same name)
CORE_PARAMS = {
    'prior_sigma_m': (float, _POSITIVE, 'm'),
    'prior_slope_sigma': (float, _NON_NEGATIVE, 'm/m'),
    'process_sigma_m': (float, _NON_NEGATIVE, 'm/sqrt(s)'),
    'gate_sigma': (float, _POSITIVE, 'sigma'),
    'min_line_speed_mps': (float, _POSITIVE, 'm/s'),
    'detect_threshold': (float, _POSITIVE, 'nats'),
    'default_flow_sigma_mps': (float, _POSITIVE, 'm/s'),
    'min_flow_sigma_mps': (float, _POSITIVE, 'm/s'),
    'max_sample_gap_s': (float, _POSITIVE, 's'),
    'min_state_samples': (int, {'low': 1}, ''),
    'detect_window_s': (float, _POSITIVE, 's'),
    'min_crossing_speed_mps': (float, _POSITIVE, 'm/s'),
    'max_edge_distance_m': (float, _POSITIVE, 'm'),
    'line_end_margin_m': (float, _NON_NEGATIVE, 'm'),
    'observation_floor_sigma_m': (float, _NON_NEGATIVE, 'm'),
    'flow_delay_s': (float, {'low': -1.0, 'high': 1.0}, 's'),
    'state_timeout_s': (float, _POSITIVE, 's'),
    'default_pose_sigma_m': (float, _POSITIVE, 'm'),
    'default_yaw_sigma_rad': (float, _POSITIVE, 'rad'),
    'rest_sigma_mps': (float, _POSITIVE, 'm/s'),
}
GOOD_SIGMA_M = 0.005      # an edge this certain is drawn green


def read_config(params, robot_description, lookup=None):
    """The node's configuration as a dict (ConfigError naming the parameter)."""
    cfg = dict(world=load_world(params.get('world_file', REQUIRED, str)),
               sensors=read_sensors(params),
               odom_topic=params.get('odom_topic', '/localization/odom', str),
               velocity_topic=params.get('velocity_topic', '/scan_matcher/velocity', str,
                                         allow_empty=True),
               line_velocity_topic=params.get(
                   'line_velocity_topic', '/surface_velocity_estimator/line_velocity', str,
                   allow_empty=True),
               base_frame=params.get('base_frame', 'base_footprint', str),
               rate_hz=params.get('publish_rate_hz', 10.0, float, unit='Hz', low=0.0,
                                  low_inclusive=False, high=100.0),
               marker_period_s=params.get('marker_period_s', 0.5, float, unit='s', low=0.0,
                                          low_inclusive=False),
               diagnostic_period_s=read_diagnostic_period(params))
    core = {name: params.get(name, getattr(EdgeEstimatorConfig, name), kind, unit=unit,
                             **checks)
            for name, (kind, checks, unit) in CORE_PARAMS.items()}
    params.check_unknown()
    try:
        cfg['core'] = EdgeEstimatorConfig(**core)
    except ValueError as exc:
        raise ConfigError(' '.join(str(exc).split())) from None
    cfg['geometry'] = read_geometry(robot_description, cfg['base_frame'], cfg['sensors'],
                                    lookup)
    return cfg


def sigma_colour(sigma, prior):
    """Green at sigma <= GOOD_SIGMA_M, red at the prior's sigma and above."""
    a = min(1.0, max(0.0, (sigma - GOOD_SIGMA_M) / max(prior - GOOD_SIGMA_M, 1e-9)))
    return ColorRGBA(a, 1.0 - a, 0.1, 1.0)


def edges_msg(estimate, line, frame_id, stamp):
    msg = LineEdges()
    msg.header.stamp, msg.header.frame_id = stamp, frame_id
    msg.line_center_x, msg.line_center_y = float(line.center[0]), float(line.center[1])
    msg.line_yaw, msg.line_length = float(line.yaw), float(line.length)
    for name in EDGE_NAMES:
        e = estimate[name]
        msg.names.append(name)
        msg.offset_m.append(e.offset)
        msg.offset_sigma_m.append(e.sigma)
        msg.slope.append(e.slope)
        msg.slope_sigma.append(math.sqrt(max(0.0, float(e.covariance[1, 1]))))
        msg.offset_slope_cov.append(float(e.covariance[0, 1]))
        msg.map_offset_m.append(e.map_offset)
        msg.observations.append(e.observations)
        msg.rejected.append(e.rejected)
    return msg


def _edge_marker(line, offset, slope, mid, colour, ns, stamp, frame_id):
    m = Marker(type=Marker.LINE_STRIP, action=Marker.ADD, ns=ns, id=mid)
    m.header.stamp, m.header.frame_id = stamp, frame_id
    m.scale.x = 0.02
    m.color = colour
    m.pose.orientation.w = 1.0
    for along in (-0.5 * line.length, 0.5 * line.length):
        p = line.center + along * line.direction + (offset + slope * along) * line.normal
        m.points.append(Point(float(p[0]), float(p[1]), 0.02))
    return m


def edge_markers(estimate, line, prior_sigma, frame_id, stamp):
    markers = []
    grey = ColorRGBA(0.6, 0.6, 0.6, 0.6)
    for k, name in enumerate(EDGE_NAMES):
        e = estimate[name]
        markers.append(_edge_marker(line, e.map_offset, 0.0, k, grey, 'map_edges', stamp,
                                    frame_id))
        markers.append(_edge_marker(line, e.offset, e.slope, k, sigma_colour(e.sigma,
                                    prior_sigma), 'estimated_edges', stamp, frame_id))
    return MarkerArray(markers=markers)


class LineEdgeEstimatorNode:
    def __init__(self, cfg):
        self.cfg = cfg
        self.world = cfg['world']
        self.core = LineEdgeEstimator(self.world.line, cfg['core'])
        for name in cfg['sensors']:
            frame = cfg['geometry'].frame(name)
            self.core.set_sensor_mount(name, frame.rotation, frame.xyz)
        self._lock = threading.Lock()
        self._last_marker_t = -math.inf
        self._dropped_robot = 0
        self.pub = rospy.Publisher('line_edges', LineEdges, queue_size=5, latch=True)
        self.marker_pub = rospy.Publisher('~markers', MarkerArray, queue_size=1, latch=True)
        self.updater = diagnostic_updater_for('line_edge_estimator', cfg['diagnostic_period_s'])
        self.updater.add('edges', self._diag_edges)
        self.updater.add('sensors', self._diag_sensors)
        self.subs = [rospy.Subscriber(cfg['odom_topic'], Odometry, self._on_odom,
                                      queue_size=20)]
        if cfg['velocity_topic']:
            self.subs.append(rospy.Subscriber(cfg['velocity_topic'],
                                              TwistWithCovarianceStamped, self._on_velocity,
                                              queue_size=20))
        if cfg['line_velocity_topic']:
            self.subs.append(rospy.Subscriber(cfg['line_velocity_topic'],
                                              TwistWithCovarianceStamped, self._on_line,
                                              queue_size=20))
        for name in cfg['sensors']:
            self.subs.append(rospy.Subscriber(f'{name}/twist', TwistWithCovarianceStamped,
                                              self._on_twist, callback_args=name,
                                              queue_size=50))
        self.timer = rospy.Timer(rospy.Duration(1.0 / cfg['rate_hz']), self._on_timer)
        rospy.loginfo('line_edge_estimator: %d sensors, map line width %.3f m, pose from %s, '
                      'velocity from %s', len(cfg['sensors']), self.world.line.width,
                      cfg['odom_topic'], cfg['velocity_topic'] or cfg['odom_topic'])

    def _on_twist(self, msg, name):
        c = msg.twist.covariance
        v = msg.twist.twist.linear
        with self._lock:
            self.core.add_flow(name, msg.header.stamp.to_sec(), (v.x, v.y),
                               np.array([[c[0], c[1]], [c[6], c[7]]]))

    def _on_odom(self, msg):
        p = msg.pose.pose
        t = msg.header.stamp.to_sec()
        pose = (p.position.x, p.position.y, yaw_of(p.orientation))
        with self._lock:
            ok = self.core.add_pose(t, pose, planar_covariance_3x3(msg.pose.covariance))
            if ok and not self.cfg['velocity_topic']:
                tw = msg.twist.twist
                ok = self.core.add_velocity(t, (tw.linear.x, tw.linear.y, tw.angular.z),
                                            planar_covariance_3x3(msg.twist.covariance))
            self._dropped_robot += int(not ok)

    def _on_velocity(self, msg):
        tw = msg.twist.twist
        with self._lock:
            ok = self.core.add_velocity(msg.header.stamp.to_sec(),
                                        (tw.linear.x, tw.linear.y, tw.angular.z),
                                        planar_covariance_3x3(msg.twist.covariance))
            self._dropped_robot += int(not ok)

    def _on_line(self, msg):
        d = self.world.line.direction
        v = msg.twist.twist.linear
        c = msg.twist.covariance
        var = c[0] + c[7]       # the estimator puts the along variance on d d^T
        with self._lock:
            self.core.add_line_speed(msg.header.stamp.to_sec(), v.x * d[0] + v.y * d[1], var)

    def _on_timer(self, _event):
        now = rospy.Time.now()
        with self._lock:
            observations = self.core.process()
            estimate = self.core.estimate()
        for obs in observations:
            rospy.loginfo('line_edge_estimator: %s at %.3f s: %s edge, lateral %.4f m '
                          '(sigma %.4f) at along %.2f m: %s', obs.sensor, obs.t, obs.edge or '-',
                          obs.lateral, math.sqrt(obs.var) if obs.var >= 0 else math.nan,
                          obs.along, obs.outcome)
        frame = self.world.frame_id
        self.pub.publish(edges_msg(estimate, self.world.line, frame, now))
        t = now.to_sec()
        if observations or t - self._last_marker_t >= self.cfg['marker_period_s']:
            self._last_marker_t = t
            self.marker_pub.publish(edge_markers(estimate, self.world.line,
                                                 self.cfg['core'].prior_sigma_m, frame, now))
        self.updater.update()

    def _diag_edges(self, stat):
        with self._lock:
            estimate = self.core.estimate()
            unassigned = dict(self.core.unassigned)
            dropped = self._dropped_robot
        worst = 0.0
        for name in EDGE_NAMES:
            e = estimate[name]
            worst = max(worst, e.sigma)
            stat.add(f'{name} offset (m)', f'{e.offset:.4f} (map {e.map_offset:.4f})')
            stat.add(f'{name} sigma (m)', f'{e.sigma:.4f}')
            stat.add(f'{name} slope (m/m)', f'{e.slope:.5f}')
            stat.add(f'{name} observations / gated', f'{e.observations} / {e.rejected}')
        for outcome, count in unassigned.items():
            stat.add(f'not used: {outcome}', str(count))
        stat.add('robot states dropped (not finite)', str(dropped))
        if worst >= self.cfg['core'].prior_sigma_m:
            stat.summary(DiagnosticStatus.WARN, 'an edge not observed yet: the map\'s')
        else:
            stat.summary(DiagnosticStatus.OK, f'edges estimated, worst sigma {worst:.4f} m')
        return stat

    def _diag_sensors(self, stat):
        with self._lock:
            counts = {n: (c.received, c.processed, c.dropped, c.switches, c.last_state,
                          dict(c.outcomes)) for n, c in self.core.counts.items()}
        for name, (received, processed, dropped, switches, state, outcomes) in counts.items():
            stat.add(f'{name} received / processed / dropped',
                     f'{received} / {processed} / {dropped}')
            used = ', '.join(f'{k} {v}' for k, v in outcomes.items() if v and k in OUTCOMES)
            stat.add(f'{name} state, switches', f'{state or "undecided"}, {switches} '
                     f'({used or "none"})')
        if not any(c[1] for c in counts.values()):
            stat.summary(DiagnosticStatus.WARN, 'no flow sample processed yet (flow, pose '
                         'and velocity needed)')
        else:
            stat.summary(DiagnosticStatus.OK, 'ok')
        return stat


@node_main
def main():
    rospy.init_node('line_edge_estimator')
    try:
        cfg = read_config(ParamReader.from_ros(), rospy.get_param('robot_description', None),
                          lookup_frames)
    except ConfigError as exc:
        exit_on_config_error(exc)
    wait_for_clock()
    LineEdgeEstimatorNode(cfg)
    rospy.spin()
