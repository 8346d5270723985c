#!/usr/bin/env python3
"""Benchmark: process CPU of the real scan_matcher node per pair of scans, on a recorded run.

    bench/bench_scan_matcher_node.py [--runs 3] [--mode localization|mapping|both] [--record]
                                     [--odom topic|tf] [--wall-clock]

The run is config/scenarios/matcher_loop.yaml (a loop at 0.5 m/s across the running line among
two cars, 60 s of sim time at real time, ideal sensing), recorded once by
experiments/run_experiment.py with bench/record_scans.launch (rosbag record of both scans, /tf,
/tf_static and /joint_states) and cached under ~/.cache/assembly_line_nav/bench/ (the file
name carries a hash of the scenario; ``--record`` records it again). The cached bag is the
recording with line_sim's identity map -> odom taken out of /tf (the node under test publishes
map -> odom), every time shifted by OFFSET_S, so that the node's clock can run before the
playback starts, and /odom added: a nav_msgs/Odometry for each odom -> base_footprint transform
of /tf (same stamp, pose and receive time), as the odometry node publishes both on the robot.
The node reads odom -> base_footprint from /odom (``~odom_topic``, as launch/localization.launch
starts it) or, with ``--odom tf``, from /tf.

On a master of its own (roscore on a free port, its own ROS_HOME; one for all the runs), each
run starts the real node with bench/matcher_replay.launch (nodes/scan_matcher.py with
config/scan_matcher.yaml, the saved hall map, the hall's world file and the scenario's start
pose, as launch/localization.launch starts it; /use_sim_time). The bench drives /clock until the
node has logged that it is up, measures its idle CPU with the clock running (timers), then plays
the bag with ``rosbag play --clock`` at 1x (the clock at 50 Hz, as line_sim publishes it). The
node's process CPU (utime + stime of all its threads, /proc/<pid>/stat) is read just before the
playback and just after it (once the node has answered its last scans), before the node is shut
down. Pairs: the node's matches (its shutdown line; the bench also counts ~pose). The node's own
breakdown (time.thread_time per part, from its shutdown log line) is printed beside it; the
process CPU beyond those parts is rospy's deserialization, the tf listener, the clock and the
other threads ("rospy/tf and other"); the per-thread CPU (/proc/<pid>/task) shows where. The
bench subscribes ~pose and ~velocity as the fusion does. Exit status 0 whatever the numbers (a
benchmark asserts nothing), 1 when a run failed.
"""
import argparse
import hashlib
import math
import os
import re
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import xmlrpc.client

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SCENARIO = os.path.join(ROOT, 'config', 'scenarios', 'matcher_loop.yaml')
REPLAY_LAUNCH = os.path.join(HERE, 'matcher_replay.launch')
MAP_FILE = os.path.join(ROOT, 'maps', 'assembly_hall.yaml')
WORLD_FILE = os.path.join(ROOT, 'config', 'worlds', 'assembly_hall.yaml')
CACHE_DIR = os.path.expanduser('~/.cache/assembly_line_nav/bench')
SCAN_TOPICS = ('/base_laser_front/scan', '/base_laser_rear/scan')
NODE = '/scan_matcher'
TARGET_MS = 5.0
#: s of sim time added to every stamp of the bag: the clock runs from here before the playback
OFFSET_S = 100.0
#: the prepared bag's format: 2 adds /odom (nav_msgs/Odometry from the bag's odom -> base
#: transforms); a cached version 1 is converted, not recorded again
BAG_VERSION = 2
ODOM_TOPIC = '/odom'
#: what the bag carries besides the scans
BAG_OTHERS = ['/tf', '/tf_static', '/joint_states', ODOM_TOPIC]
CLOCK_LEAD_S = 60.0     # s, the bench's clock starts this far before the bag
SETTLE_S = 1.0          # s wall after the node is up, before the idle measurement
IDLE_S = 5.0            # s wall of idle measurement (clock running, no scans)
CLOCK_HZ = 50           # /clock as line_sim publishes it (once per 20 ms control period)
PARTS = ('projection', 'match', 'publish', 'scan_other', 'map_update', 'map_timer', 'tf_callback',
         'diagnostics')
