#!/usr/bin/env python3
"""Run one experiment scenario with its controllers and write metrics and plots.

    experiments/run_experiment.py --scenario traverse [--summary] [--controllers nominal]

For each controller (the scenario's ``experiment.controllers``, default both, unless
--controllers says otherwise) the scenario is one ``roslaunch`` of launch/experiment.launch (the
real nodes, on sim time, at the scenario's ``experiment.real_time_factor`` unless --rtf says
otherwise) on a master of its own (a free port), ended by the recorder when the scenario's
duration is reached. A suite (``experiment.parts``) runs each part in turn and merges their
metrics into ``results/<suite>/metrics.json``. The recorder's logs are evaluated by
``assembly_line_nav/evaluation/<kind>.py`` and written to ``results/<scenario>/``: ``metrics.json``
(objects ``compensated`` and ``nominal``) and PNG plots. Run inside the built workspace
(``make experiment SCENARIO=<name>`` does that). The scenario format is in experiments/README.md.
Exit status: 0 when every run completed (and, with --check-targets, the targets were met).
"""
import argparse
import importlib
import importlib.util
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time

import yaml

from assembly_line_nav.common.line_world import World
from assembly_line_nav.common.machine_load import read_cpu_times, shares_pct
from assembly_line_nav.evaluation.report import (
    CONTROLLERS,
    DEFAULT_SUMMARY_KEYS,
    check_targets,
    summary_table,
)
from assembly_line_nav.evaluation.run_log import RunLog

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

# the controller node's ~compensate for each controller a scenario can run
COMPENSATE_ARG = {'compensated': 'true', 'nominal': 'false'}


class ScenarioError(ValueError):
    """The scenario file is malformed; the message says what to fix."""


#: launch/experiment.launch arguments the runner sets itself; a scenario cannot set them as
#: launch_args (real_time_factor and the controllers have keys of their own in experiment:).
RUNNER_ARGS = ('scenario', 'duration', 'record_file', 'compensate', 'seed', 'real_time_factor')


def scenario_path(name):
    path = name if os.path.isfile(name) else os.path.join(ROOT, 'config', 'scenarios',
                                                          f'{name}.yaml')
    if not os.path.isfile(path):
        known = sorted(f[:-5] for f in os.listdir(os.path.join(ROOT, 'config', 'scenarios'))
                       if f.endswith('.yaml'))
        raise ScenarioError(f'no scenario {name!r}; known: {known}')
    return os.path.abspath(path)


def load_scenario(name):
    """(absolute path, scenario dict) of a scenario name or path; raises ScenarioError."""
    path = scenario_path(name)
    with open(path, encoding='utf-8') as f:
        scenario = yaml.safe_load(f)
    exp = scenario.get('experiment') if isinstance(scenario, dict) else None
    if not isinstance(exp, dict):
        raise ScenarioError(f'{path}: needs an experiment: section (duration_s, evaluation)')
    if 'parts' in exp:
        parts = exp['parts']
        if (not isinstance(parts, list) or not parts
                or not all(isinstance(p, str) and p for p in parts)):
            raise ScenarioError(f'{path}: experiment.parts must be a non-empty list of '
                                f'scenario names, got {parts!r}')
        extra = sorted(set(exp) - {'parts', 'description'})
        if extra:
            raise ScenarioError(f'{path}: a suite (experiment.parts) has only description and '
                                f'parts; move {extra} into its parts')
        for part in parts:
            part_path = scenario_path(part)
            if part_path == path:
                raise ScenarioError(f'{path}: a suite cannot list itself as a part')
            _, part_scenario = load_scenario(part)
            if 'parts' in part_scenario['experiment']:
                raise ScenarioError(f'{path}: part {part!r} is a suite itself; list its parts')
        return path, scenario
    for key in ('duration_s', 'evaluation'):
        if key not in exp:
            raise ScenarioError(f'{path}: experiment.{key} is missing')
    if not float(exp['duration_s']) > 0:
        raise ScenarioError(f'{path}: experiment.duration_s must be > 0')
    if importlib.util.find_spec(f'assembly_line_nav.evaluation.{exp["evaluation"]}') is None:
        raise ScenarioError(f'{path}: no evaluation {exp["evaluation"]!r} in '
                            'src/assembly_line_nav/evaluation/')
    controllers = exp.get('controllers', list(CONTROLLERS))
    if (not isinstance(controllers, list) or not controllers
            or not set(controllers) <= set(CONTROLLERS)
            or len(set(controllers)) != len(controllers)):
        raise ScenarioError(f'{path}: experiment.controllers must be a non-empty list of '
                            f'distinct names from {list(CONTROLLERS)}, got {controllers!r}')
    rtf = exp.get('real_time_factor', 0.0)
    if isinstance(rtf, bool) or not isinstance(rtf, int | float) or not rtf >= 0:
        raise ScenarioError(f'{path}: experiment.real_time_factor must be a number >= 0 '
                            f'(0 = as fast as possible), got {rtf!r}')
    owned = sorted(set(exp.get('launch_args') or {}) & set(RUNNER_ARGS))
    if owned:
        raise ScenarioError(f'{path}: launch_args {owned} are set by the runner; use '
                            'experiment.real_time_factor and experiment.controllers instead')
    return path, scenario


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
            'record_file': record, 'compensate': COMPENSATE_ARG[controller],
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


