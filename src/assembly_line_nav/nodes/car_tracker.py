"""car_tracker: the cars riding the line, tracked from both S300 scans.

Each scan is projected into ``~base_frame`` with its scanner's mount (tf, looked up once), the
robot's own body cut out by its footprint, then moved into ``~map_frame`` with tf's
map <- base_frame at the scan's stamp. The points over the line (the ones localization
rejects) are clustered and fitted as oriented rectangles (perception.car_fitting), and the
tracks updated at the scan's stamp (perception.car_tracking). After every scan ``cars`` is
published, every track predicted to that stamp.

:ROS Parameters:
  ``~world_file`` (str, required): hall description (config/worlds/*.yaml): the line.
  ``~scan_topics`` (list, [scan_front, scan_rear]): LaserScan topics, one per scanner.
  ``~map_frame`` (map), ``~base_frame`` (base_footprint), ``~odom_frame`` (odom): the
  transforms taken from /tf are odom -> base_frame and map -> odom (ros.selective_tf).
  ``~tf_timeout_s`` (s, 0.05): wait for map <- base_frame at a scan's stamp.
  ``~footprint_margin_m`` (m, 0.05): growth of the body planform for the self filter.
  ``~range_min_m`` (m, 0.05): readings below max(this, range_min) are dropped.
  ``~marker_period_s`` (s, 0.2): rviz markers at most this often.
  ``~line_velocity_topic`` (str, ``''``): the belt's velocity (in map); a car rides the belt,
  so each track update also measures its velocity along the line with it. On board the
  surface velocity estimator's ``line_velocity`` (TwistWithCovarianceStamped), in simulation
  with ideal sensing ``/ground_truth/line_velocity`` (TwistStamped); '' = not used.
  ``~line_velocity_type`` (``twist_with_covariance`` or ``twist_stamped``).
  ``~line_velocity_std_mps`` (m/s, 0.01): its sigma (the floor of a covariance given).
  ``~fit/*``: perception.car_fitting.FitConfig (m, rad, counts; angles here in degrees:
  ``coarse_step_deg`` 2.0, ``fine_step_deg`` 0.1, ``heading_window_deg`` 30.0,
  ``size_min_incidence_deg`` 20.0).
  ``~track/*``: perception.car_tracking.TrackConfig (``nominal_size_m`` [length, width]).
  Read through ros.params.ParamReader: an unknown name, a wrong type or value stops the node
  at start-up with one line naming it (exit status 2).
:ROS Subscribers:
  ``~scan_topics`` (sensor_msgs/LaserScan); /tf, /tf_static; ``~line_velocity_topic``.
:ROS Publishers:
  ``cars`` (assembly_line_nav/Cars, map), ``cars/markers`` (visualization_msgs/MarkerArray:
  a box and an id text per car), ``/diagnostics``.
Threads: the two scan callbacks share the tracker and the counters under ``self.lock``.
"""
from __future__ import annotations

import math
import threading
import time

import numpy as np
import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import TwistStamped, TwistWithCovarianceStamped
from rospy.numpy_msg import numpy_msg
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import Marker, MarkerArray

from assembly_line_nav.common.robot_geometry import GeometryError
from assembly_line_nav.localization.scan_geometry import project_scan
from assembly_line_nav.localization.startup_files import load_world
from assembly_line_nav.msg import Car, Cars
from assembly_line_nav.nodes.scan_matcher import transform_to_matrix
from assembly_line_nav.perception.car_fitting import FitConfig, observe_cars
from assembly_line_nav.perception.car_tracking import CarTracker, TrackConfig
from assembly_line_nav.ros.conversions import TF_ERRORS, diagnostic_array, quaternion_msg
from assembly_line_nav.ros.node import node_main
from assembly_line_nav.ros.params import (
    REQUIRED,
    ConfigError,
    ParamReader,
    coerce,
    exit_on_config_error,
)
from assembly_line_nav.ros.robot_description import load_geometry
from assembly_line_nav.ros.selective_tf import SelectiveTransformListener