SHUTDOWN_LINE = re.compile(r'scan_matcher: (\d+) matches, (\d+) failed; cpu ms per pair '
                           r'\(thread time\): (.*)$', re.M)
CLK_TCK = os.sysconf('SC_CLK_TCK')


class BenchError(RuntimeError):
    """A run failed; the message says why."""


# -- the recorded run ----------------------------------------------------------------------------

def scenario_digest():
    with open(SCENARIO, 'rb') as f:
        return hashlib.sha256(f.read()).hexdigest()[:10]


def bag_path(version=BAG_VERSION):
    suffix = '' if version == 1 else f'-v{version}'
    return os.path.join(CACHE_DIR, f'matcher_loop-{scenario_digest()}{suffix}.bag')


def record_bag(path):
    """Run the matcher_loop scenario with its rosbag record, then prepare the bag (map -> odom
    cut, times shifted) into ``path``."""
    os.makedirs(CACHE_DIR, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix='matcher_loop_')
    raw = os.path.join(tmp, 'raw.bag')
    env = dict(os.environ, MATCHER_LOOP_BAG=raw)
    print(f'recording {os.path.relpath(SCENARIO, ROOT)} (about 90 s wall) ...', flush=True)
    start = time.monotonic()
    proc = subprocess.run([sys.executable, os.path.join(ROOT, 'experiments', 'run_experiment.py'),
                           '--scenario', 'matcher_loop', '--controllers', 'compensated',
                           '--out', tmp], env=env, cwd=ROOT, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True)
    print('\n'.join('  ' + line for line in proc.stdout.strip().splitlines()
                    if 'compensated:' in line or 'failed' in line))
    if proc.returncode != 0 or not os.path.exists(raw):
        raise BenchError(f'recording failed (exit {proc.returncode}, bag '
                         f'{"written" if os.path.exists(raw) else "missing"}); see {tmp}')
    prepare_bag(raw, path, OFFSET_S)
    print(f'recorded in {time.monotonic() - start:.0f} s wall: {path}')
    shutil.rmtree(tmp, ignore_errors=True)


def odometry_of(transform):
    """nav_msgs/Odometry with the pose of an odom -> base transform (stamp, frames, pose; the
    twist and covariances zero: the node reads only the pose), as the odometry node's /odom."""
    from nav_msgs.msg import Odometry
    msg = Odometry()
    msg.header.stamp = transform.header.stamp
    msg.header.frame_id = transform.header.frame_id
    msg.child_frame_id = transform.child_frame_id
    p, q = transform.transform.translation, transform.transform.rotation
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = p.x, p.y, p.z
    msg.pose.pose.orientation = q
    return msg


def prepare_bag(raw, out, shift_s):
    """Copy ``raw`` to ``out`` without line_sim's map -> odom, with every time (receive
    times, header stamps, transform stamps) ``shift_s`` later and with ODOM_TOPIC beside /tf:
    an Odometry for each odom -> base_footprint transform, at the same receive time."""
    import rosbag
    import rospy
    shift = rospy.Duration(shift_s)
    part = out + '.part'
    with rosbag.Bag(raw) as src, rosbag.Bag(part, 'w') as dst:
        for topic, msg, t, header in src.read_messages(return_connection_header=True):
            if topic == ODOM_TOPIC:
                continue                            # made again from /tf below
            if topic in ('/tf', '/tf_static'):
                msg.transforms = [x for x in msg.transforms
                                  if (x.header.frame_id.lstrip('/'), x.child_frame_id.lstrip('/'))
                                  != ('map', 'odom')]
                if not msg.transforms:
                    continue
                for x in msg.transforms:
                    x.header.stamp += shift
            elif hasattr(msg, 'header'):
                msg.header.stamp += shift
            dst.write(topic, msg, t + shift, connection_header=header)
            if topic == '/tf':
                for x in msg.transforms:
                    if (x.header.frame_id.lstrip('/'), x.child_frame_id.lstrip('/')) == \
                            ('odom', 'base_footprint'):
                        dst.write(ODOM_TOPIC, odometry_of(x), t + shift)
    os.replace(part, out)