def run_scenario(scenario_path, scenario, args):
    """Run (or re-evaluate) one scenario; returns (exit status, result dict)."""
    name = os.path.splitext(os.path.basename(scenario_path))[0]
    exp = scenario['experiment']
    scenario_controllers = list(exp.get('controllers', list(CONTROLLERS)))
    controllers = args.controllers if args.controllers is not None else scenario_controllers
    rtf = args.rtf if args.rtf is not None else float(exp.get('real_time_factor', 0.0))
    # targets bound the scenario's first controller (compensated unless it says otherwise)
    target_controller = scenario_controllers[0]
    out_dir = os.path.join(args.out, name)
    os.makedirs(out_dir, exist_ok=True)
    evaluation = importlib.import_module(f'assembly_line_nav.evaluation.{exp["evaluation"]}')
    # wall time: twice the sim time, more when the run is asked to go slower than real time
    slowdown = 1.0 / rtf if 0.0 < rtf < 1.0 else 1.0
    timeout = args.timeout or 60.0 + 2.0 * float(exp['duration_s']) * slowdown

    result = {'scenario': name, 'description': exp.get('description', ''),
              'evaluation': exp['evaluation'], 'seed': args.seed,
              'real_time_factor': rtf, 'target_controller': target_controller, 'runs': {}}
    if getattr(args, 'launch_arg', None):
        result['launch_args_given'] = dict(args.launch_arg)
    logs = {}
    ok = True
    for controller in controllers:
        record = os.path.join(out_dir, f'log_{controller}.npz')
        machine = {}
        if args.evaluate_only:
            wall, good, msg = float('nan'), os.path.exists(record), 'no log'
        else:
            print(f'[{name}] running {controller} (real-time factor {rtf:g}) ...', flush=True)
            cpu0 = read_cpu_times()
            record, wall, good, msg = launch_run(scenario_path, scenario, controller, out_dir,
                                                 args.seed, rtf, timeout)
            machine = shares_pct(cpu0, read_cpu_times())
            print(f'[{name}] {controller}: the machine {machine["machine_idle_pct"]:g} % idle, '
                  f'{machine["host_stolen_pct"]:g} % stolen by the host', flush=True)
        if not good:
            print(f'[{name}] {controller} run failed: {msg}', file=sys.stderr)
            result['runs'][controller] = {'ok': False, 'message': msg, **machine}
            ok = False
            continue
        log = RunLog.load(record)
        logs[controller] = log
        diag = log.meta.get('diagnostics', {}).get('line_sim: simulation', {})
        sim_time = float(log.t[-1]) if len(log.t) else 0.0
        result['runs'][controller] = {
            'ok': bool(log.meta.get('complete')), 'wall_time_s': round(wall, 2),
            'sim_time_s': sim_time,
            'achieved_real_time_factor': diag.get('real-time factor (achieved)'),
            'missed_lockstep_commands': diag.get('missed lockstep commands'),
            'refused_wheel_commands': diag.get('refused wheel commands'), **machine}
        if not log.meta.get('complete'):
            ok = False
            print(f'[{name}] {controller} log is incomplete (sim time {sim_time:.2f} s)',
                  file=sys.stderr)
        result[controller] = evaluation.evaluate(log, scenario)
        print(f'[{name}] {controller}: ' + ', '.join(
            f'{k} {v:.4f}' for k, v in result[controller].items()
            if isinstance(v, float)), flush=True)
    metrics_file = os.path.join(out_dir, 'metrics.json')
    result['metrics_file'] = os.path.relpath(metrics_file, ROOT)
    if set(controllers) != set(scenario_controllers) and os.path.exists(metrics_file):
        # A partial run (--controllers) keeps the other controller's numbers.
        with open(metrics_file, encoding='utf-8') as f:
            previous = json.load(f)
        for c in CONTROLLERS:
            if c not in result and c in previous:
                result[c] = previous[c]
    if target_controller in result:
        result['targets'] = check_targets(result[target_controller], exp.get('targets'))
        result['targets_met'] = all(t['met'] for t in result['targets'].values())
    if logs:
        world_path = scenario.get('line_sim', {}).get('world', 'config/worlds/assembly_hall.yaml')
        world = World.load(world_path if os.path.isabs(world_path)
                           else os.path.join(ROOT, world_path))
        result['plots'] = [os.path.relpath(p, ROOT) for p in
                           evaluation.plot(logs, scenario, world, out_dir)]
    with open(metrics_file, 'w', encoding='utf-8') as f:
        json.dump(result, f, indent=2)
    if args.summary:
        print(summary_table(name, result,
                            getattr(evaluation, 'SUMMARY_KEYS', DEFAULT_SUMMARY_KEYS)))
    else:
        print(f'[{name}] metrics: {result["metrics_file"]}; plots: '
              f'{", ".join(result.get("plots", []))}')
    if not ok:
        return 1, result
    if args.check_targets and not result.get('targets_met', True):
        return 1, result
    return 0, result