_POS = {'low': 0.0, 'low_inclusive': False}
#: FitConfig fields read under ~fit/ with their kind and bounds (angles: see _read_fit).
FIT_FIELDS = {
    'line_margin_m': (float, {'low': 0.0}), 'cluster_gap_m': (float, _POS),
    'max_beam_skip': (int, {'low': 1}), 'min_points': (int, {'low': 3}),
    'min_extent_m': (float, {'low': 0.0}), 'closeness_floor_m': (float, _POS),
    'edge_band_m': (float, _POS), 'min_face_points': (int, {'low': 2}),
    'range_noise_m': (float, _POS), 'occlusion_margin_m': (float, {'low': 0.0}),
    'max_end_gap_m': (float, _POS), 'spike_m': (float, _POS), 'edge_rank': (int, {'low': 0}),
    'static_margin_m': (float, {'low': 0.0}), 'along_floor_m': (float, _POS),
    'across_floor_m': (float, _POS), 'heading_max_points': (int, {'low': 10}),
}
TRACK_FIELDS = {
    'gate_m': (float, _POS), 'confirm_hits': (int, {'low': 1}), 'timeout_s': (float, _POS),
    'tentative_timeout_s': (float, _POS), 'accel_along_std': (float, _POS),
    'accel_across_std': (float, _POS), 'yaw_accel_std': (float, _POS),
    'across_velocity_std_mps': (float, _POS), 'initial_velocity_std_mps': (float, _POS),
    'size_gain': (float, {'low': 0.0, 'high': 1.0}), 'extent_margin_m': (float, {'low': 0.0}),
    'max_tracks': (int, {'low': 1}), 'line_speed_timeout_s': (float, _POS),
}


LINE_VELOCITY_TYPES = {'twist_with_covariance': TwistWithCovarianceStamped,
                       'twist_stamped': TwistStamped}


def _read_group(params, group, fields, defaults):
    return {name: params.get(f'{group}/{name}', getattr(defaults, name), kind, **bounds)
            for name, (kind, bounds) in fields.items()}


def read_fit(params):
    """FitConfig from ``~fit/*`` (ConfigError naming the parameter)."""
    d = FitConfig()
    values = _read_group(params, 'fit', FIT_FIELDS, d)
    for name in ('coarse_step', 'fine_step', 'heading_window', 'size_min_incidence'):
        deg = params.get(f'fit/{name}_deg', math.degrees(getattr(d, f'{name}_rad')), float,
                         low=0.0, low_inclusive=False, high=90.0, unit='deg')
        values[f'{name}_rad'] = math.radians(deg)
    return FitConfig(**values)


def read_track(params):
    """TrackConfig from ``~track/*`` (ConfigError naming the parameter)."""
    d = TrackConfig()
    values = _read_group(params, 'track', TRACK_FIELDS, d)
    size = params.get('track/nominal_size_m', list(d.nominal_size_m), list)
    if len(size) != 2:
        raise ConfigError(f'~track/nominal_size_m must be [length_m, width_m], got {size!r}')
    values['nominal_size_m'] = tuple(coerce(f'track/nominal_size_m[{k}]', v, float, **_POS)
                                     for k, v in enumerate(size))
    return TrackConfig(**values)


def read_config(params):
    """All of the node's configuration as a dict; then checks that nothing else was set."""
    cfg = dict(
        world_file=params.get('world_file', REQUIRED, str),
        scan_topics=params.get('scan_topics', ['scan_front', 'scan_rear'], list),
        map_frame=params.get('map_frame', 'map', str),
        base_frame=params.get('base_frame', 'base_footprint', str),
        odom_frame=params.get('odom_frame', 'odom', str),
        tf_timeout_s=params.get('tf_timeout_s', 0.05, float, low=0.0, unit='s'),
        footprint_margin_m=params.get('footprint_margin_m', 0.05, float, low=0.0, unit='m'),
        range_min_m=params.get('range_min_m', 0.05, float, low=0.0, unit='m'),
        marker_period_s=params.get('marker_period_s', 0.2, float, **_POS),
        line_velocity_topic=params.get('line_velocity_topic', '', str, allow_empty=True),
        line_velocity_type=params.get('line_velocity_type', 'twist_with_covariance', str,
                                      choices=tuple(LINE_VELOCITY_TYPES)),
        line_velocity_std_mps=params.get('line_velocity_std_mps', 0.01, float, **_POS),
        fit=read_fit(params), track=read_track(params))
    if not cfg['scan_topics'] or not all(isinstance(t, str) and t for t in cfg['scan_topics']):
        raise ConfigError(f'~scan_topics must be a non-empty list of topic names, got '
                          f'{cfg["scan_topics"]!r}')
    params.check_unknown()
    return cfg