def check_bag(path):
    """Per-topic count, rate and largest gap (header stamps; receive times for tf); raises
    BenchError when a scanner is not at 25 Hz or tf is missing. Returns (start s, duration s,
    scans per scanner)."""
    import rosbag
    stamps = {}
    with rosbag.Bag(path) as bag:
        start, end = bag.get_start_time(), bag.get_end_time()
        for topic, msg, t in bag.read_messages(topics=list(SCAN_TOPICS) + BAG_OTHERS):
            s = msg.header.stamp.to_sec() if hasattr(msg, 'header') else t.to_sec()
            stamps.setdefault(topic, []).append(s)
    lines = []
    for topic in list(SCAN_TOPICS) + BAG_OTHERS:
        s = sorted(stamps.get(topic, []))
        if len(s) < 2:
            lines.append(f'  {topic:<24} {len(s)} msgs')
            continue
        gaps = [b - a for a, b in zip(s, s[1:])]
        lines.append(f'  {topic:<24} {len(s):5d} msgs  {(len(s) - 1) / (s[-1] - s[0]):6.2f} Hz  '
                     f'largest gap {1e3 * max(gaps):5.0f} ms')
    print(f'bag: {os.path.basename(path)}, {end - start:.1f} s\n' + '\n'.join(lines))
    for topic in SCAN_TOPICS:
        s = sorted(stamps.get(topic, []))
        rate = (len(s) - 1) / (s[-1] - s[0]) if len(s) > 1 else 0.0
        if not 24.0 <= rate <= 26.0 or max(b - a for a, b in zip(s, s[1:])) > 0.2:
            raise BenchError(f'{topic} in {path}: {rate:.1f} Hz or gaps > 0.2 s; --record')
    if not stamps.get('/tf') or not stamps.get('/tf_static') or not stamps.get(ODOM_TOPIC):
        raise BenchError(f'{path} has no /tf, /tf_static or {ODOM_TOPIC}; --record')
    return start, end - start, min(len(stamps[t]) for t in SCAN_TOPICS)


# -- process CPU ---------------------------------------------------------------------------------

def proc_cpu(pid):
    """utime + stime (s) of the process, all its threads."""
    with open(f'/proc/{pid}/stat', encoding='ascii') as f:
        fields = f.read().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK


def thread_cpu(pid):
    """{tid: utime + stime (s)} of each thread of the process."""
    out = {}
    for tid in os.listdir(f'/proc/{pid}/task'):
        try:
            with open(f'/proc/{pid}/task/{tid}/stat', encoding='ascii') as f:
                fields = f.read().rsplit(')', 1)[1].split()
        except OSError:
            continue
        out[int(tid)] = (int(fields[11]) + int(fields[12])) / CLK_TCK
    return out


# -- the ROS side --------------------------------------------------------------------------------

def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('localhost', 0))
        return s.getsockname()[1]