def merge_suite(name, scenario, part_results):
    """One result of a suite from its parts' results: each controller's metrics, the targets
    and the runs side by side (a metric or target name two parts share gets ``<part>:``)."""
    result = {'scenario': name, 'description': scenario['experiment'].get('description', ''),
              'suite': True, 'parts': list(part_results), 'runs': {}, 'targets': {},
              'plots': []}
    owners = {}
    for part, res in part_results.items():
        for c in CONTROLLERS:
            for key in res.get(c, {}):
                owners.setdefault((c, key), []).append(part)
        for key in res.get('targets', {}):
            owners.setdefault(('targets', key), []).append(part)

    def merged_key(group, key, part):
        return key if len(owners[(group, key)]) == 1 else f'{part}:{key}'

    for part, res in part_results.items():
        for c in CONTROLLERS:
            for key, value in res.get(c, {}).items():
                result.setdefault(c, {})[merged_key(c, key, part)] = value
        for key, target in res.get('targets', {}).items():
            result['targets'][merged_key('targets', key, part)] = dict(
                target, part=part, controller=res.get('target_controller'))
        for c, run in res.get('runs', {}).items():
            result['runs'][f'{part}/{c}'] = run
        result['plots'] += res.get('plots', [])
    result['targets_met'] = all(t['met'] for t in result['targets'].values()) and all(
        'targets' in res for res in part_results.values())
    return result


