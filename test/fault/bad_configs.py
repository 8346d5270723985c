"""Fault suite part 4: every node that takes parameters, started with a bad one.

Each case starts the real node (``scripts/<node>``, ``experiments/<recorder>``) in a namespace of
its own, with the node's shipped configuration file (as its launch file loads it) plus the
parameters its launch file sets, and one parameter made bad: a wrong type, a bool for a number,
NaN, infinity, an empty string, an unknown name at the top level and in a group, a missing
required parameter, a missing or non-YAML file, a broken ``robot_description`` (set in the
case's namespace, where the node searches for it). Each start must exit with status 2 within
:data:`START_LIMIT_S`, print exactly one ``bad configuration`` line, name the parameter in it
and print no traceback. Cases run two at a time.

The surface_velocity_estimator's cases avoid the parameters being renamed (its timeouts and
quality gate).
"""

import copy
import os
import subprocess
import sys
import time

import yaml

COLUMNS = ('node', 'cases', 'exit 2', 'named', 'one line', 'tracebacks', 'slowest (s)',
           'failed cases')
START_LIMIT_S = 60.0
#: cases per node in quick mode (the first ones of its list)
QUICK_CASES = 2
WORKERS = 2
NAN = float('nan')
INF = float('inf')
DELETE = object()        # leave the parameter out
MISSING_FILE = object()  # a path that does not exist
NOT_YAML = object()      # a file that is not YAML
BROKEN_URDF = '<robot name="broken"><link name="base_footprint"/></robot>'
WORLD = 'config/worlds/assembly_hall.yaml'