class Master:
    """roscore on a free port with its own ROS_HOME; sets this process's environment to it."""

    def __init__(self):
        self.port = free_port()
        self.home = tempfile.mkdtemp(prefix='bench_scan_matcher_node_')
        os.environ['ROS_MASTER_URI'] = f'http://localhost:{self.port}'
        os.environ['ROS_HOME'] = self.home
        os.environ.setdefault('OPENBLAS_NUM_THREADS', '1')
        os.environ.setdefault('OMP_NUM_THREADS', '1')
        self.log = os.path.join(self.home, 'roscore.log')
        with open(self.log, 'w', encoding='utf-8') as log:
            self.proc = subprocess.Popen(['roscore', '-p', str(self.port)], stdout=log,
                                         stderr=subprocess.STDOUT, start_new_session=True)
        import rosgraph
        deadline = time.monotonic() + 30.0
        while not rosgraph.is_master_online():
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise BenchError(f'roscore did not come up; see {self.log}')
            time.sleep(0.1)

    def close(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


class BenchClient:
    """The bench's own rospy node: drives /clock before the playback, counts ~pose, keeps the
    node's last /diagnostics."""

    def __init__(self):
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseWithCovarianceStamped, TwistWithCovarianceStamped
        from rosgraph_msgs.msg import Clock
        self.rospy, self.Clock = rospy, Clock
        rospy.init_node('bench_scan_matcher_node', disable_signals=True)
        self.clock_pub = rospy.Publisher('/clock', Clock, queue_size=10)
        self.lock = threading.Lock()
        self.poses, self.last_pose_wall, self.diagnostics = 0, 0.0, {}
        rospy.Subscriber(f'{NODE}/pose', PoseWithCovarianceStamped, self.on_pose,
                         queue_size=100)
        rospy.Subscriber(f'{NODE}/velocity', TwistWithCovarianceStamped, lambda _m: None,
                         queue_size=100)
        rospy.Subscriber('/diagnostics', DiagnosticArray, self.on_diagnostics, queue_size=10)
        self.clock_stop = threading.Event()
        self.clock_thread = None

    def on_pose(self, _msg):
        with self.lock:
            self.poses += 1
            self.last_pose_wall = time.monotonic()

    def on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith('scan_matcher'):
                with self.lock:
                    self.diagnostics = {kv.key: kv.value for kv in status.values}

    def reset(self):
        with self.lock:
            self.poses, self.last_pose_wall, self.diagnostics = 0, 0.0, {}

    def pose_state(self):
        with self.lock:
            return self.poses, self.last_pose_wall

    def start_clock(self, start_s, limit_s):
        """Publish /clock at CLOCK_HZ from ``start_s``, at the wall rate, never past
        ``limit_s``."""
        self.clock_stop.clear()

        def run():
            t0 = time.monotonic()
            while not self.clock_stop.is_set():
                now = min(start_s + time.monotonic() - t0, limit_s)
                self.clock_pub.publish(self.Clock(clock=self.rospy.Time.from_sec(now)))
                self.clock_stop.wait(1.0 / CLOCK_HZ)

        self.clock_thread = threading.Thread(target=run, daemon=True)
        self.clock_thread.start()

    def stop_clock(self):
        self.clock_stop.set()
        if self.clock_thread is not None:
            self.clock_thread.join()

    def close(self):
        self.stop_clock()
        self.rospy.signal_shutdown('bench done')


def node_pid():
    import rosgraph
    uri = rosgraph.Master('/bench_scan_matcher_node').lookupNode(NODE)
    code, msg, pid = xmlrpc.client.ServerProxy(uri).getPid('/bench_scan_matcher_node')
    if code != 1:
        raise BenchError(f'getPid of {NODE}: {msg}')
    return int(pid)


def wait_for_text(path, text, proc, timeout):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with open(path, encoding='utf-8', errors='replace') as f:
            if text in f.read():
                return
        if proc.poll() is not None:
            raise BenchError(f'the node exited (roslaunch exit {proc.returncode}) before '
                             f'{text!r}; see {path}')
        time.sleep(0.05)
    raise BenchError(f'no {text!r} within {timeout:.0f} s; see {path}')


def stop(proc, timeout=20.0):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


# -- one run -------------------------------------------------------------------------------------

def one_run(client, bag, bag_start, bag_duration, mode, initial_pose, k, play_topics,
            wall_clock, odom_topic):
    """Start the node, measure idle and playback CPU, stop it; returns a dict of numbers."""
    out_dir = os.path.join(os.environ['ROS_HOME'], f'run_{mode}_{k}')
    os.makedirs(out_dir, exist_ok=True)
    console = os.path.join(out_dir, 'console.log')
    pose = '[' + ', '.join(f'{v:.6f}' for v in initial_pose) + ']'
    cmd = ['roslaunch', REPLAY_LAUNCH, f'mode:={mode}', f'map_file:={MAP_FILE}',
           f'world_file:={WORLD_FILE}', f'initial_pose:={pose}',
           f'save_map_path:={os.path.join(out_dir, "map.yaml")}',
           f'use_sim_time:={"false" if wall_clock else "true"}', f'odom_topic:={odom_topic}']
    client.reset()
    with open(console, 'w', encoding='utf-8') as log:
        launch = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                  start_new_session=True)
    try:
        start_wall = time.monotonic()
        if not wall_clock:
            client.start_clock(bag_start - CLOCK_LEAD_S, bag_start - 1.0)
        wait_for_text(console, 'scan_matcher up', launch, 90.0)
        up_s = time.monotonic() - start_wall
        pid = node_pid()
        time.sleep(SETTLE_S)
        threads_idle, c_idle, w_idle = thread_cpu(pid), proc_cpu(pid), time.monotonic()
        time.sleep(IDLE_S)
        idle_s = time.monotonic() - w_idle
        idle_ms_per_s = 1e3 * (proc_cpu(pid) - c_idle) / idle_s
        idle_threads = sorted((1e3 * (v - threads_idle.get(t, 0.0)) / idle_s
                               for t, v in thread_cpu(pid).items()), reverse=True)
        client.stop_clock()
        # the playback: process CPU and threads just before it and just after it
        play = ['rosbag', 'play', '-q', '-d', '1.0', bag]
        if not wall_clock:
            play[2:2] = ['--clock', '--hz', str(CLOCK_HZ)]
        if play_topics:
            play += ['--topics'] + list(play_topics)
        load0 = os.getloadavg()[0]
        threads0, c0, w0 = thread_cpu(pid), proc_cpu(pid), time.monotonic()
        with open(os.path.join(out_dir, 'rosbag_play.log'), 'w', encoding='utf-8') as log:
            player = subprocess.Popen(play, stdout=log, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, start_new_session=True)
            # a subscriber's thread ends with its publisher (rosbag play): sample the threads
            # while they live (the last 0.25 s of each is lost to the thread table, not to
            # the process total)
            threads1 = dict(threads0)
            while player.poll() is None:
                threads1.update(thread_cpu(pid))
                if time.monotonic() - w0 > bag_duration + 60.0:
                    stop(player)
                    raise BenchError(f'rosbag play did not end within {bag_duration + 60:.0f} s')
                time.sleep(0.25)
        if player.returncode != 0:
            raise BenchError(f'rosbag play exit {player.returncode}; see {log.name}')
        # the node answers the scans still queued (at most a few): until ~pose is quiet 0.5 s
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            _n, last = client.pose_state()
            if time.monotonic() - last > 0.5:
                break
            time.sleep(0.05)
        threads1.update(thread_cpu(pid))
        c1, w1 = proc_cpu(pid), time.monotonic()
        poses, _ = client.pose_state()
        diagnostics = dict(client.diagnostics)
    except BaseException:
        stop(launch)
        raise
    stop(launch)
    with open(console, encoding='utf-8', errors='replace') as f:
        text = f.read()
    m = SHUTDOWN_LINE.search(text)
    if m is None:
        raise BenchError(f'no shutdown line of the node in {console}')
    matches, failed = int(m.group(1)), int(m.group(2))
    parts = {key: float(value) for key, value in re.findall(r'(\w+)=([-\d.]+)', m.group(3))}
    pairs = matches + failed
    if pairs == 0 and not play_topics:
        raise BenchError(f'the node matched no scans; see {console}')
    pairs = max(pairs, 1)       # --topics without scans: the CPU itself (cores, ms)
    cpu_ms = 1e3 * (c1 - c0)
    # (ms per pair, born during the playback: a subscriber of one of rosbag play's topics)
    per_thread = sorted(((1e3 * (threads1[t] - threads0.get(t, 0.0)) / pairs, t not in threads0)
                         for t in threads1), reverse=True)
    return {'mode': mode, 'pairs': pairs, 'failed': failed, 'poses': poses,
            'cpu_ms_per_pair': cpu_ms / pairs, 'cpu_s': cpu_ms / 1e3, 'wall_s': w1 - w0,
            'idle_ms_per_s': idle_ms_per_s, 'up_s': up_s, 'parts': parts,
            'other_ms_per_pair': cpu_ms / pairs - sum(parts.get(p, 0.0) for p in PARTS),
            'threads': per_thread, 'idle_threads': idle_threads, 'diagnostics': diagnostics,
            'console': console, 'load': (load0, os.getloadavg()[0])}


