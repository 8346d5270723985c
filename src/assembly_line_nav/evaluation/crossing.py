"""Evaluation of a crossing: deviation of the robot's centre from the desired path (Figs. 5, 6).

Scenario keys used: ``path_follower.waypoints`` ([x, y, yaw_deg]), ``path_follower.start_time``
and ``experiment.evaluation_params.start_s`` (deviation counted from then; default the
follower's start time).
"""
import math
import os

import numpy as np

from assembly_line_nav.control.path_following import Path
from assembly_line_nav.evaluation import plotting

TARGET_KEYS = ('max_deviation_m', 'rms_deviation_m', 'peak_wheel_torque_nm', 'final_error_m')


def desired_path(scenario):
    wp = scenario['path_follower']['waypoints']
    return Path([[float(x), float(y), math.radians(float(yaw))] for x, y, yaw in wp])


def start_time(scenario):
    params = scenario.get('experiment', {}).get('evaluation_params', {}) or {}
    return float(params.get('start_s', scenario['path_follower'].get('start_time', 0.0)))


def evaluate(log, scenario):
    path = desired_path(scenario)
    t0 = start_time(scenario)
    m = log.window(t0)
    xy = log.xy[m]
    t = log.t[m]
    dev = path.distance(xy)
    k = int(np.argmax(dev))
    goal = path.goal
    to_goal = np.hypot(*(xy - goal[:2]).T)
    within = np.nonzero(to_goal <= 0.02)[0]
    yaw_ref = np.array([path.yaw_at(path.project(p)[0])[0] for p in xy])
    heading = np.degrees(np.abs((log.yaw[m] - yaw_ref + np.pi) % (2 * np.pi) - np.pi))
    peak, steer, drive = log.peak_torques(t0)
    on = log.line_speed > 1e-3
    return {
        'max_deviation_m': float(dev[k]),
        'rms_deviation_m': float(np.sqrt(np.mean(dev ** 2))),
        'time_of_max_deviation_s': float(t[k]),
        'final_error_m': float(to_goal[-1]),
        'time_to_goal_s': float(t[within[0]] - t0) if len(within) else None,
        'max_heading_error_deg': float(heading.max()),
        'peak_wheel_torque_nm': peak,
        'peak_steer_torque_nm': steer,
        'peak_drive_torque_nm': drive,
        'mean_line_speed_mps': float(log.line_speed[on].mean()) if on.any() else 0.0,
    }


def plot(logs, scenario, world, out_dir):
    """path.png (Fig. 6), deviation.png (Fig. 5) and wheel_torque.png of the logs given."""
    from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
    path = desired_path(scenario)
    t0 = start_time(scenario)
    geometry = load_urdf(default_urdf_path())
    names = [n for n in plotting.ORDER if n in logs]
    return [plot_paths(logs, names, path, t0, world, geometry,
                       os.path.join(out_dir, 'path.png')),
            plot_deviation(logs, names, path, t0, scenario,
                           os.path.join(out_dir, 'deviation.png')),
            plot_torques(logs, names, t0, os.path.join(out_dir, 'wheel_torque.png'))]


def plot_paths(logs, names, path, t0, world, geometry, png):
    """Actual against desired path, the line drawn, one panel per controller side by side,
    the footprint every 3 s."""
    fig, axes = plotting.plt.subplots(1, len(names), figsize=(4.0 * len(names) + 1.0, 6.5),
                                      squeeze=False)
    pts = path.points
    lo = pts.min(axis=0) - 0.9
    hi = pts.max(axis=0) + 0.9
    for ax, name in zip(axes[0], names):
        log = logs[name]
        plotting.draw_line(ax, world)
        ax.annotate('', xy=pts[-1], xytext=pts[0],
                    arrowprops={'arrowstyle': '->', 'color': 'k', 'lw': 1.0, 'ls': '--'})
        ax.plot(pts[:, 0], pts[:, 1], 'k--', lw=1.0, label='desired path')
        ax.plot(log.x, log.y, color=plotting.COLORS[name], lw=1.5, label='actual path')
        for ts in np.arange(t0, log.t[-1] + 1e-9, 3.0):
            i = min(int(np.searchsorted(log.t, ts)), len(log.t) - 1)
            plotting.draw_footprint(ax, geometry, log.x[i], log.y[i], log.yaw[i],
                                    plotting.COLORS[name])
        dev = path.distance(log.xy[log.window(t0)]).max()
        ax.set_title(f'{plotting.LABELS[name]}\nmax deviation {100 * dev:.1f} cm')
        ax.set_xlim(min(lo[0], log.x.min() - 0.5), max(hi[0], log.x.max() + 0.5))
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect('equal')
        ax.set_xlabel('map x (m)  [line moves +x]')
        ax.set_ylabel('map y (m)')
        ax.legend(loc='lower right', fontsize=8)
    return plotting.save(fig, png)


def plot_deviation(logs, names, path, t0, scenario, png):
    """Deviation against time (Fig. 5), with the times any wheel stands on the line and the
    scenario's ``max_deviation_m`` target."""
    fig, ax = plotting.plt.subplots(figsize=(8.0, 4.0))
    for name in names:
        log = logs[name]
        m = log.window(t0)
        ax.plot(log.t[m], 100 * path.distance(log.xy[m]), color=plotting.COLORS[name],
                label=plotting.LABELS[name])
    ref = logs.get('compensated', logs[names[0]])
    any_on = ref.on_line.any(axis=1)
    ax.fill_between(ref.surface_t, 0, 1, where=any_on, transform=ax.get_xaxis_transform(),
                    color='tab:orange', alpha=0.15, label='a wheel on the line (compensated)')
    target = scenario.get('experiment', {}).get('targets', {}).get('max_deviation_m')
    if target:
        ax.axhline(100 * target, color='k', ls='--', lw=0.8, label='target (compensated)')
    ax.set_xlabel('sim time (s)')
    ax.set_ylabel('deviation of the centre from the path (cm)')
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return plotting.save(fig, png)


def plot_torques(logs, names, t0, path):
    plt = plotting.plt
    fig, axes = plt.subplots(2, 1, figsize=(8.0, 5.0), sharex=True)
    for name in names:
        log = logs[name]
        m = log.effort_t >= t0
        steer = [k for k, n in enumerate(log.effort_names) if 'rotation' in n]
        drive = [k for k, n in enumerate(log.effort_names) if 'wheel' in n]
        for ax, idx in zip(axes, (steer, drive)):
            ax.plot(log.effort_t[m], np.abs(log.effort[m][:, idx]).max(axis=1),
                    color=plotting.COLORS[name], lw=0.8, label=plotting.LABELS[name])
    axes[0].set_ylabel('max |steer torque| (N m)')
    axes[1].set_ylabel('max |drive torque| (N m)')
    axes[1].set_xlabel('sim time (s)')
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    return plotting.save(fig, path)
