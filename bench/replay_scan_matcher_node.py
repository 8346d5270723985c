#!/usr/bin/env python3
"""The scan_matcher node's own code on a recorded bag, off ROS: its outputs, deterministic.

    bench/replay_scan_matcher_node.py [--bag B] [--out run.npz] [--compare base.npz]
                                      [--profile] [--repeat N]

The bag of bench/bench_scan_matcher_node.py (its cached recording unless ``--bag``) is read in
order of receive time and fed to the node class of nodes/scan_matcher.py as rospy would: the
/tf_static mounts and the odom -> base_footprint of /tf into its tf2 buffer (then its tf
callback, as ros.selective_tf calls it), each scan to its scan callback (ranges as a float32
array, as numpy_msg delivers them). Its publishers and tf broadcaster are stand-ins that keep
what the node publishes: ~pose and ~velocity (stamp, values, the 36 covariance entries),
~degenerate and map -> odom. Unlike a live run, no scan is ever late or dropped, so two versions
of the code give the same pairs of scans and their outputs can be compared number by number:
``--out`` saves them (npz), ``--compare`` prints the largest differences from a saved run
(exit status 1 if a count or a value differs by more than ``--tolerance``).

The node is configured as bench/matcher_replay.launch does (config/scan_matcher.yaml, the saved
hall map, the hall's world file, the scenario's start pose, the URDF in the tree); rospy's clock
is the wall clock, as under ``--wall-clock`` of the node bench (the start-up pose is then
initial_pose itself). ``--profile`` prints cProfile's largest functions over the scan and tf
callbacks; the node's own CPU parts (thread time per pair) are printed either way.
"""
import argparse
import cProfile
import glob
import io
import math
import os
import pstats
import sys
import time

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SCAN_TOPICS = ('/base_laser_front/scan', '/base_laser_rear/scan')
CACHE_GLOB = os.path.expanduser('~/.cache/assembly_line_nav/bench/matcher_loop-*.bag')


class Recorder:
    """A publisher's stand-in: keeps ``extract(msg)`` of every message published."""

    def __init__(self, extract):
        self.extract = extract
        self.rows = []

    def publish(self, msg):
        """Keep the message's values now (the node refills its messages)."""
        self.rows.append(self.extract(msg))

    def sendTransform(self, msg):     # noqa: N802 (tf2_ros.TransformBroadcaster's name)
        """As :meth:`publish` (the tf broadcaster's stand-in)."""
        self.publish(msg)

    def get_num_connections(self):
        """No subscribers (the map is never built)."""
        return 0


def pose_row(msg):
    """(stamp, x, y, qz, qw, 36 covariance entries) of a PoseWithCovarianceStamped."""
    p = msg.pose.pose
    return ([msg.header.stamp.to_sec(), p.position.x, p.position.y, p.orientation.z,
             p.orientation.w] + list(msg.pose.covariance))


def velocity_row(msg):
    """(stamp, vx, vy, wz, 36 covariance entries) of a TwistWithCovarianceStamped."""
    t = msg.twist.twist
    return ([msg.header.stamp.to_sec(), t.linear.x, t.linear.y, t.angular.z]
            + list(msg.twist.covariance))


def transform_row(msg):
    """(stamp, x, y, qz, qw) of a TransformStamped."""
    t = msg.transform
    return [msg.header.stamp.to_sec(), t.translation.x, t.translation.y, t.rotation.z,
            t.rotation.w]


def make_node_class():
    """The node class of nodes/scan_matcher.py with its ROS side replaced by stand-ins."""
    import rospy
    import tf2_ros
    from geometry_msgs.msg import (
        PoseWithCovarianceStamped,
        TransformStamped,
        TwistWithCovarianceStamped,
    )

    from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
    from assembly_line_nav.nodes import scan_matcher as node_module

    node_module.load_geometry = lambda: load_urdf(default_urdf_path())

    class ReplayNode(node_module.ScanMatcherNode):
        """The node without a master: stand-in publishers, a tf2 buffer fed by the caller."""

        def init_ros(self, topics):
            self.tf_buffer = tf2_ros.Buffer(rospy.Duration(10.0), debug=False)
            self.tf_broadcaster = Recorder(transform_row)
            self.map_odom_msg = TransformStamped()
            self.map_odom_msg.header.frame_id = self.cfg.map_frame
            self.map_odom_msg.child_frame_id = self.cfg.odom_frame
            self.map_odom_msg.transform.rotation.w = 1.0
            self.pose_pub = Recorder(pose_row)
            self.vel_pub = Recorder(velocity_row)
            self.pose_msg = PoseWithCovarianceStamped()
            self.pose_msg.header.frame_id = self.cfg.map_frame
            self.vel_msg = TwistWithCovarianceStamped()
            self.vel_msg.header.frame_id = self.cfg.base_frame
            self.degenerate_pub = Recorder(lambda m: [float(m.data)])
            self.last_degenerate = None
            self.map_pub = Recorder(lambda m: [])
            self.diag_pub = Recorder(lambda m: [])
            self.ticks = 0

    return ReplayNode


def node_config(initial_pose=None):
    """The node's ScanMatcherConfig as bench/matcher_replay.launch sets it."""
    from assembly_line_nav.localization.scan_matcher_config import read_config
    from assembly_line_nav.ros.params import ParamReader
    with open(os.path.join(ROOT, 'config', 'scan_matcher.yaml'), encoding='utf-8') as f:
        params = yaml.safe_load(f)
    if initial_pose is None:
        with open(os.path.join(ROOT, 'config', 'scenarios', 'matcher_loop.yaml'),
                  encoding='utf-8') as f:
            x, y, yaw_deg = yaml.safe_load(f)['line_sim']['start_pose']
        initial_pose = (float(x), float(y), math.radians(float(yaw_deg)))
    params.update(mode='localization',
                  map_file=os.path.join(ROOT, 'maps', 'assembly_hall.yaml'),
                  world_file=os.path.join(ROOT, 'config', 'worlds', 'assembly_hall.yaml'),
                  initial_pose=[float(v) for v in initial_pose],
                  save_map_path='/tmp/replay_scan_matcher_node/map.yaml')
    return read_config(ParamReader(params))