def _nodes(root):
    """node -> (executable, config file or None, base parameters, cases): a case is
    (path, bad value) or (path, bad value, {other path: value}); quick mode runs the first
    QUICK_CASES of each node."""
    world = os.path.join(root, WORLD)
    return {
        'px4flow_node': ('scripts/px4flow_node', 'config/px4flow.yaml',
                         {'port': '/nonexistent/fault_suite_port', 'frame_id': 'optic_fl'}, [
                             ('mount_height_m', True), ('serial/port', '/dev/ttyACM0'),
                             ('stale_timeout_s', NAN), ('port', 123), ('port', ''),
                             ('reconnect_backoff_max_s', INF), ('diagnostic_period', 'abc'),
                             ('silence_timeout_s', NAN), ('bogus', 1),
                             ('robot_description', BROKEN_URDF)]),
        'ground_truth_encoder': ('scripts/ground_truth_encoder', 'config/ground_truth_encoder.yaml',
                                 {'port': '/nonexistent/fault_suite_port'}, [
                                     ('port', ''), ('window_s', INF), ('ticks_per_rev', True),
                                     ('direction', 1.5), ('wheel_radius_m', NAN),
                                     ('link/baud', 9600), ('frame_id', 5), ('bogus', 1)]),
        'undercarriage_controller': ('scripts/undercarriage_controller',
                                     'config/undercarriage_controller.yaml', {}, [
                                         ('limts/max_linear_speed', 0.3),
                                         ('compensate', 'false'),
                                         ('safety/joint_state_timeout_s', 'abc'),
                                         ('limits/max_linear_speed', 'fast'),
                                         ('steer_ctrl/spring', NAN),
                                         ('limits/max_angular_speed', INF),
                                         ('safety/cmd_timeout_s', True), ('bogus', 1),
                                         ('limits/wheel_start_speed', 0.001),
                                         ('limits/start_align_error', -0.1),
                                         ('robot_description', BROKEN_URDF)]),
        'surface_velocity_estimator': ('scripts/surface_velocity_estimator',
                                       'config/surface_velocity_estimator.yaml',
                                       {'world_file': world}, [
                                           ('world_file', NOT_YAML),
                                           ('process_sigma_mps', NAN),
                                           ('publish_rate_hz', 'fast'),
                                           ('world_file', MISSING_FILE), ('world_file', ''),
                                           ('publish_rate_hz', True),
                                           ('process_sigma_mps', INF), ('bogus', 1),
                                           ('wheel_lead_s', NAN),
                                           ('kalman/bogus', 1), ('world_file', DELETE),
                                           ('robot_description', BROKEN_URDF)]),
        'scan_matcher': ('scripts/scan_matcher', 'config/scan_matcher.yaml',
                         {'mode': 'localization',
                          'map_file': os.path.join(root, 'maps/assembly_hall.yaml'),
                          'world_file': world}, [
                             ('map_file', MISSING_FILE), ('initial_pose', 5),
                             ('scan_wait_s', 'x'), ('map_file', NOT_YAML),
                             ('mode', 'mapp'), ('matcher/bogus', 1),
                             ('footprint_margin_m', NAN), ('world_file', NOT_YAML),
                             ('bogus', 1), ('line_edges_topic', 5),
                             ('line_edges_sigmas', -1.0), ('odom_topic', 5)]),
        'line_sim': ('scripts/line_sim', 'config/line_sim.yaml', {}, [
            ('world', NOT_YAML), ('real_time_factor', NAN), ('motors/bogus', 1),
            ('seed', 1.5), ('world', MISSING_FILE), ('lockstep', 'true'), ('scan/rate', 'fast'),
            ('control_period', INF), ('bogus', 1)]),
        'path_follower': ('scripts/path_follower', 'config/path_follower.yaml',
                          {'waypoints': [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]}, [
                              ('speed', 'fast'), ('bogus', 1), ('k_yaw', NAN), ('bogus/x', 1),
                              ('waypoints', 5), ('lookahead', INF),
                              ('actual_path_max_poses', 1.5), ('pose_topic', '')]),
        'odometry': ('scripts/odometry', 'config/odometry.yaml', {}, [
            ('robot_description', BROKEN_URDF), ('publish_tf', 'true'),
            ('surface_timeout_s', NAN), ('bogus', 1), ('encoder_velocity_std_mps', True),
            ('unrectified_std_mps', INF), ('base_frame', '')]),
        'localization_fusion': ('scripts/localization_fusion', None, {'world_file': world}, [
            ('world_file', DELETE), ('fusion/gate_chi2', NAN), ('world_file', NOT_YAML),
            ('fusion/bogus', 1), ('world_file', MISSING_FILE), ('map_frame', ''),
            ('fusion/history_s', True), ('bogus', 1),
            ('robot_description', BROKEN_URDF)]),
        'preflight': ('scripts/preflight', 'config/preflight.yaml', {}, [
            ('duration_s', True), ('topics', 5), ('duration_s', NAN), ('bogus', 1),
            ('joint_states_topic', 3), ('frames', [['map']]), ('controllers/bogus', 1)]),
        'rviz_markers': ('scripts/rviz_markers', None, {'world_file': world}, [
            ('world_file', MISSING_FILE), ('arrow_scale_s', NAN), ('world_file', NOT_YAML),
            ('arrow_scale_s', True), ('bogus', 1), ('world_file', DELETE),
            ('robot_description', BROKEN_URDF)]),
        'stand_still_halt': ('scripts/stand_still_halt', 'config/cob/stand_still_halt.yaml', {},
                             [('controllers_after_recover', []), ('period_s', INF),
                              ('stop_timeout_s', NAN), ('controllers_after_recover', 'x'),
                              ('bogus', 1), ('stop_threshold', True)]),
        'wheel_command_bridge': ('scripts/wheel_command_bridge', None,
                                 {'joints': ['fl_caster_rotation_joint',
                                             'fl_caster_r_wheel_joint']}, [
                                     ('joints', []), ('timeout_s', NAN), ('bogus', 1),
                                     ('joints', 'abc'), ('timeout_s', True),
                                     ('joints_param', '/nonexistent/joints',
                                      {'joints': DELETE})]),
        'experiment_recorder': ('experiments/experiment_recorder', None,
                                {'duration': 5.0, 'output': '/tmp/fault_suite_never.npz'}, [
                                    ('output', ''), ('duration', DELETE), ('duration', NAN),
                                    ('bogus', 1), ('optic_sensors', ['/optic_fl']),
                                    ('wall_timeout', True)]),
        'localization_recorder': ('experiments/localization_recorder', None, {}, [
            ('bogus', 1), ('nested/bogus', 1)]),
        'car_goal_recorder': ('experiments/car_goal_recorder', None, {}, [
            ('bogus', 1), ('nested/bogus', 1)]),
        'line_edge_recorder': ('experiments/line_edge_recorder', None, {}, [
            ('bogus', 1), ('nested/bogus', 1)]),
        'car_tracker': ('scripts/car_tracker', 'config/car_tracker.yaml', {'world_file': world}, [
            ('fit/min_points', 1.5), ('track/gate_m', NAN), ('world_file', NOT_YAML),
            ('tf_timeout_s', True), ('fit/bogus', 1), ('scan_topics', []),
            ('line_velocity_type', 'twist'), ('world_file', MISSING_FILE), ('bogus', 1),
            ('track/nominal_size_m', [3.0]), ('robot_description', BROKEN_URDF)]),
        'line_edge_estimator': ('scripts/line_edge_estimator', 'config/line_edge_estimator.yaml',
                                {'world_file': world}, [
                                    ('prior_sigma_m', NAN), ('publish_rate_hz', True),
                                    ('world_file', MISSING_FILE), ('sensors', 'optic_fl'),
                                    ('detect_threshold', INF), ('odom_topic', ''),
                                    ('bogus', 1), ('world_file', NOT_YAML),
                                    ('robot_description', BROKEN_URDF)]),
        'optic_calibration': ('scripts/optic_calibration', 'config/optic_calibration_tool.yaml',
                              {'output_file': '/tmp/fault_suite_never_calibration.yaml'}, [
                                  ('record_s', NAN), ('fit/min_scale', True),
                                  ('reference_type', 'pose'), ('fit/bogus', 1),
                                  ('output_file', ''), ('sensors', []),
                                  ('applied_calibration_file', NOT_YAML), ('bogus', 1),
                                  ('use_sensor_clock', 'yes')]),
        'optic_frames': ('scripts/optic_frames', 'config/optic_mounts.yaml', {}, [
            ('mounts/optic_fl/xyz', [0.1, 0.2]), ('parent', ''), ('bogus', 1),
            ('mounts/optic_fl/rpy_deg', [0.0, NAN, 0.0]), ('mounts/optic_xx/xyz', [0.0, 0.0, 0.0]),
            ('mounts/optic_fl/bogus', 1)]),
    }