# -- report --------------------------------------------------------------------------------------

def print_run(k, r, bag_pairs):
    parts = ', '.join(f'{p} {r["parts"].get(p, float("nan")):.2f}' for p in PARTS)
    top = ' '.join(f'{v:.2f}{"*" if new else ""}' for v, new in r['threads'][:10] if v >= 0.005)
    idle = ' '.join(f'{v:.1f}' for v in r['idle_threads'][:6] if v >= 0.05)
    d = r['diagnostics']
    print(f'run {k} ({r["mode"]}): {r["pairs"]} pairs of {bag_pairs} ({r["failed"]} failed, '
          f'{r["poses"]} poses received), process CPU {r["cpu_s"]:.2f} s = '
          f'{r["cpu_ms_per_pair"]:.2f} ms per pair over {r["wall_s"]:.1f} s wall '
          f'({r["cpu_s"] / r["wall_s"]:.2f} cores); idle before playback '
          f'{r["idle_ms_per_s"]:.1f} ms CPU per s; node up in {r["up_s"]:.1f} s; load average '
          f'{r["load"][0]:.1f} before, {r["load"][1]:.1f} after (the machine is shared: a '
          f'loaded one inflates CPU per pair and drops scans)')
    print(f'  node parts, ms per pair (thread CPU): {parts}; rospy/tf and other '
          f'{r["other_ms_per_pair"]:.2f}')
    print(f'  threads, ms per pair (largest first; * = subscriber thread of a topic of rosbag '
          f'play): {top}; idle, ms per s: {idle}')
    if d:
        print(f'  /diagnostics: match median {d.get("match_median_ms", "-")} ms, p95 '
              f'{d.get("match_p95_ms", "-")} ms; map updates {d.get("map_updates", "-")} '
              f'(median {d.get("map_update_median_ms", "-")} ms, dropped '
              f'{d.get("map_updates_dropped", "-")}); degenerate {d.get("degenerate", "-")}, '
              f'poor {d.get("poor", "-")}, searches {d.get("searches", "-")}')