def read_bag(path):
    """[(kind, payload)]: ('static', transforms) of /tf_static first (latched: the node has
    them before the playback), then in receive order ('tf', the odom -> base_footprint
    transforms of a /tf message) and ('scan', (LaserScan with float32 ranges, index)), each
    deserialized by the real message classes."""
    import rosbag
    from rospy.numpy_msg import numpy_msg
    from sensor_msgs.msg import LaserScan
    from tf2_msgs.msg import TFMessage
    static, events = [], []
    with rosbag.Bag(path) as bag:
        for topic, raw, _t in bag.read_messages(topics=list(SCAN_TOPICS)
                                                + ['/tf', '/tf_static'], raw=True):
            data = raw[1]
            if topic in ('/tf', '/tf_static'):
                msg = TFMessage().deserialize(data)
                if topic == '/tf_static':
                    static.append(('static', list(msg.transforms)))
                    continue
                wanted = [x for x in msg.transforms
                          if x.child_frame_id.lstrip('/') == 'base_footprint']
                if wanted:
                    events.append(('tf', wanted))
            else:
                msg = numpy_msg(LaserScan)().deserialize(data)
                events.append(('scan', (msg, SCAN_TOPICS.index(topic))))
    return static + events


def replay(node, events):
    """Feed ``events`` to ``node`` as its subscribers would; returns the wall time (s)."""
    start = time.perf_counter()
    for kind, payload in events:
        if kind == 'static':
            for t in payload:
                node.tf_buffer.set_transform_static(t, 'replay')
        elif kind == 'tf':
            for t in payload:
                node.tf_buffer.set_transform(t, 'replay')
            node.on_odom_transform()
        else:
            node.on_scan(*payload)
    return time.perf_counter() - start


def outputs(node):
    """{name: array} of what the node published."""
    return {name: np.array(rec.rows, dtype=float) for name, rec in (
        ('pose', node.pose_pub), ('velocity', node.vel_pub),
        ('degenerate', node.degenerate_pub), ('map_odom', node.tf_broadcaster))}


def compare(now, base_path, tolerance):
    """Print the largest difference per output against a saved run, absolute and relative to
    the largest value of its column (a covariance entry against its own scale); True if every
    column agrees within ``tolerance`` relative."""
    base = np.load(base_path)
    same = True
    for name, a in now.items():
        b = base[name]
        if a.shape != b.shape:
            print(f'{name}: shape {a.shape} vs {b.shape} in {base_path}')
            same = False
            continue
        if not a.size:
            print(f'{name}: no messages')
            continue
        diff = np.max(np.abs(a - b), axis=0)
        scale = np.max(np.abs(b), axis=0)
        rel = np.where(scale > 0, diff / np.where(scale > 0, scale, 1.0), diff)
        worst = int(np.argmax(rel))
        print(f'{name}: {a.shape[0]} messages, largest difference {float(diff.max()):.3g}; '
              f'relative {float(rel[worst]):.3g} (column {worst}, of values up to '
              f'{float(scale[worst]):.3g})')
        same &= bool(np.all(rel <= tolerance))
    return same


def print_profile(profiler, lines):
    """cProfile's largest functions by own time, then by cumulative time."""
    for key in ('tottime', 'cumulative'):
        out = io.StringIO()
        pstats.Stats(profiler, stream=out).sort_stats(key).print_stats(lines)
        print(out.getvalue())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--bag', default='', help='the bag (default: the node bench\'s cache)')
    ap.add_argument('--out', default='', help='save the outputs here (npz)')
    ap.add_argument('--compare', default='', help='a saved run (npz) to compare with')
    ap.add_argument('--tolerance', type=float, default=1e-9,
                    help='largest difference allowed, relative to its column\'s largest value')
    ap.add_argument('--profile', type=int, default=0, metavar='LINES',
                    help='print cProfile\'s LINES largest functions')
    ap.add_argument('--repeat', type=int, default=1, help='replay this many times (timing)')
    args = ap.parse_args(argv)
    bags = [args.bag] if args.bag else sorted(glob.glob(CACHE_GLOB))
    if not bags or not os.path.exists(bags[-1]):
        print('error: no bag: run bench/bench_scan_matcher_node.py once, or --bag',
              file=sys.stderr)
        return 1
    import rospy
    rospy.rostime.set_rostime_initialized(True)      # the wall clock, as without /clock
    events = read_bag(bags[-1])
    node_class, cfg = make_node_class(), node_config()
    profiler = cProfile.Profile() if args.profile else None
    for _ in range(args.repeat):
        node = node_class(cfg)
        if profiler is not None:
            profiler.enable()
        wall = replay(node, events)
        if profiler is not None:
            profiler.disable()
        pairs = node.counters['matches'] + node.counters['failed']
        parts = ' '.join(f'{k} {v:.3f}' for k, v in node.cpu_per_pair().items() if v)
        print(f'{pairs} pairs ({node.counters["failed"]} failed), {1e3 * wall / pairs:.3f} ms '
              f'wall per pair; parts (ms per pair): {parts}')
    if profiler is not None:
        print_profile(profiler, args.profile)
    result = outputs(node)
    if args.out:
        np.savez(args.out, **result)
    if args.compare:
        return 0 if compare(result, args.compare, args.tolerance) else 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
