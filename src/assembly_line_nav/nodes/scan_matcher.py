"""Hector-style laser scan matcher for the two S300s: pose, velocity, map, map -> odom.

Each scan is projected into base_footprint with its own scanner pose from tf2 (the S300s are
mounted upside down; nothing is assumed), its own stamp and origin; the robot's own body is cut
out by its footprint. When every scanner has delivered a new scan (or one has been silent for
``~scan_wait_s``), they are matched jointly at the newest stamp (scan_matching.ScanLocalizer).
In ``mapping`` mode the map is built from an empty grid, with the map updates in a background
thread (off the critical path); in ``localization`` mode a saved map is loaded and never
written. Points over the moving line and points in known free space never reach the map.

:ROS Parameters:
  ``~mode`` (str, ``localization``): ``mapping`` or ``localization``.
  ``~map_file`` (str, required in localization): map_server YAML of the saved map.
  ``~world_file`` (str, ""): hall description (config/worlds/*.yaml); its line polygon is
  rejected. Empty: no line rejection.
  ``~line_edges_topic`` (str, ""): the belt's edges learnt online (assembly_line_nav/LineEdges,
  line_edge_estimator's ``/line_edges``); each message replaces the rejected line, every edge
  grown outwards by ``~line_edges_sigmas`` (3.0) of its sigma. Needs ``~world_file``.
  ``~initial_pose`` ([x m, y m, yaw rad], [0, 0, 0]): pose of base_frame in map when the node
  starts (as amcl's). The first scan, which may come later (a slow start-up, a scanner not yet
  streaming), starts from it moved on by the odometry since the start (odom -> base_frame at
  both stamps, when tf has them), so that a robot carried meanwhile is looked for where it is.
  ``~base_frame`` (base_footprint), ``~odom_frame`` (odom), ``~map_frame`` (map).
  ``~odom_topic`` (str, ""): where odom -> base_frame comes from. Empty: /tf (whoever
  broadcasts it). A topic (nav_msgs/Odometry, pose of base_frame in odom_frame, as the
  odometry node's ``/odom``): read from it instead, and /tf is not subscribed (only
  /tf_static, for the scanner mounts): a /tf carrying robot_state_publisher's wheels costs the
  node a receive per message it never reads. The poses are interpolated between messages as tf
  would (never extrapolated; the last 10 s are kept). Messages in other frames are counted and
  dropped.
  ``~publish_map_odom_tf`` (bool, true): broadcast map -> odom (needs odom -> base_frame).
  ``~scan_topics`` (list, [scan_front, scan_rear]): LaserScan topics, one per scanner.
  ``~scan_wait_s`` (s, 0.06): match without a silent scanner after this wait.
  ``~footprint_margin_m`` (m, 0.05): growth of the body planform for the self filter. The
  planform: base_link's collision box in ``robot_description``, else the ``footprint`` parameter
  (searched upwards; [[x, y], ...] m in base_footprint), else the wheel joints (logged).
  ``~range_min_m`` (m, 0.05): readings below max(this, range_min) are dropped.
  ``~tf_timeout_s`` (s, 0.1): wait for a scanner's mount; map -> odom never waits (it is sent
  as soon as odom -> base_frame at the scan stamp is in tf).
  ``~map/resolution_m`` (0.025), ``~map/levels`` (3), ``~map/origin_xy`` ([-16, -9]),
  ``~map/size_xy`` ([32, 18]): the mapping grid (localization takes them from the map file).
  ``~map/smoothing_sigma_cells`` (0), ``~map/analysis_sigma_cells`` (1.5).
  ``~grid/*``: occupancy_grid.GridUpdateModel (p_free, p_occupied, log_odds_min/max,
  free_threshold, occupied_threshold, free_clearance_m).
  ``~matcher/*``: scan_matching.MatcherConfig (iterations per level coarse to fine, clamps,
  convergence, robust loss, rejection, degeneracy, covariance scale and floors).
  ``~recovery/*``: correlative_search.RecoveryConfig (localization mode): at start-up, after an
  ``initialpose`` and after a failed or poor match (at most every ``min_interval_s``, 0.25 s)
  the matcher searches ``window_m`` (0.6 m) and ``window_rad`` (0.3 rad) around its prediction
  (``initialpose_window_m/_rad``, 1.1 m and 0.35 rad, after an ``initialpose``) and takes the
  best pose found if it is not poor (logged, counted on ``/diagnostics``).
  ``~start_after_s`` (s ROS time, 0): scans stamped earlier are dropped, as if the node had
  started then (experiments on start-up timing).
  ``~map_update/{distance_m, angle_rad, period_s}`` (0.1, 0.05, 2.0): mapping-mode gating;
  ``~map_update/refresh_period_s`` (s, 0): the map worker puts each update's rays into the
  log-odds at once and rebuilds the matcher's view of the map once the queued updates are in,
  at most this often (0: after every update, or every batch of them; a stale view costs
  accuracy: 0.5 s gave failed matches in a loop at 0.5 m/s).
  ``~velocity_filter/{maneuver_accel_std (m/s^2), angular_maneuver_accel_std (rad/s^2),
  maneuver_time_s (s), smoothing_lag_s (s), gate_chi2, robust_chi2, max_rejections, max_gap_s
  (s), initial_velocity_std (m/s)}`` (0.5, 0.5, 0.6, 0.16, 25, 7.81, 5, 1.0, 0.3):
  velocity_filter.VelocityFilter.
  ``~map_publish_period_s`` (s, 2.0). ``~save_map_path`` (str, ``~/.ros/scan_matcher_map.yaml``).
  All read by localization.scan_matcher_config.read_config: an unknown name at any depth, a
  wrong type, NaN or an out-of-range value stops the node at start-up with one line naming the
  parameter (exit status 2).
Threads and locks: the scan callbacks (one thread per scanner), ``initialpose``, the tf (or
``~odom_topic``) callback (odom -> base_frame arrived: the pending map -> odom are flushed,
and the topic's pose is kept) and the timer's
diagnostics (one thread, every 0.1 s of wall time, not a rospy.Timer: under sim time that wakes
on every /clock) share the matcher state under ``self.lock`` (the core, the pending
scans, the counters and timings, the last result, the pending map -> odom transforms). The map
worker thread, the map timer and the ``~save_map`` service share the grid's log-odds and the
map bookkeeping (``map_dirty``, update count and timings) under ``self.map_lock``; the map timer
and the service copy the map under it and convert and write the copy outside. Lock order:
``lock`` then ``map_lock``, never the reverse. The matcher reads the grid's snapshots, which the
worker replaces whole (occupancy_grid.LevelSnapshot), so matching never waits for a map update.
Every buffer is bounded: one pending scan per scanner, four queued map jobs, 500 match and 200
update timings, pending transforms for 1 s, at most 8 scanner mounts.
CPU accounting: each part's CPU time (``time.thread_time`` of the thread that ran it, so the
other threads do not count) is summed over the run: the projection with its scanner mount
lookups, the core match, publishing (topics and the map -> odom flush), the rest of the scan
callbacks (``scan_other``: odom prior, counters, hand-over), the tf callback and diagnostics under
``lock``; the map updates and the map timer under ``map_lock``. They are on ``/diagnostics`` as
``cpu_<part>_ms_per_pair`` (per matched pair of scans) and in the shutdown log line; what the
process spends beyond them is rospy (deserialization), the tf listener and other threads. The
tf listener (ros.selective_tf) deserializes only /tf messages that carry odom -> base_frame.
    ``~realtime_priority`` (int, 0..99, default 0): SCHED_FIFO priority of every thread of
    the node, 0 = the normal scheduler (ros/scheduling.py; launch/realtime.launch sets it).

:ROS Subscribers:
  ``~scan_topics`` (sensor_msgs/LaserScan), ``initialpose``
  (geometry_msgs/PoseWithCovarianceStamped, in map), ``~odom_topic`` (nav_msgs/Odometry,
  when set; read as raw bytes: ros.odometry_pose), ``/tf`` (without ``~odom_topic``),
  ``/tf_static``.
:ROS Publishers:
  ``~pose`` (geometry_msgs/PoseWithCovarianceStamped, map; covariance in m^2 / rad^2, x, y,
  yaw rows; z, roll, pitch given 1e-6 for a planar robot; a poor match, fewer than
  ``~matcher/poor_inlier_ratio`` of the points matched, has its covariance grown and is a WARN
  on ``/diagnostics``), ``~velocity``
  (geometry_msgs/TwistWithCovarianceStamped, base_frame), ``~map`` (nav_msgs/OccupancyGrid,
  latched; built only while it has a subscriber, who gets it within 0.1 s), ``~degenerate``
  (std_msgs/Bool, latched, published when it changes: true while the scans leave a direction
  unfixed), ``/tf`` (map -> odom), ``/diagnostics``.
:ROS Services:
  ``~save_map`` (std_srvs/Trigger): write the current map to ``~save_map_path`` (pgm + yaml).
"""
import math
import os
import queue
import threading
import time

