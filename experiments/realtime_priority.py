#!/usr/bin/env python3
"""The on-board loop at real time under the normal scheduler and under SCHED_FIFO, in turns.

    python experiments/realtime_priority.py [--scenario hold_on_onboard] [--seeds 0 1 2]
        [--priorities 20 0] [--out results/realtime_priority]

For each seed it runs the scenario (compensated, at the scenario's real-time factor) once per
priority, one after the other, through run_experiment.py with
``--launch-arg realtime_priority:=P`` (0 = the normal scheduler; launch/realtime.launch). It
prints one line per run (its max drift or max deviation, the achieved real-time factor and
the share of the machine the host stole), then the worst run per priority, and plots the drift
of every run against time, one panel per priority (hold scenarios): ``<out>/<scenario>.png``.
Runs vary: the loop is not lock-stepped at real time, so give several seeds.
"""
import argparse
import json
import os
import subprocess
import sys

import numpy as np
import yaml

from assembly_line_nav.evaluation import hold, plotting
from assembly_line_nav.evaluation.run_log import RunLog

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
#: what each evaluation's runs are scored by here (the first target of the on-board scenarios)
SCORE = {'hold': 'max_drift_m', 'crossing': 'max_deviation_m'}


def run_one(scenario, seed, priority, out):
    cmd = [sys.executable, os.path.join(HERE, 'run_experiment.py'), '--scenario', scenario,
           '--controllers', 'compensated', '--seed', str(seed), '--out', out,
           '--launch-arg', f'realtime_priority:={priority}']
    proc = subprocess.run(cmd, capture_output=True, text=True)
    path = os.path.join(out, scenario, 'metrics.json')
    if not os.path.exists(path):
        sys.exit(f'{scenario} seed {seed} priority {priority}: no metrics (exit '
                 f'{proc.returncode}):\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}')
    with open(path) as f:
        return json.load(f)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--scenario', default='hold_on_onboard')
    ap.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    ap.add_argument('--priorities', type=int, nargs='+', default=[20, 0])
    ap.add_argument('--out', default=os.path.join(ROOT, 'results', 'realtime_priority'))
    ap.add_argument('--plot-only', action='store_true',
                    help='no runs: table and plot from the runs already in --out')
    args = ap.parse_args(argv)

    results = {p: [] for p in args.priorities}
    for seed in args.seeds:
        for p in args.priorities:
            out = os.path.join(args.out, f'priority_{p}_seed_{seed}')
            if args.plot_only:
                with open(os.path.join(out, args.scenario, 'metrics.json')) as f:
                    m = json.load(f)
            else:
                m = run_one(args.scenario, seed, p, out)
            key = SCORE[m['evaluation']]
            run = m['runs']['compensated']
            value = m['compensated'][key]
            results[p].append((seed, value, os.path.join(out, args.scenario,
                                                          'log_compensated.npz')))
            print(f'{args.scenario} seed {seed} realtime_priority {p:2d}: {key} '
                  f'{100 * value:.2f} cm, real-time factor {run["achieved_real_time_factor"]}, '
                  f'{run.get("host_stolen_pct", float("nan")):.0f} % stolen by the host',
                  flush=True)
    for p, rows in results.items():
        values = [v for _, v, _ in rows]
        print(f'realtime_priority {p:2d}: worst {100 * max(values):.2f} cm, median '
              f'{100 * float(np.median(values)):.2f} cm over {len(values)} runs')

    if m['evaluation'] != 'hold':
        print('plot: only for hold scenarios (drift against time)')
        return
    with open(os.path.join(ROOT, 'config', 'scenarios', args.scenario + '.yaml')) as f:
        scenario = yaml.safe_load(f)
    goal = hold.goal_pose(scenario)
    target = scenario['experiment'].get('targets', {}).get('max_drift_m')
    plt = plotting.plt
    fig, axes = plt.subplots(1, len(results), figsize=(6.0 * len(results), 4.0), sharey=True,
                             squeeze=False)
    for ax, (p, rows) in zip(axes[0], results.items()):
        for seed, value, log_path in rows:
            log = RunLog.load(log_path)
            ax.plot(log.t, 100 * hold.drift(log, goal)[0], lw=1.0,
                    label=f'seed {seed}: {100 * value:.2f} cm')
        if target:
            ax.axhline(100 * target, color='k', ls='--', lw=0.8, label='target')
        ax.set_title('normal scheduler' if p == 0 else f'SCHED_FIFO priority {p}')
        ax.set_xlabel('sim time (s)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc='upper left')
    axes[0][0].set_ylabel('drift from the goal (cm)')
    fig.suptitle(f'{args.scenario} at real time, 2 cores')
    path = plotting.save(fig, os.path.join(args.out, f'{args.scenario}.png'))
    print(f'plot: {path}')


if __name__ == '__main__':
    main()