def spread(values):
    return statistics.median(values), min(values), max(values)


def print_table(mode, runs, clock):
    n = len(runs)
    head = ''.join(f'{"run " + str(k + 1):>9}' for k in range(n))
    print(f'\nscan_matcher node, {mode} mode, {clock}, {n} run{"s" if n > 1 else ""} '
          f'(ms per pair unless noted)')
    print(f'{"":<28}{head}{"median":>9}{"min":>9}{"max":>9}')
    rows = [('pairs', [r['pairs'] for r in runs], '{:9.0f}'),
            ('process CPU per pair', [r['cpu_ms_per_pair'] for r in runs], '{:9.2f}')]
    rows += [(f'  {p}', [r['parts'].get(p, float('nan')) for r in runs], '{:9.2f}')
             for p in PARTS]
    rows += [('  rospy/tf and other', [r['other_ms_per_pair'] for r in runs], '{:9.2f}'),
             ('playback wall (s)', [r['wall_s'] for r in runs], '{:9.1f}'),
             ('cores during playback', [r['cpu_s'] / r['wall_s'] for r in runs], '{:9.2f}'),
             ('idle CPU (ms per s)', [r['idle_ms_per_s'] for r in runs], '{:9.1f}')]
    for name, values, fmt in rows:
        cells = ''.join(fmt.format(v) for v in values)
        stats = ''.join(fmt.format(v) for v in spread(values))
        print(f'{name:<28}{cells}{stats}')