import numpy as np
import rospy
import tf2_ros
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import (
    PoseWithCovarianceStamped,
    TransformStamped,
    TwistWithCovarianceStamped,
)
from nav_msgs.msg import OccupancyGrid
from rospy.numpy_msg import numpy_msg
from sensor_msgs.msg import LaserScan
from std_msgs.msg import Bool
from std_srvs.srv import Trigger, TriggerResponse

from assembly_line_nav.common.robot_geometry import GeometryError
from assembly_line_nav.common.se2 import (
    PLANAR_INDICES,
    interpolate_pose,
    planar_covariance_6x6,
    quaternion_from_yaw,
)
from assembly_line_nav.localization.map_io import save_map
from assembly_line_nav.localization.occupancy_grid import GridConfigError, MultiResolutionGrid
from assembly_line_nav.localization.scan_geometry import ScanProjector
from assembly_line_nav.localization.scan_matcher_config import read_config
from assembly_line_nav.localization.scan_matching import (
    MODE_LOCALIZATION,
    ScanLocalizer,
    se2_compose,
    se2_inverse,
)
from assembly_line_nav.localization.stamped_history import StampedHistory
from assembly_line_nav.localization.startup_files import load_saved_map, load_world
from assembly_line_nav.localization.velocity_filter import VelocityFilter
from assembly_line_nav.msg import LineEdges
from assembly_line_nav.ros.conversions import (
    TF_ERRORS,
    diagnostic_array,
    line_of_edges,
    rotation_of,
    yaw_of,
)
from assembly_line_nav.ros.node import node_main, set_realtime_priority
from assembly_line_nav.ros.odometry_pose import OdometryBytesError, planar_odometry
from assembly_line_nav.ros.params import ConfigError, ParamReader, exit_on_config_error
from assembly_line_nav.ros.robot_description import load_geometry
from assembly_line_nav.ros.scheduling import read_realtime_priority
from assembly_line_nav.ros.selective_tf import SelectiveTransformListener