class Case:
    def __init__(self, index, node, executable, params, path, value, shown):
        self.index, self.node, self.executable = index, node, executable
        self.params, self.path, self.value, self.shown = params, path, value, shown
        self.ns = f'/fault_case_{index}'
        self.proc = None
        self.t0 = 0.0
        self.log = None
        self.result = None

    def names_parameter(self, line):
        """The message names the parameter (the URDF's may say "the robot description")."""
        if self.path == 'robot_description':
            return 'robot_description' in line or 'robot description' in line
        return self.path in line


def _set(tree, path, value):
    parts = path.split('/')
    for part in parts[:-1]:
        node = tree.get(part)
        if not isinstance(node, dict):
            node = tree[part] = {}
        tree = node
    if value is DELETE:
        tree.pop(parts[-1], None)
    else:
        tree[parts[-1]] = value


def _describe(value):
    if value is DELETE:
        return 'unset'
    if value is MISSING_FILE:
        return 'missing file'
    if value is NOT_YAML:
        return 'non-YAML file'
    if value is BROKEN_URDF:
        return 'URDF without the robot'
    return repr(value)


def make_cases(root, tmp, quick):
    not_yaml = os.path.join(tmp, 'not_yaml.yaml')
    with open(not_yaml, 'w') as f:
        f.write('line: [unclosed, {flow\n  : - : -\n')
    missing = os.path.join(tmp, 'missing', 'nothing.yaml')
    cases = []
    for node, (executable, config, base, bad) in _nodes(root).items():
        params = {}
        if config:
            with open(os.path.join(root, config)) as f:
                params = yaml.safe_load(f) or {}
        if config == 'config/line_sim.yaml':
            params['world'] = os.path.join(root, params['world'])
        params.update(copy.deepcopy(base))
        for path, value, *more in bad[:QUICK_CASES] if quick else bad:
            case_params = copy.deepcopy(params)
            for other, other_value in (more[0] if more else {}).items():
                _set(case_params, other, other_value)
            real = missing if value is MISSING_FILE else not_yaml if value is NOT_YAML else value
            if path != 'robot_description':
                _set(case_params, path, real)
            cases.append(Case(len(cases), node, executable, case_params, path, real,
                              _describe(value)))
    return cases


