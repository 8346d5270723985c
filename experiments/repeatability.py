#!/usr/bin/env python3
"""Run one lock-stepped scenario several times and check that the runs are bit-for-bit equal.

    experiments/repeatability.py [--scenario traverse_short] [--runs 2] [--seed 0] [--keep DIR]

Each run is a plain ``experiments/run_experiment.py --scenario <name>`` (both controllers of the
scenario) into a results directory of its own. Then, for every controller, the recorder's logs
of all runs are compared array by array with the first run's (exact equality, no tolerance:
ground truth, efforts, surface velocity, commands and whatever sensing arrays were logged, and
the log's meta data except the diagnostics: those are the last /diagnostics messages that came
in before the run ended, snapshots taken at wall-clock moments), and so are the metrics. Prints
each run's metrics side by side and every difference found.
Run inside the built workspace (roslaunch on PATH), one scenario at a time.

Exit status: 0 when all runs completed, none missed a lockstep command, and logs and metrics
are identical; 1 otherwise; 2 for bad arguments.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

from assembly_line_nav.evaluation.repeatability import (
    compare_logs,
    compare_metrics,
    load_log,
    lockstep_misses,
)
from assembly_line_nav.evaluation.report import CONTROLLERS

HERE = os.path.dirname(os.path.abspath(__file__))


def run_once(scenario, seed, out_dir):
    cmd = [sys.executable, os.path.join(HERE, 'run_experiment.py'), '--scenario', scenario,
           '--seed', str(seed), '--out', out_dir]
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          check=False)
    return proc.returncode, proc.stdout


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--scenario', default='traverse_short')
    ap.add_argument('--runs', type=int, default=2)
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--keep', help='write the runs under this directory (default: a temporary '
                                   'one, removed afterwards)')
    args = ap.parse_args(argv)
    if args.runs < 2:
        ap.error('--runs must be at least 2')
    name = os.path.splitext(os.path.basename(args.scenario))[0]
    base = args.keep or tempfile.mkdtemp(prefix='repeatability_')
    ok = True
    try:
        results = []
        for k in range(args.runs):
            out_dir = os.path.join(base, f'run{k + 1}')
            print(f'run {k + 1} of {args.runs}: {name}, seed {args.seed} ...', flush=True)
            status, output = run_once(args.scenario, args.seed, out_dir)
            if status != 0:
                print(output)
                print(f'run {k + 1} failed (exit {status})')
                return 1
            with open(os.path.join(out_dir, name, 'metrics.json'), encoding='utf-8') as f:
                metrics = json.load(f)
            logs = {c: load_log(os.path.join(out_dir, name, f'log_{c}.npz'))
                    for c in CONTROLLERS if c in metrics}
            results.append((metrics, logs))
        first_metrics, first_logs = results[0]
        for c, log in first_logs.items():
            print(f'\n{c}:')
            keys = [k for k, v in first_metrics[c].items() if isinstance(v, int | float)]
            print(f'{"metric":<26}' + ''.join(f'{"run " + str(k + 1):>16}'
                                              for k in range(args.runs)))
            for key in keys:
                print(f'{key:<26}' + ''.join(f'{m[c].get(key, float("nan")):>16.10f}'
                                              for m, _ in results))
            for k, (metrics, logs) in enumerate(results):
                sim_misses, ctrl_misses = lockstep_misses(logs[c])
                rows = {key: len(v) for key, v in logs[c].items() if key != 'meta' and len(v)}
                print(f'run {k + 1}: missed lockstep commands {sim_misses}, controller input '
                      f'misses {ctrl_misses}, rows {rows}')
                if sim_misses or ctrl_misses:
                    ok = False
                    print(f'run {k + 1}: NOT lock-stepped throughout (misses above)')
                if k == 0:
                    continue
                differ = compare_metrics(first_metrics[c], metrics[c])
                diffs = compare_logs(log, logs[c])
                if differ:
                    print(f'run {k + 1}: metrics differ from run 1: {differ}')
                for d in diffs:
                    print(f'run {k + 1}: log differs from run 1: {d}')
                if differ or diffs:
                    ok = False
        print(f'\n{name}: {args.runs} runs ' + ('IDENTICAL (logs and metrics bit for bit)'
                                              if ok else 'DIFFER'))
        return 0 if ok else 1
    finally:
        if not args.keep:
            shutil.rmtree(base, ignore_errors=True)


if __name__ == '__main__':
    sys.exit(main())