#: Scanner mounts looked up and cached at most (a stream of new frame ids is refused).
MAX_LASER_FRAMES = 8
#: bytes rospy reads from a scan's socket at a time: many scans (541 beams: 4.4 KB), rospy's
#: default (2 ** 20 had every read allocate and free a megabyte: ~50 us a scan).
SCAN_BUFF_SIZE = 2 ** 16
#: s wall, the node's one timer (map publication); diagnostics every DIAGNOSTICS_TICKS (1 Hz).
TIMER_PERIOD_S = 0.1
DIAGNOSTICS_TICKS = 10
#: CPU parts under ``lock`` (scan_callback: whole scan callbacks; map_inline: the first map
#: update, run in a scan callback) and under ``map_lock``.
CPU_PARTS = ('projection', 'match', 'publish', 'scan_callback', 'map_inline', 'tf_callback',
             'diagnostics')
MAP_CPU_PARTS = ('map_update', 'map_timer')
#: s, the map worker rebuilds the matcher's view of the map at least this often while updates
#: keep it busy.
MAX_STALE_S = 1.0
#: s and messages of ``~odom_topic`` kept (as the tf buffer's 10 s; 100 Hz odometry at most).
ODOM_HISTORY_S = 10.0
ODOM_HISTORY_ITEMS = 1000


def transform_to_matrix(tf):
    """4x4 homogeneous matrix of a geometry_msgs/TransformStamped."""
    m = np.eye(4)
    m[:3, :3] = rotation_of(tf.transform.rotation)
    t = tf.transform.translation
    m[:3, 3] = (t.x, t.y, t.z)
    return m


def build_grid(cfg):
    """The MultiResolutionGrid of the configuration: the saved map in localization mode, an
    empty grid in mapping mode; ConfigError naming the parameter."""
    shape = cfg.grid_shape
    try:
        if cfg.mode == MODE_LOCALIZATION:
            loaded = load_saved_map('map_file', cfg.map_file)
            rows, cols = loaded.prob.shape
            grid = MultiResolutionGrid(loaded.origin[:2],
                                       (cols * loaded.resolution, rows * loaded.resolution),
                                       loaded.resolution, shape.levels, cfg.grid_model,
                                       shape.smoothing_sigma_cells, shape.analysis_sigma_cells)
            grid.set_finest_probabilities(loaded.prob, loaded.unknown)
            return grid
        return MultiResolutionGrid(shape.origin_xy, shape.size_xy, shape.resolution_m,
                                   shape.levels, cfg.grid_model, shape.smoothing_sigma_cells,
                                   shape.analysis_sigma_cells)
    except GridConfigError as exc:
        raise ConfigError(f'~map: {exc}') from None


#: Row-major index in a 6x6 ROS covariance of each (x, y, yaw) pair, and its fixed diagonal.
_COV_INDEX = tuple(6 * PLANAR_INDICES[i] + PLANAR_INDICES[j] for i in range(3) for j in range(3))
_COV_TEMPLATE = tuple(planar_covariance_6x6(np.zeros((3, 3))))


def covariance_36(cov3):
    """se2.planar_covariance_6x6 of a 3x3 covariance, without numpy (per published message)."""
    out = list(_COV_TEMPLATE)
    for k, v in zip(_COV_INDEX, np.reshape(cov3, 9).tolist()):
        out[k] = v
    return out


def saved_map_of(log_odds):
    """(probabilities, unknown mask) of a copy of the finest level's log-odds."""
    lo = log_odds.astype(float)
    return 1.0 / (1.0 + np.exp(-lo)), np.abs(lo) < 1e-3


