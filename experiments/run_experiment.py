#!/usr/bin/env python3
"""Run one experiment scenario with both controllers and write metrics and plots.

    experiments/run_experiment.py --scenario traverse [--summary] [--controllers nominal]

For each controller the scenario is one ``roslaunch`` of launch/experiment.launch (the real
nodes, on sim time) on a master of its own (a free port), ended by the recorder when the
scenario's duration is reached. The recorder's logs are evaluated by
``experiments/evaluations/<kind>.py`` and written to ``results/<scenario>/``: ``metrics.json``
(objects ``compensated`` and ``nominal``) and PNG plots. Run inside the built workspace
(``make experiment SCENARIO=<name>`` does that). The scenario format is in experiments/README.md.
Exit status: 0 when every run completed (and, with --check-targets, the targets were met).
"""
import argparse
import importlib
import json
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(ROOT, 'src'))

from run_log import RunLog  # noqa: E402

from assembly_line_nav.line_world import World  # noqa: E402

CONTROLLERS = {'compensated': 'true', 'nominal': 'false'}


class ScenarioError(ValueError):
    """The scenario file is malformed; the message says what to fix."""


def load_scenario(name):
    path = name if os.path.isfile(name) else os.path.join(ROOT, 'config', 'scenarios',
                                                          f'{name}.yaml')
    if not os.path.isfile(path):
        known = sorted(f[:-5] for f in os.listdir(os.path.join(ROOT, 'config', 'scenarios'))
                       if f.endswith('.yaml'))
        raise ScenarioError(f'no scenario {name!r}; known: {known}')
    with open(path, encoding='utf-8') as f:
        scenario = yaml.safe_load(f)
    exp = scenario.get('experiment') if isinstance(scenario, dict) else None
    if not isinstance(exp, dict):
        raise ScenarioError(f'{path}: needs an experiment: section (duration_s, evaluation)')
    for key in ('duration_s', 'evaluation'):
        if key not in exp:
            raise ScenarioError(f'{path}: experiment.{key} is missing')
    if not float(exp['duration_s']) > 0:
        raise ScenarioError(f'{path}: experiment.duration_s must be > 0')
    if not os.path.isfile(os.path.join(HERE, 'evaluations', f'{exp["evaluation"]}.py')):
        raise ScenarioError(f'{path}: no evaluation {exp["evaluation"]!r} in '
                            'experiments/evaluations/')
    return os.path.abspath(path), scenario


def free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('localhost', 0))
        return s.getsockname()[1]


def launch_run(scenario_path, scenario, controller, out_dir, seed, rtf, timeout):
    """One roslaunch; returns (log path, wall seconds, ok, message)."""
    exp = scenario['experiment']
    record = os.path.join(out_dir, f'log_{controller}.npz')
    if os.path.exists(record):
        os.remove(record)
    port = free_port()
    env = dict(os.environ)
    env['ROS_MASTER_URI'] = f'http://localhost:{port}'
    env['ROS_HOME'] = tempfile.mkdtemp(prefix=f'ros_{controller}_')
    args = {'scenario': scenario_path, 'duration': str(float(exp['duration_s'])),
            'record_file': record, 'compensate': CONTROLLERS[controller],
            'seed': str(seed), 'real_time_factor': str(rtf)}
    for key, value in (exp.get('launch_args') or {}).items():
        args[str(key)] = str(value).lower() if isinstance(value, bool) else str(value)
    cmd = ['roslaunch', '-p', str(port), 'assembly_line_nav', 'experiment.launch']
    cmd += [f'{k}:={v}' for k, v in args.items()]
    console = os.path.join(out_dir, f'console_{controller}.log')
    start = time.monotonic()
    with open(console, 'w', encoding='utf-8') as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGINT)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
            return record, time.monotonic() - start, False, f'timed out after {timeout} s'
    wall = time.monotonic() - start
    if not os.path.exists(record):
        return record, wall, False, f'no log written (roslaunch exit {proc.returncode}); see ' \
                                    f'{console}'
    return record, wall, True, ''


def check_targets(metrics, targets):
    """{name: {target, value, met}} for the compensated run's bounded metrics."""
    out = {}
    for key, bound in (targets or {}).items():
        value = metrics.get(key)
        met = value is not None and math.isfinite(value) and value <= float(bound)
        out[key] = {'target': float(bound), 'value': value, 'met': bool(met)}
    return out