def _start(case, root, roscore, urdf):
    roscore.set_param(f'{case.ns}/fault_bad', case.params)
    roscore.set_param(f'{case.ns}/robot_description',
                      case.value if case.path == 'robot_description' else urdf)
    case.log = open(os.path.join(roscore.tmp, f'bad_config_{case.index}.log'), 'w+')  # noqa: SIM115
    case.t0 = time.monotonic()
    case.proc = subprocess.Popen(
        [sys.executable, os.path.join(root, case.executable), '__name:=fault_bad',
         f'__ns:={case.ns}'], env=roscore.env, stdout=case.log, stderr=subprocess.STDOUT)


def _finish(case, roscore):
    elapsed = time.monotonic() - case.t0
    rc = case.proc.returncode
    if rc is None:
        case.proc.kill()
        case.proc.wait()
        rc = 'hang'
    case.log.seek(0)
    out = case.log.read()
    case.log.close()
    roscore.delete_param(case.ns)
    fatal = [line for line in out.splitlines() if 'bad configuration' in line]
    case.result = dict(rc=rc, elapsed=elapsed, fatal=fatal,
                       named=len(fatal) == 1 and case.names_parameter(fatal[0]),
                       traceback='Traceback' in out, out=out)


def run_cases(cases, root, roscore, urdf):
    pending = list(cases)
    running = []
    try:
        while pending or running:
            while pending and len(running) < WORKERS:
                case = pending.pop(0)
                running.append(case)
                _start(case, root, roscore, urdf)
            time.sleep(0.05)
            for case in list(running):
                late = time.monotonic() - case.t0 > START_LIMIT_S
                if case.proc.poll() is not None or late:
                    _finish(case, roscore)
                    running.remove(case)
    finally:
        for case in running:   # only after a crash of the suite: no node is left behind
            if case.proc is not None and case.proc.poll() is None:
                case.proc.kill()
                case.proc.wait()


def run(part, root, roscore, tmp, quick):
    with open(os.path.join(root, 'urdf', 'rob_work3.urdf')) as f:
        urdf = f.read()
    roscore.set_param('/experiment_recorder/output', os.path.join(tmp, 'never.npz'))
    cases = make_cases(root, tmp, quick)
    run_cases(cases, root, roscore, urdf)
    by_node = {}
    for case in cases:
        by_node.setdefault(case.node, []).append(case)
    exit_codes = {}
    for node, node_cases in by_node.items():
        failed = []
        for case in node_cases:
            r = case.result
            exit_codes[r['rc']] = exit_codes.get(r['rc'], 0) + 1
            ok = r['rc'] == 2 and r['named'] and not r['traceback']
            if not ok:
                failed.append(case)
                line = r['fatal'][0] if r['fatal'] else r['out'].strip().splitlines()[-1:]
                part.check(False, f'{node} ~{case.path} = {case.shown}: exit {r["rc"]}, '
                           f'{len(r["fatal"])} bad-configuration lines, traceback '
                           f'{r["traceback"]}: {line}')
        part.add_row(**{
            'node': node, 'cases': len(node_cases),
            'exit 2': sum(1 for c in node_cases if c.result['rc'] == 2),
            'named': sum(1 for c in node_cases if c.result['named']),
            'one line': sum(1 for c in node_cases if len(c.result['fatal']) == 1),
            'tracebacks': sum(1 for c in node_cases if c.result['traceback']),
            'slowest (s)': max(c.result['elapsed'] for c in node_cases),
            'failed cases': ', '.join(f'{c.path}={c.shown}' for c in failed) or '-'})
    part.note('exit codes: ' + ', '.join(f'{k}: {v}' for k, v in
                                         sorted(exit_codes.items(), key=lambda kv: str(kv[0]))))
    return cases