def car_msg(est, stamp_of_update):
    """assembly_line_nav/Car of a perception.car_tracking.CarEstimate."""
    m = Car()
    m.id = int(est.track_id)
    m.pose.position.x, m.pose.position.y = float(est.pose[0]), float(est.pose[1])
    m.pose.orientation = quaternion_msg(float(est.pose[2]))
    m.size.x, m.size.y = float(est.size[0]), float(est.size[1])
    m.velocity.x, m.velocity.y, m.velocity.z = (float(v) for v in est.velocity)
    m.pose_covariance = [float(v) for v in est.cov[:3, :3].ravel()]
    m.velocity_covariance = [float(v) for v in est.cov[3:5, 3:5].ravel()]
    m.size_variance = [0.0, 0.0]
    m.last_update = stamp_of_update
    m.hits = int(est.hits)
    return m


def box_markers(cars, frame, stamp, height=1.2):
    """A CUBE and a TEXT_VIEW_FACING marker per car (namespaces cars, car_ids); the previous
    ones are deleted first (DELETEALL)."""
    out = MarkerArray(markers=[Marker(action=Marker.DELETEALL)])
    for car in cars:
        for ns, kind in (('cars', Marker.CUBE), ('car_ids', Marker.TEXT_VIEW_FACING)):
            m = Marker()
            m.header.frame_id, m.header.stamp = frame, stamp
            m.ns, m.id, m.type, m.action = ns, car.id, kind, Marker.ADD
            m.pose = car.pose
            m.pose.position.z = height / 2 if kind == Marker.CUBE else height + 0.3
            if kind == Marker.CUBE:
                m.scale.x, m.scale.y, m.scale.z = car.size.x, car.size.y, height
                m.color.r, m.color.g, m.color.b, m.color.a = 0.9, 0.4, 0.1, 0.5
            else:
                m.scale.z = 0.3
                m.text = f'car {car.id}'
                m.color.r = m.color.g = m.color.b = m.color.a = 1.0
            out.markers.append(m)
    return out


