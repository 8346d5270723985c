"""Evaluation of a position hold: drift from the goal pose while the line starts and stops
(Fig. 7). Scenario keys used: ``path_follower.waypoints`` (the last one is the goal) and
``experiment.evaluation_params.start_s`` (drift counted from then; default 0.5 s).
"""
import math
import os

import numpy as np

from assembly_line_nav.evaluation import plotting
from assembly_line_nav.evaluation.crossing import plot_torques

TARGET_KEYS = ('max_drift_m', 'max_heading_drift_deg', 'peak_wheel_torque_nm', 'rms_drift_m')


def goal_pose(scenario):
    x, y, yaw = scenario['path_follower']['waypoints'][-1]
    return float(x), float(y), math.radians(float(yaw))


def start_time(scenario):
    params = scenario.get('experiment', {}).get('evaluation_params', {}) or {}
    return float(params.get('start_s', 0.5))


def drift(log, goal):
    d = np.hypot(log.x - goal[0], log.y - goal[1])
    h = np.degrees(np.abs((log.yaw - goal[2] + np.pi) % (2 * np.pi) - np.pi))
    return d, h


def line_switches(log):
    """Number of on/off switches of the line seen in the log (half the on speed threshold)."""
    s = log.line_speed
    if not len(s) or s.max() <= 0:
        return 0
    on = s > 0.5 * s.max()
    return int(np.count_nonzero(on[1:] != on[:-1]))


def evaluate(log, scenario):
    goal = goal_pose(scenario)
    t0 = start_time(scenario)
    m = log.window(t0)
    d, h = drift(log, goal)
    d, h = d[m], h[m]
    peak, steer, drive = log.peak_torques(t0)
    wheels_on = log.on_line[len(log.on_line) // 2].tolist() if len(log.on_line) else []
    return {
        'max_drift_m': float(d.max()),
        'rms_drift_m': float(np.sqrt(np.mean(d ** 2))),
        'final_drift_m': float(d[-1]),
        'max_heading_drift_deg': float(h.max()),
        'line_switches': line_switches(log),
        'wheels_on_line': wheels_on,
        'peak_wheel_torque_nm': peak,
        'peak_steer_torque_nm': steer,
        'peak_drive_torque_nm': drive,
    }


def plot(logs, scenario, world, out_dir):
    plt = plotting.plt
    goal = goal_pose(scenario)
    t0 = start_time(scenario)
    names = [n for n in plotting.ORDER if n in logs]
    targets = scenario.get('experiment', {}).get('targets', {})
    out = []

    fig, axes = plt.subplots(2, 1, figsize=(8.0, 6.0), sharex=True)
    for name in names:
        log = logs[name]
        m = log.window(t0)
        d, h = drift(log, goal)
        # log scale: both controllers on one plot although they differ by orders of magnitude
        axes[0].plot(log.t[m], np.maximum(100 * d[m], 1e-3), color=plotting.COLORS[name],
                     label=plotting.LABELS[name])
        axes[1].plot(log.t[m], np.maximum(h[m], 1e-4), color=plotting.COLORS[name],
                     label=plotting.LABELS[name])
    if targets.get('max_drift_m'):
        axes[0].axhline(100 * targets['max_drift_m'], color='k', ls='--', lw=0.8,
                        label='target (compensated)')
    if targets.get('max_heading_drift_deg'):
        axes[1].axhline(targets['max_heading_drift_deg'], color='k', ls='--', lw=0.8,
                        label='target (compensated)')
    ref = logs[names[-1]]
    twin = axes[0].twinx()
    twin.plot(ref.line_t, ref.line_speed, color='tab:orange', lw=1.0, alpha=0.8)
    twin.set_ylabel('line speed (m/s)', color='tab:orange')
    axes[0].set_ylabel('position drift (cm, log)')
    axes[0].set_yscale('log')
    axes[1].set_ylabel('heading drift (deg, log)')
    axes[1].set_yscale('log')
    axes[1].set_xlabel('sim time (s)')
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc='upper left')
    out.append(plotting.save(fig, os.path.join(out_dir, 'drift.png')))

    fig, axes = plt.subplots(1, len(names), figsize=(5.0 * len(names), 5.0), squeeze=False)
    for ax, name in zip(axes[0], names):
        log = logs[name]
        m = log.window(t0)
        reach = max(0.02, float(np.max(np.hypot(log.x[m] - goal[0], log.y[m] - goal[1]))) * 1.2)
        plotting.draw_line(ax, world)
        ax.plot(log.x[m], log.y[m], color=plotting.COLORS[name], lw=1.0, label='robot centre')
        ax.plot(goal[0], goal[1], 'r+', ms=12, label='goal')
        ax.set_xlim(goal[0] - reach, goal[0] + reach)
        ax.set_ylim(goal[1] - reach, goal[1] + reach)
        ax.set_aspect('equal')
        ax.set_title(f'{plotting.LABELS[name]}')
        ax.set_xlabel('map x (m)  [line moves +x]')
        ax.set_ylabel('map y (m)')
        ax.legend(fontsize=8)
    out.append(plotting.save(fig, os.path.join(out_dir, 'path.png')))
    out.append(plot_torques(logs, names, t0, os.path.join(out_dir, 'wheel_torque.png')))
    return out