def run_suite(scenario_path, scenario, args):
    """Run each part of a suite (experiment.parts) as its own scenario, then merge their
    metrics into results/<suite>/metrics.json. Exit status: the worst of the parts'."""
    name = os.path.splitext(os.path.basename(scenario_path))[0]
    status, part_results = 0, {}
    for part in scenario['experiment']['parts']:
        part_path, part_scenario = load_scenario(part)
        apply_launch_args(part_scenario, args.launch_arg)
        print(f'[{name}] part {part}', flush=True)
        part_status, part_results[part] = run_scenario(part_path, part_scenario, args)
        status = max(status, part_status)
    result = merge_suite(name, scenario, part_results)
    out_dir = os.path.join(args.out, name)
    os.makedirs(out_dir, exist_ok=True)
    metrics_file = os.path.join(out_dir, 'metrics.json')
    result['metrics_file'] = os.path.relpath(metrics_file, ROOT)
    with open(metrics_file, 'w', encoding='utf-8') as f:
        json.dump(result, f, indent=2)
    missed = [k for k, t in result['targets'].items() if not t['met']]
    print(f'[{name}] suite of {len(part_results)} parts: metrics {result["metrics_file"]}; '
          + (f'targets missed: {missed}' if missed else 'all targets met'))
    if args.check_targets and not result['targets_met']:
        status = max(status, 1)
    return status


def parse_controllers(text):
    controllers = [c.strip() for c in text.split(',') if c.strip()]
    bad = set(controllers) - set(CONTROLLERS)
    if bad or not controllers:
        raise argparse.ArgumentTypeError(f'unknown controllers {sorted(bad)}; use a '
                                         f'comma-separated subset of {list(CONTROLLERS)}')
    return controllers


def apply_launch_args(scenario, pairs):
    """The command line's (name, value) launch arguments over the scenario's launch_args."""
    if pairs:
        exp = scenario['experiment']
        exp['launch_args'] = dict(exp.get('launch_args') or {}, **dict(pairs))


def parse_launch_arg(text):
    """``NAME:=VALUE`` -> (name, value) of an experiment.launch argument."""
    name, sep, value = text.partition(':=')
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f'expected NAME:=VALUE, got {text!r}')
    if name.strip() in RUNNER_ARGS:
        raise argparse.ArgumentTypeError(f'{name.strip()} is set by the runner (use its option)')
    return name.strip(), value


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scenario', required=True, help='name in config/scenarios or a path')
    ap.add_argument('--controllers', type=parse_controllers, default=None,
                    help='comma-separated subset of compensated,nominal (default: the '
                         "scenario's experiment.controllers, else both)")
    ap.add_argument('--out', default=os.path.join(ROOT, 'results'), help='results directory')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--rtf', type=float, default=None,
                    help="real-time factor, 0 = as fast as possible (default: the scenario's "
                         'experiment.real_time_factor, else 0)')
    ap.add_argument('--timeout', type=float, default=0.0,
                    help='wall seconds per run (default: 60 + 2 x duration, / rtf when rtf < 1)')
    ap.add_argument('--launch-arg', type=parse_launch_arg, action='append', default=[],
                    metavar='NAME:=VALUE',
                    help="an experiment.launch argument over the scenario's launch_args "
                         '(repeatable), e.g. px4flow_bflow_rate:=10 for the firmware default '
                         'rate; recorded in metrics.json as launch_args_given')
    ap.add_argument('--summary', action='store_true', help='print a table of the metrics')
    ap.add_argument('--check-targets', action='store_true',
                    help='exit 1 when the target controller misses a target')
    ap.add_argument('--evaluate-only', action='store_true',
                    help='re-evaluate the logs already in the results directory')
    args = ap.parse_args(argv)
    if args.rtf is not None and not args.rtf >= 0:
        ap.error(f'--rtf must be >= 0, got {args.rtf}')
    try:
        path, scenario = load_scenario(args.scenario)
    except ScenarioError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    apply_launch_args(scenario, args.launch_arg)
    if 'parts' in scenario['experiment']:
        return run_suite(path, scenario, args)
    return run_scenario(path, scenario, args)[0]


if __name__ == '__main__':
    sys.exit(main())