class CarTrackerNode:
    def __init__(self, cfg):
        self.cfg = cfg
        world = load_world('world_file', cfg['world_file'])
        self.line = world.line
        # only the walls and obstacles that reach over the line can hold points over it
        self.static_boxes = [(b.center, b.size, b.yaw)
                             for b in tuple(world.walls) + tuple(world.obstacles)
                             if world.line.contains(b.center, 0.5 * float(np.hypot(*b.size)))[0]]
        self.footprint = load_geometry().footprint_polygon(cfg['footprint_margin_m'])
        self.tracker = CarTracker(self.line.yaw, cfg['track'])
        self.lock = threading.Lock()
        self.mounts = {}
        self.counters = dict(scans=0, tf_failures=0, observations=0)
        self.cpu_s = 0.0
        self.last_marker = -math.inf
        self.last_diag = -math.inf
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(5.0))
        self.tf_listener = SelectiveTransformListener(
            self.tf_buffer, [cfg['base_frame'], cfg['odom_frame']])
        self.pub_cars = rospy.Publisher('cars', Cars, queue_size=5)
        self.pub_markers = rospy.Publisher('cars/markers', MarkerArray, queue_size=1)
        self.pub_diag = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=5)
        if cfg['line_velocity_topic']:
            rospy.Subscriber(cfg['line_velocity_topic'],
                             LINE_VELOCITY_TYPES[cfg['line_velocity_type']],
                             self.on_line_velocity, queue_size=1)
        for k, topic in enumerate(cfg['scan_topics']):
            rospy.Subscriber(topic, numpy_msg(LaserScan), self.on_scan, callback_args=k,
                             queue_size=1, buff_size=2 ** 16, tcp_nodelay=True)   # rospy default

    def mount(self, frame, stamp):
        if frame not in self.mounts:
            tf = self.tf_buffer.lookup_transform(self.cfg['base_frame'], frame, stamp,
                                                 rospy.Duration(1.0))
            self.mounts[frame] = transform_to_matrix(tf)
        return self.mounts[frame]

    def on_line_velocity(self, msg):
        twist = getattr(msg.twist, 'twist', msg.twist)
        d = self.line.direction
        speed = twist.linear.x * d[0] + twist.linear.y * d[1]
        var = self.cfg['line_velocity_std_mps'] ** 2
        if hasattr(msg.twist, 'covariance'):
            c = msg.twist.covariance
            var = max(var, d[0] * d[0] * c[0] + 2 * d[0] * d[1] * c[1] + d[1] * d[1] * c[7])
        with self.lock:
            self.tracker.set_line_speed(msg.header.stamp.to_sec(), speed, var)

    def scan_in_map(self, msg):
        """(points (M, 2) in map, beam indices, ranges, origin) of a scan, or None."""
        try:
            mount = self.mount(msg.header.frame_id, msg.header.stamp)
            t_map = transform_to_matrix(self.tf_buffer.lookup_transform(
                self.cfg['map_frame'], self.cfg['base_frame'], msg.header.stamp,
                rospy.Duration(self.cfg['tf_timeout_s'])))
        except TF_ERRORS as exc:
            self.counters['tf_failures'] += 1
            rospy.logwarn_throttle(5.0, f'car_tracker: no tf for the scan: {exc}')
            return None
        ranges = np.asarray(msg.ranges, dtype=float)
        scan = project_scan(ranges, msg.angle_min, msg.angle_increment,
                            max(self.cfg['range_min_m'], msg.range_min), msg.range_max, mount,
                            msg.header.stamp.to_sec(), self.footprint)
        rot, trans = t_map[:2, :2], t_map[:2, 3]
        return (scan.points @ rot.T + trans, scan.beam_index, ranges,
                rot @ scan.origin + trans)

    def on_scan(self, msg, _index):
        start = time.thread_time()
        scan = self.scan_in_map(msg)
        with self.lock:
            self.counters['scans'] += 1
            if scan is None:
                return
            t = msg.header.stamp.to_sec()
            obs = observe_cars(scan[0], scan[1], scan[2], scan[3], self.line,
                               self.tracker.size_near, t, self.cfg['fit'], self.static_boxes)
            self.counters['observations'] += len(obs)
            self.tracker.update(t, obs)
            ests = self.tracker.estimates(t)
            updates = {tr.track_id: tr.last_update for tr in self.tracker.tracks}
            self.cpu_s += time.thread_time() - start
        self.publish(msg.header.stamp, ests, updates)

    def publish(self, stamp, ests, updates):
        out = Cars()
        out.header.stamp, out.header.frame_id = stamp, self.cfg['map_frame']
        out.cars = [car_msg(e, rospy.Time.from_sec(updates.get(e.track_id, e.t))) for e in ests]
        self.pub_cars.publish(out)
        t = stamp.to_sec()
        if t - self.last_marker >= self.cfg['marker_period_s'] or t < self.last_marker:
            self.last_marker = t
            if self.pub_markers.get_num_connections() > 0:
                self.pub_markers.publish(box_markers(out.cars, self.cfg['map_frame'], stamp))
        if t - self.last_diag >= 1.0 or t < self.last_diag:
            self.last_diag = t
            self.pub_diag.publish(self.diagnostics(stamp, len(out.cars)))

    def diagnostics(self, stamp, n_cars):
        with self.lock:
            values = dict(self.counters, **self.tracker.counters)
            scans = max(self.counters['scans'], 1)
            values['cpu_ms_per_scan'] = f'{1e3 * self.cpu_s / scans:.2f}'
        values['cars tracked'] = n_cars
        level = DiagnosticStatus.OK if self.counters['tf_failures'] < scans else \
            DiagnosticStatus.WARN
        return diagnostic_array('car_tracker: tracks', 'car_tracker', level,
                                f'{n_cars} cars tracked', values, stamp)


@node_main
def main():
    rospy.init_node('car_tracker')
    try:
        node = CarTrackerNode(read_config(ParamReader.from_ros()))
    except (ConfigError, GeometryError) as exc:
        exit_on_config_error(exc)
    rospy.loginfo('car_tracker up: line %.1f m x %.1f m, %d scanners', node.line.length,
                  node.line.width, len(node.cfg['scan_topics']))
    rospy.spin()