class ScanMatcherNode:
    def __init__(self, cfg):
        self.cfg = cfg
        # the robot stood at initial_pose then: the start (before the map loads), or
        # ~start_after_s
        self.start_stamp = max(rospy.get_time(), cfg.start_after_s)
        self.mode = cfg.mode
        geometry = load_geometry()
        self.footprint = geometry.footprint_polygon(cfg.footprint_margin_m)
        world = load_world('world_file', cfg.world_file) if cfg.world_file else None
        self.map_line_width = world.line.width if world is not None else None
        zones = (world.line,) if world is not None else ()
        self.grid = build_grid(cfg)
        self.core = ScanLocalizer(self.grid, VelocityFilter(**cfg.velocity_filter), self.mode,
                                  cfg.matcher, zones, cfg.map_update, cfg.recovery)
        self.tf_timeout = rospy.Duration(cfg.tf_timeout_s)
        self.init_state(len(cfg.scan_topics))
        self.init_ros(cfg.scan_topics)
        rospy.loginfo('scan_matcher up: mode %s, %d scanners, map %dx%d cells of %.3f m, '
                      '%d levels', self.mode, len(cfg.scan_topics), self.grid.finest.shape[1],
                      self.grid.finest.shape[0], self.grid.resolution, len(self.grid.levels))

    def init_state(self, n_scanners):
        self.lock = threading.Lock()           # matcher state (see the module docstring)
        self.map_lock = threading.Lock()       # the grid's log-odds and map bookkeeping
        self.laser_tf = {}
        self.pending = [None] * n_scanners
        self.first_pending_wall = None
        self.counters = dict(scans=0, invalid_scans=0, tf_failures=0, matches=0, failed=0,
                             poor=0, searches=0, recoveries=0, tracked=0, retracked=0,
                             too_early=0, degenerate=0,
                             map_updates_dropped=0, self_filtered=0, rejected_line=0,
                             rejected_free=0, map_odom_failures=0, line_updates=0,
                             odom_messages=0, odom_refused=0)
        self.match_times = []
        self.cpu = dict.fromkeys(CPU_PARTS, 0.0)          # s thread CPU, under lock
        self.map_cpu = dict.fromkeys(MAP_CPU_PARTS, 0.0)  # s thread CPU, under map_lock
        self.last_result = None
        self.last_tf_stamp = None
        self.last_map_odom = None
        self.odom_memo = None                  # ((secs, nsecs), odom -> base): odom_base
        # ~odom_topic's poses (x, y, yaw) by stamp (s), under lock
        self.odom_history = StampedHistory(ODOM_HISTORY_S, ODOM_HISTORY_ITEMS)
        self.pending_tf = []
        self.map_jobs = queue.Queue(maxsize=4)
        self.first_map_done = False            # under lock
        self.map_updates = 0                   # under map_lock, like the two below
        self.update_times = []
        self.map_dirty = self.mode == MODE_LOCALIZATION
        self.last_map_pub = -1e9

    def init_ros(self, topics):
        self.tf_buffer = tf2_ros.Buffer(rospy.Duration(10.0))
        # only odom -> base_frame from /tf (and the mounts from /tf_static): see selective_tf
        # (its own map -> odom never comes back to it: ignore_own_publications); with
        # ~odom_topic, /tf_static alone
        odom_topic = self.cfg.odom_topic
        self.tf_listener = SelectiveTransformListener(
            self.tf_buffer, [] if odom_topic else [self.cfg.base_frame],
            on_transform=self.on_odom_transform, ignore_own_publications=True,
            dynamic=not odom_topic)
        if odom_topic:
            rospy.Subscriber(odom_topic, rospy.AnyMsg, self.on_odom_message, queue_size=100,
                             tcp_nodelay=True)
        self.tf_broadcaster = tf2_ros.TransformBroadcaster()
        self.map_odom_msg = TransformStamped()                # refilled by publish_map_odom()
        self.map_odom_msg.header.frame_id = self.cfg.map_frame
        self.map_odom_msg.child_frame_id = self.cfg.odom_frame
        self.map_odom_msg.transform.rotation.w = 1.0
        self.pose_pub = rospy.Publisher('~pose', PoseWithCovarianceStamped, queue_size=10)
        self.vel_pub = rospy.Publisher('~velocity', TwistWithCovarianceStamped, queue_size=10)
        self.pose_msg = PoseWithCovarianceStamped()          # refilled by publish()
        self.pose_msg.header.frame_id = self.cfg.map_frame
        self.vel_msg = TwistWithCovarianceStamped()
        self.vel_msg.header.frame_id = self.cfg.base_frame
        self.degenerate_pub = rospy.Publisher('~degenerate', Bool, queue_size=10, latch=True)
        self.last_degenerate = None             # the last value published on ~degenerate
        self.map_pub = rospy.Publisher('~map', OccupancyGrid, queue_size=1, latch=True)
        self.diag_pub = rospy.Publisher('/diagnostics', DiagnosticArray, queue_size=10)
        for k, topic in enumerate(topics):
            # numpy_msg: ranges arrive as one float32 array, not a tuple of 541 floats
            rospy.Subscriber(topic, numpy_msg(LaserScan), self.on_scan, callback_args=k,
                             queue_size=2, buff_size=SCAN_BUFF_SIZE, tcp_nodelay=True)
        rospy.Subscriber('initialpose', PoseWithCovarianceStamped, self.on_initial_pose,
                         queue_size=1)
        if self.cfg.line_edges_topic:
            rospy.Subscriber(self.cfg.line_edges_topic, LineEdges, self.on_line_edges,
                             queue_size=1)
        rospy.Service('~save_map', Trigger, self.on_save_map)
        self.worker = threading.Thread(target=self.map_worker, daemon=True)
        self.worker.start()
        # one timer thread on the wall clock (a rospy.Timer wakes on every /clock under sim
        # time, 50 times a second): the map every tick, diagnostics every DIAGNOSTICS_TICKS
        self.ticks = 0
        threading.Thread(target=self.timer_loop, daemon=True).start()
        rospy.on_shutdown(self.on_shutdown)

    # -- inputs ------------------------------------------------------------------------------
    def count(self, key, n=1):
        with self.lock:
            self.counters[key] += n

    def projector(self, frame, stamp):
        """The scan_geometry.ScanProjector of the mount base_frame <- frame: a fixed mount,
        looked up once per frame (the scan callbacks only; a race between them looks one mount
        up twice), with its beam directions and self-filter kept."""
        projector = self.laser_tf.get(frame)
        if projector is None:
            if len(self.laser_tf) >= MAX_LASER_FRAMES:
                raise tf2_ros.LookupException(f'more than {MAX_LASER_FRAMES} scanner frames')
            tf = self.tf_buffer.lookup_transform(self.cfg.base_frame, frame, stamp,
                                                 self.tf_timeout)
            projector = self.laser_tf[frame] = ScanProjector(transform_to_matrix(tf),
                                                             self.footprint)
        return projector

    def project(self, msg, index):
        """The scan in base_frame (scan_geometry.ProjectedScan), or None if it is refused."""
        if (len(msg.ranges) < 2 or not math.isfinite(msg.angle_increment)
                or msg.angle_increment == 0 or not msg.range_max > 0):
            self.count('invalid_scans')
            rospy.logwarn_throttle(5.0, f'scan {index} from {msg.header.frame_id!r} is '
                                   'malformed (beams, increment or range_max): skipped')
            return None
        try:
            projector = self.projector(msg.header.frame_id, msg.header.stamp)
        except TF_ERRORS as exc:
            self.count('tf_failures')
            rospy.logwarn_throttle(5.0, f'no tf {self.cfg.base_frame} <- '
                                   f'{msg.header.frame_id}: {exc}')
            return None
        return projector.project(msg.ranges, msg.angle_min, msg.angle_increment,
                                 max(self.cfg.range_min_m, msg.range_min), msg.range_max,
                                 msg.header.stamp.to_sec())

    def on_scan(self, msg, index):
        start = time.thread_time()
        if msg.header.stamp.to_sec() < self.cfg.start_after_s:
            with self.lock:
                self.counters['scans'] += 1
                self.counters['too_early'] += 1
            return
        scan = self.project(msg, index)
        projected = time.thread_time()
        with self.lock:
            self.counters['scans'] += 1
            self.cpu['projection'] += projected - start
            if scan is not None:
                self.take_scan(scan, index)
            self.cpu['scan_callback'] += time.thread_time() - start

    def take_scan(self, scan, index):
        """Queue a projected scan; match when every scanner has one (under self.lock)."""
        self.counters['self_filtered'] += scan.rejected_self
        if self.pending[index] is not None:
            # a second scan from this scanner before the others: match what is pending
            self.match(self.take_pending())
        self.pending[index] = scan
        if self.first_pending_wall is None:
            self.first_pending_wall = time.monotonic()
        ready = all(p is not None for p in self.pending)
        waited = time.monotonic() - self.first_pending_wall > self.cfg.scan_wait_s
        if ready or waited:
            self.match(self.take_pending())

    def take_pending(self):
        scans = [p for p in self.pending if p is not None]
        self.pending = [None] * len(self.pending)
        self.first_pending_wall = None
        return scans

    def on_line_edges(self, msg):
        """The learnt edges replace the rejected line (grown by their uncertainty)."""
        try:
            line = line_of_edges(msg, self.map_line_width, self.cfg.line_edges_sigmas)
        except ValueError as exc:
            rospy.logwarn_throttle(5.0, f'scan_matcher: line edges ignored: {exc}')
            return
        self.core.zones = (line,)       # one assignment: the scan callback reads it per match
        self.counters['line_updates'] += 1

    def on_initial_pose(self, msg):
        if msg.header.frame_id and msg.header.frame_id.lstrip('/') != self.cfg.map_frame:
            rospy.logerr(f'initialpose must be in {self.cfg.map_frame}, got '
                         f'{msg.header.frame_id!r}: ignored')
            return
        p = msg.pose.pose
        pose = np.array([p.position.x, p.position.y, yaw_of(p.orientation)])
        if not np.all(np.isfinite(pose)):
            rospy.logerr('initialpose is not finite: ignored')
            return
        stamp = msg.header.stamp.to_sec() or rospy.get_time()
        # a pose set before the first scan: the first match starts from it (not initial_pose);
        # map -> odom follows it, so that the odometry's prior agrees until the next match
        with self.lock:
            ob = self.odom_base_near(stamp)         # (the odometry's history is under lock)
            self.core.set_pose(pose, stamp, initialpose=True)
            self.last_map_odom = None if ob is None else se2_compose(pose, se2_inverse(ob))
        rospy.loginfo('scan_matcher: pose set to (%.3f, %.3f, %.3f)', *pose)

    # -- matching (under self.lock) ---------------------------------------------------------------
    def match(self, scans):
        stamp = max(s.stamp for s in scans)
        if not self.core.initialised:
            self.core.set_pose(self.startup_pose(stamp), stamp)
        if self.core.stamp is not None and stamp < self.core.stamp:
            return            # older than the last match (time jumped back or a late scan)
        prior = self.odom_prior(stamp)
        start = time.thread_time()
        out = self.core.process(scans, stamp, odom_prior=prior)
        elapsed = time.thread_time() - start
        self.match_times.append(elapsed)
        del self.match_times[:-500]
        self.cpu['match'] += elapsed
        r = out.result
        self.last_result = r
        self.counters['matches' if r.ok else 'failed'] += 1
        self.counters['degenerate'] += int(r.degenerate)
        self.counters['poor'] += int(r.poor)
        self.counters['searches'] = self.core.searches
        self.counters['recoveries'] = self.core.recoveries
        self.counters['tracked'] = self.core.tracked
        self.counters['retracked'] = self.core.retracked
        if r.recovered:
            rospy.loginfo(f'scan matcher: {r.message}')
        self.counters['rejected_line'] += r.n_rejected_line
        self.counters['rejected_free'] += r.n_rejected_free
        if not r.ok:
            rospy.logwarn_throttle(2.0, f'scan match failed: {r.message}; keeping the prior')
        elif r.poor:
            rospy.logwarn_throttle(2.0, f'scan matcher: {r.message}; covariance inflated')
        if out.map_job is not None:
            self.hand_over_map_job(out.map_job)
        start = time.thread_time()
        self.publish(out, rospy.Time.from_sec(stamp))
        self.cpu['publish'] += time.thread_time() - start

    def startup_pose(self, stamp):
        """``initial_pose`` moved on by the odometry from the start to ``stamp`` (and map -> odom
        set from it), or ``initial_pose`` itself if tf lacks odom -> base_frame at either."""
        start = self.odom_base(rospy.Time.from_sec(self.start_stamp))
        now = self.odom_base_near(stamp)
        if start is None or now is None:
            rospy.loginfo('scan_matcher: no odometry since the start; the first scan starts '
                          'from initial_pose')
            return np.array(self.cfg.initial_pose, dtype=float)
        self.last_map_odom = se2_compose(self.cfg.initial_pose, se2_inverse(start))
        return se2_compose(self.last_map_odom, now)

    def hand_over_map_job(self, job):
        """The first map update here, before the next match; later ones to the worker (never
        waits for it: a job that finds the queue full is dropped and counted)."""
        if not self.first_map_done:
            start = time.thread_time()
            with self.map_lock:
                self.grid.update(job.origins, job.endpoints, job.origin_index)
                self.map_updates += 1
                self.map_dirty = True
                elapsed = time.thread_time() - start
                self.map_cpu['map_update'] += elapsed
            self.cpu['map_inline'] += elapsed
            self.first_map_done = True
            return
        try:
            self.map_jobs.put_nowait(job)
        except queue.Full:
            self.counters['map_updates_dropped'] += 1

    def publish(self, out, stamp):
        """~pose, ~velocity, ~degenerate on change, map -> odom. The two messages are built
        once and refilled (rospy serializes a message in publish(), nothing keeps it)."""
        r = out.result
        pose = self.pose_msg
        pose.header.stamp = stamp
        p = pose.pose.pose
        p.position.x, p.position.y = float(r.pose[0]), float(r.pose[1])
        p.orientation.z, p.orientation.w = quaternion_from_yaw(float(r.pose[2]))[2:]
        pose.pose.covariance = covariance_36(r.covariance)
        self.pose_pub.publish(pose)
        vel = self.vel_msg
        vel.header.stamp = (stamp if out.velocity_stamp is None
                            else rospy.Time.from_sec(out.velocity_stamp))
        t = vel.twist.twist
        t.linear.x, t.linear.y, t.angular.z = (float(v) for v in out.velocity)
        vel.twist.covariance = covariance_36(out.velocity_covariance)
        self.vel_pub.publish(vel)
        if r.degenerate != self.last_degenerate:
            self.degenerate_pub.publish(Bool(data=r.degenerate))
            self.last_degenerate = r.degenerate
        if self.cfg.publish_tf and r.ok:
            self.pending_tf.append((stamp, r.pose.copy()))
            self.flush_map_odom()

    def odom_base(self, stamp):
        """odom -> base_frame at ``stamp`` as (x, y, yaw), or None if tf (or ``~odom_topic``)
        does not have it yet (never blocks: the odometry may lag behind the scans); the newest
        for ``rospy.Time(0)``. The last one found is kept: the prior of a match and its
        map -> odom ask for the same stamp (the caller must not modify the array)."""
        key = (stamp.secs, stamp.nsecs)
        memo = self.odom_memo
        if memo is not None and memo[0] == key:
            return memo[1]
        newest = key == (0, 0)            # rospy.Time(0): never kept
        ob = (self.odom_base_from_topic(stamp, newest) if self.cfg.odom_topic
              else self.odom_base_from_tf(stamp))
        if ob is not None and not newest:
            self.odom_memo = (key, ob)
        return ob

    def odom_base_from_topic(self, stamp, newest):
        history = self.odom_history
        return history.newest() if newest else history.interpolated(stamp.to_sec(),
                                                                     interpolate_pose)

    def odom_base_from_tf(self, stamp):
        try:
            # the core lookup (raises as lookup_transform does; that one first asks
            # can_transform, which a lookup that never waits need not)
            tf = self.tf_buffer.lookup_transform_core(self.cfg.odom_frame, self.cfg.base_frame,
                                                      stamp)
        except TF_ERRORS:
            return None
        t = tf.transform
        return np.array([t.translation.x, t.translation.y, yaw_of(t.rotation)])

    def odom_base_near(self, stamp):
        """odom -> base_frame at ``stamp`` (s), else the newest (the odometry lags the scans),
        else None."""
        ob = self.odom_base(rospy.Time.from_sec(stamp))
        return self.odom_base(rospy.Time(0)) if ob is None else ob

    def odom_prior(self, stamp):
        """The pose the odometry predicts at ``stamp`` with the last map -> odom, or None."""
        if self.last_map_odom is None:
            return None
        ob = self.odom_base_near(stamp)
        return None if ob is None else se2_compose(self.last_map_odom, ob)

    def on_odom_message(self, msg):
        """A serialized nav_msgs/Odometry of ``~odom_topic`` (its thread): its pose kept, then
        the pending map -> odom flushed as for a transform. One in other frames, truncated or
        not finite is counted and dropped."""
        try:
            t, frame, child, x, y, yaw = planar_odometry(msg._buff)
        except OdometryBytesError as exc:
            self.refuse_odom(f'{self.cfg.odom_topic}: {exc}')
            return
        if frame.lstrip('/') != self.cfg.odom_frame or child.lstrip('/') != self.cfg.base_frame:
            self.refuse_odom(f'{self.cfg.odom_topic} is {frame!r} -> {child!r}, expected '
                             f'{self.cfg.odom_frame!r} -> {self.cfg.base_frame!r}')
            return
        with self.lock:
            self.odom_history.add(t, np.array([x, y, yaw]))
            self.counters['odom_messages'] += 1
        self.on_odom_transform()

    def refuse_odom(self, why):
        self.count('odom_refused')
        rospy.logwarn_throttle(5.0, f'scan_matcher: {why}: dropped')

    def on_odom_transform(self):
        """odom -> base_frame arrived (tf thread): publish the map -> odom waiting for it.
        Nothing pending (the usual case: a match publishes its own as soon as tf has its odom)
        returns at once, unlocked and untimed (a thread CPU clock read is a system call, a few
        microseconds, twice per odometry message otherwise): a scan callback that appends after
        this read finds the transform that called it already in the buffer."""
        if not self.pending_tf:
            return
        start = time.thread_time()
        with self.lock:
            if self.pending_tf:
                self.flush_map_odom()
            self.cpu['tf_callback'] += time.thread_time() - start

    def timer_loop(self):
        """:meth:`on_timer` every TIMER_PERIOD_S of wall time until shutdown (a late tick does
        not bring a burst of them)."""
        due = time.monotonic()
        while not rospy.is_shutdown():
            due = max(due + TIMER_PERIOD_S, time.monotonic())
            time.sleep(max(0.0, due - time.monotonic()))
            try:
                self.on_timer()
            except rospy.ROSException:
                if not rospy.is_shutdown():
                    raise
                return                  # a publisher closed under the shutdown

    def on_timer(self):
        self.ticks += 1
        self.on_map_timer()
        if self.ticks % DIAGNOSTICS_TICKS == 0:
            self.publish_diagnostics()

    def flush_map_odom(self):
        """Publish map -> odom for every matched pose whose odom -> base is now in tf."""
        keep = []
        newest = self.pending_tf[-1][0] if self.pending_tf else None
        for stamp, pose in self.pending_tf:
            ob = self.odom_base(stamp)
            if ob is not None:
                self.publish_map_odom(pose, stamp, ob)
            elif (newest - stamp).to_sec() < 1.0:
                keep.append((stamp, pose))
            else:
                self.counters['map_odom_failures'] += 1
                rospy.logwarn_throttle(5.0, f'no {self.cfg.odom_frame} -> {self.cfg.base_frame} '
                                       'within 1 s of a scan stamp: map -> odom not published '
                                       'for it')
        self.pending_tf = keep

    def publish_map_odom(self, pose, stamp, odom_base):
        if self.last_tf_stamp is not None and stamp <= self.last_tf_stamp:
            return            # tf2 refuses a second transform at the same stamp
        self.last_tf_stamp = stamp
        map_odom = se2_compose(pose, se2_inverse(odom_base))      # REP 105
        self.last_map_odom = map_odom
        msg = self.map_odom_msg            # refilled (serialized in sendTransform)
        msg.header.stamp = stamp
        x, y, yaw = map_odom.tolist()
        msg.transform.translation.x, msg.transform.translation.y = x, y
        q = msg.transform.rotation
        q.z, q.w = quaternion_from_yaw(yaw)[2:]
        self.tf_broadcaster.sendTransform(msg)

    # -- map (under self.map_lock) -----------------------------------------------------------------
    def map_worker(self):
        """Each job's rays into the log-odds as it comes; the snapshots the matcher reads
        rebuilt once the queued jobs are in (at least every MAX_STALE_S while they keep
        coming), and at most every ``~map_update/refresh_period_s``."""
        period = self.cfg.map_update.refresh_period_s
        stale_since = None                   # monotonic s of the first update not refreshed
        while not rospy.is_shutdown():
            wait = 0.5 if stale_since is None else max(0.0, stale_since + period
                                                       - time.monotonic())
            try:
                job = self.map_jobs.get(timeout=wait) if wait > 0 else self.map_jobs.get_nowait()
            except queue.Empty:
                job = None
            with self.map_lock:
                start = time.thread_time()
                if job is not None:
                    self.grid.update(job.origins, job.endpoints, job.origin_index, refresh=False)
                    self.map_updates += 1
                    self.map_dirty = True
                    stale_since = time.monotonic() if stale_since is None else stale_since
                stale = None if stale_since is None else time.monotonic() - stale_since
                if stale is not None and stale >= period and (self.map_jobs.empty()
                                                              or stale >= MAX_STALE_S):
                    self.grid.refresh()
                    stale_since = None
                elapsed = time.thread_time() - start
                if job is not None or elapsed > 1e-3:
                    self.update_times.append(elapsed)
                    del self.update_times[:-200]
                self.map_cpu['map_update'] += elapsed

    def on_map_timer(self):
        start = time.thread_time()
        now = time.monotonic()
        with self.map_lock:
            # a message of the whole grid is built only for a subscriber (the map stays dirty
            # until one connects): tens of ms every period in mapping mode otherwise
            due = (self.map_dirty and now - self.last_map_pub >= self.cfg.map_publish_period_s
                   and self.map_pub.get_num_connections() > 0)
            if due:
                self.map_dirty = False
                self.last_map_pub = now
                data = self.grid.occupancy_values(0)
        if due:
            self.map_pub.publish(self.occupancy_msg(data))
        with self.map_lock:
            self.map_cpu['map_timer'] += time.thread_time() - start

    def occupancy_msg(self, data):
        level = self.grid.finest          # geometry only: fixed at start-up
        msg = OccupancyGrid()
        msg.header.stamp = rospy.Time.now()
        msg.header.frame_id = self.cfg.map_frame
        msg.info.resolution = level.resolution
        msg.info.height, msg.info.width = level.shape
        msg.info.origin.position.x, msg.info.origin.position.y = level.origin
        msg.info.origin.orientation.w = 1.0
        msg.data = data.reshape(-1).tolist()
        return msg

    def on_save_map(self, _req):
        level = self.grid.finest
        with self.map_lock:
            log_odds = level.log_odds.copy()     # the worker writes it in place
        prob, unknown = saved_map_of(log_odds)
        path = self.cfg.save_map_path
        try:
            os.makedirs(os.path.dirname(path) or '.', exist_ok=True)
            save_map(path, prob, unknown, level.resolution, level.origin)
        except OSError as exc:
            return TriggerResponse(success=False, message=f'cannot write {path}: {exc}')
        rospy.loginfo('map saved to %s', path)
        return TriggerResponse(success=True, message=path)

    # -- health ------------------------------------------------------------------------------------
    def cpu_per_pair(self):
        """{part: ms of thread CPU per matched pair of scans} over the run so far, copied under
        each lock in turn; ``scan_other`` is the scan callbacks beyond projection, match,
        publishing and the first map update."""
        with self.lock:
            cpu = dict(self.cpu)
            pairs = self.counters['matches'] + self.counters['failed']
        with self.map_lock:
            cpu.update(self.map_cpu)
        cpu['scan_other'] = (cpu.pop('scan_callback') - cpu['projection'] - cpu['match']
                             - cpu['publish'] - cpu.pop('map_inline'))
        order = ('projection', 'match', 'publish', 'scan_other', 'map_update', 'map_timer',
                 'tf_callback', 'diagnostics')
        return {k: 1e3 * cpu[k] / max(pairs, 1) for k in order}

    def health_values(self):
        """(last result, diagnostic values) copied under each lock in turn (never holding
        ``lock`` while waiting for a map update)."""
        with self.lock:
            r = self.last_result
            values = dict(self.counters)
            match_times = list(self.match_times)
        with self.map_lock:
            values['map_updates'] = self.map_updates
            update_times = list(self.update_times)
        for name, samples in (('match', match_times), ('map_update', update_times)):
            if samples:
                values[f'{name}_median_ms'] = f'{1e3 * float(np.median(samples)):.2f}'
                values[f'{name}_p95_ms'] = f'{1e3 * float(np.percentile(samples, 95)):.2f}'
        for part, ms in self.cpu_per_pair().items():
            values[f'cpu_{part}_ms_per_pair'] = f'{ms:.3f}'
        if r is not None:
            values.update(matched_points=r.n_matched, points=r.n_points,
                          iterations=r.iterations, residual_rms=f'{r.residual_rms:.3f}',
                          inlier_ratio=f'{r.inlier_ratio:.3f}')
        return r, values

    def publish_diagnostics(self):
        start = time.thread_time()
        r, values = self.health_values()
        if r is None:
            level, message = DiagnosticStatus.WARN, 'no scans matched yet'
        elif not r.ok:
            level, message = DiagnosticStatus.ERROR, f'match failed: {r.message}'
        elif r.poor:
            level, message = DiagnosticStatus.WARN, r.message
        elif r.degenerate:
            level, message = DiagnosticStatus.WARN, 'degenerate scan geometry'
        else:
            level, message = DiagnosticStatus.OK, f'tracking ({self.mode})'
        self.diag_pub.publish(diagnostic_array('scan_matcher', 'base_lasers', level, message,
                                               values, rospy.Time.now()))
        with self.lock:
            self.cpu['diagnostics'] += time.thread_time() - start

    def on_shutdown(self):
        with self.lock:
            matches, failed = self.counters['matches'], self.counters['failed']
        cpu = ' '.join(f'{part}={ms:.3f}' for part, ms in self.cpu_per_pair().items())
        rospy.loginfo('scan_matcher: %d matches, %d failed; cpu ms per pair (thread time): %s',
                      matches, failed, cpu)


@node_main
def main():
    rospy.init_node('scan_matcher')
    try:
        params = ParamReader.from_ros()
        priority = read_realtime_priority(params)
        cfg = read_config(params)
    except ConfigError as exc:
        exit_on_config_error(exc)
    set_realtime_priority(priority)
    # under /use_sim_time the clock reads 0 until /clock arrives; wait on the wall clock (a
    # ROS-time sleep would block for as long as a simulation holds its clock at start-up)
    while not rospy.is_shutdown() and rospy.get_time() == 0.0:
        time.sleep(0.01)
    try:
        ScanMatcherNode(cfg)
    except (ConfigError, GeometryError) as exc:
        exit_on_config_error(exc)
    rospy.spin()