def final_line(mode, runs, wall_clock):
    med, lo, hi = spread([r['cpu_ms_per_pair'] for r in runs])
    notes = [m for m in (mode if mode != 'localization' else '',
                         'wall clock' if wall_clock else '') if m]
    label = 'scan_matcher node' + (f' ({", ".join(notes)})' if notes else '')
    return (f'{label}: {med:.1f} ms process CPU per pair (median of {len(runs)}, range '
            f'{lo:.1f}-{hi:.1f}), target <= {TARGET_MS:g} ms: '
            f'{"met" if med <= TARGET_MS else "MISSED"}')


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--runs', type=int, default=3, help='runs per mode (default 3)')
    ap.add_argument('--mode', choices=('localization', 'mapping', 'both'), default='localization',
                    help='localization (default), mapping (map updates included), or both')
    ap.add_argument('--record', action='store_true', help='record the bag again')
    ap.add_argument('--bag', default='', help='a prepared bag instead of the cached recording')
    ap.add_argument('--topics', nargs='+', default=[],
                    help='play only these topics (diagnosis, e.g. /tf /tf_static)')
    ap.add_argument('--odom', choices=('topic', 'tf'), default='topic',
                    help=f'odom -> base_footprint from {ODOM_TOPIC} (default, as '
                         'launch/localization.launch runs the node with the odometry node), '
                         'or from /tf')
    ap.add_argument('--wall-clock', action='store_true',
                    help='no sim time: the node on the wall clock, the bag played without '
                         '/clock (as on the robot; diagnosis)')
    args = ap.parse_args(argv)
    if args.runs < 1:
        ap.error('--runs must be >= 1')
    if not os.path.exists(MAP_FILE):
        print(f'error: {MAP_FILE} is missing: make map', file=sys.stderr)
        return 1
    t_start = time.monotonic()
    with open(SCENARIO, encoding='utf-8') as f:
        x, y, yaw_deg = yaml.safe_load(f)['line_sim']['start_pose']
    initial_pose = (float(x), float(y), math.radians(float(yaw_deg)))
    bag = args.bag or bag_path()
    try:
        if not args.bag and (args.record or not os.path.exists(bag)):
            if not args.record and os.path.exists(bag_path(1)):
                print(f'adding {ODOM_TOPIC} to {os.path.basename(bag_path(1))}', flush=True)
                prepare_bag(bag_path(1), bag, 0.0)      # already cut and shifted
            else:
                record_bag(bag)
        bag_start, bag_duration, bag_pairs = check_bag(bag)
    except BenchError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 1
    modes = ('localization', 'mapping') if args.mode == 'both' else (args.mode,)
    master = Master()
    results, status = {}, 0
    try:
        client = BenchClient()
        print(f'master {os.environ["ROS_MASTER_URI"]}, ROS_HOME {master.home}; '
              f'OPENBLAS_NUM_THREADS={os.environ["OPENBLAS_NUM_THREADS"]}', flush=True)
        for mode in modes:
            for k in range(1, args.runs + 1):
                try:
                    r = one_run(client, bag, bag_start, bag_duration, mode, initial_pose, k,
                                args.topics, args.wall_clock,
                                ODOM_TOPIC if args.odom == 'topic' else '')
                except BenchError as exc:
                    print(f'run {k} ({mode}) failed: {exc}', file=sys.stderr, flush=True)
                    status = 1
                    continue
                results.setdefault(mode, []).append(r)
                print_run(k, r, bag_pairs)
                sys.stdout.flush()
        client.close()
    finally:
        master.close()
    clock = 'wall clock, no /clock' if args.wall_clock else f'sim time, /clock at {CLOCK_HZ} Hz'
    clock += f', odom -> base from {ODOM_TOPIC if args.odom == "topic" else "/tf"}'
    for mode in modes:
        if results.get(mode):
            print_table(mode, results[mode], clock)
    print(f'\nbench wall time {time.monotonic() - t_start:.0f} s; logs in {master.home}')
    for mode in modes:
        if results.get(mode):
            print(final_line(mode, results[mode], args.wall_clock))
    return status


if __name__ == '__main__':
    sys.exit(main())