def summary_table(name, result):
    keys = [k for k in ('max_deviation_m', 'rms_deviation_m', 'max_drift_m',
                        'max_heading_drift_deg', 'final_error_m', 'peak_wheel_torque_nm',
                        'peak_steer_torque_nm', 'peak_drive_torque_nm')
            if any(k in result.get(c, {}) for c in CONTROLLERS)]
    lines = [f'scenario {name}: {result.get("description", "")}',
             f'{"metric":<26}{"compensated":>14}{"nominal":>14}{"target":>12}']
    targets = result.get('targets', {})
    for k in keys:
        row = f'{k:<26}'
        for c in CONTROLLERS:
            v = result.get(c, {}).get(k)
            row += f'{v:>14.4f}' if isinstance(v, float) else f'{"-":>14}'
        t = targets.get(k, {}).get('target')
        mark = '' if t is None else (' ok' if targets[k]['met'] else ' MISSED')
        row += f'{t:>12.4f}{mark}' if t is not None else f'{"":>12}'
        lines.append(row)
    lines.append('plots:')
    lines += [f'  {p}' for p in result.get('plots', [])]
    lines.append(f'metrics: {result.get("metrics_file", "")}')
    return '\n'.join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scenario', required=True, help='name in config/scenarios or a path')
    ap.add_argument('--controllers', default='compensated,nominal',
                    help='comma-separated subset of compensated,nominal')
    ap.add_argument('--out', default=os.path.join(ROOT, 'results'), help='results directory')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--rtf', type=float, default=0.0, help='real-time factor (0 = max)')
    ap.add_argument('--timeout', type=float, default=0.0,
                    help='wall seconds per run (default: 60 + 2 x duration)')
    ap.add_argument('--summary', action='store_true', help='print a table of the metrics')
    ap.add_argument('--check-targets', action='store_true',
                    help='exit 1 when the compensated run misses a target')
    ap.add_argument('--evaluate-only', action='store_true',
                    help='re-evaluate the logs already in the results directory')
    args = ap.parse_args(argv)
    try:
        scenario_path, scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    name = os.path.splitext(os.path.basename(scenario_path))[0]
    exp = scenario['experiment']
    controllers = [c.strip() for c in args.controllers.split(',') if c.strip()]
    bad = set(controllers) - set(CONTROLLERS)
    if bad:
        print(f'error: unknown controllers {sorted(bad)}; use {list(CONTROLLERS)}',
              file=sys.stderr)
        return 2
    out_dir = os.path.join(args.out, name)
    os.makedirs(out_dir, exist_ok=True)
    evaluation = importlib.import_module(f'evaluations.{exp["evaluation"]}')
    timeout = args.timeout or 60.0 + 2.0 * float(exp['duration_s'])

    result = {'scenario': name, 'description': exp.get('description', ''),
              'evaluation': exp['evaluation'], 'seed': args.seed, 'runs': {}}
    logs = {}
    ok = True
    for controller in controllers:
        record = os.path.join(out_dir, f'log_{controller}.npz')
        if args.evaluate_only:
            wall, good, msg = float('nan'), os.path.exists(record), 'no log'
        else:
            print(f'[{name}] running {controller} ...', flush=True)
            record, wall, good, msg = launch_run(scenario_path, scenario, controller, out_dir,
                                                 args.seed, args.rtf, timeout)
        if not good:
            print(f'[{name}] {controller} run failed: {msg}', file=sys.stderr)
            result['runs'][controller] = {'ok': False, 'message': msg}
            ok = False
            continue
        log = RunLog.load(record)
        logs[controller] = log
        diag = log.meta.get('diagnostics', {}).get('line_sim: simulation', {})
        sim_time = float(log.t[-1]) if len(log.t) else 0.0
        result['runs'][controller] = {
            'ok': bool(log.meta.get('complete')), 'wall_time_s': round(wall, 2),
            'sim_time_s': sim_time,
            'missed_lockstep_commands': diag.get('missed lockstep commands'),
            'refused_wheel_commands': diag.get('refused wheel commands')}
        if not log.meta.get('complete'):
            ok = False
            print(f'[{name}] {controller} log is incomplete (sim time {sim_time:.2f} s)',
                  file=sys.stderr)
        result[controller] = evaluation.evaluate(log, scenario)
        print(f'[{name}] {controller}: ' + ', '.join(
            f'{k} {v:.4f}' for k, v in result[controller].items()
            if isinstance(v, float)), flush=True)
    if 'compensated' in result:
        result['targets'] = check_targets(result['compensated'], exp.get('targets'))
        result['targets_met'] = all(t['met'] for t in result['targets'].values())
    if logs:
        world_path = scenario.get('line_sim', {}).get('world', 'config/worlds/assembly_hall.yaml')
        world = World.load(world_path if os.path.isabs(world_path)
                           else os.path.join(ROOT, world_path))
        result['plots'] = [os.path.relpath(p, ROOT) for p in
                           evaluation.plot(logs, scenario, world, out_dir)]
    metrics_file = os.path.join(out_dir, 'metrics.json')
    result['metrics_file'] = os.path.relpath(metrics_file, ROOT)
    if args.controllers.strip() != 'compensated,nominal' and os.path.exists(metrics_file):
        # A partial run keeps the other controller's numbers.
        with open(metrics_file, encoding='utf-8') as f:
            previous = json.load(f)
        for c in CONTROLLERS:
            if c not in result and c in previous:
                result[c] = previous[c]
    with open(metrics_file, 'w', encoding='utf-8') as f:
        json.dump(result, f, indent=2)
    if args.summary:
        print(summary_table(name, result))
    else:
        print(f'[{name}] metrics: {result["metrics_file"]}; plots: '
              f'{", ".join(result.get("plots", []))}')
    if not ok:
        return 1
    if args.check_targets and not result.get('targets_met', True):
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
