"""Evaluation of localization on a moving floor (issue 5): estimated against true track.

Reads the run's localization log (``log_<controller>_localization.npz`` beside the main log,
written by experiments/localization_recorder; checked against the main log's ground truth) and,
for each part named in ``experiment.evaluation_params.parts`` (``{name: [t_start, t_end]}``, s
sim), computes against the ground truth interpolated at the scan matcher's stamps (scan rate):
``pose_rms_m``, ``pose_max_m``, ``heading_rms_deg``, ``velocity_rms_mps`` (scan matcher), the
same for the fused /localization/odom (``fused_*``), ``converge_time_s`` (from the part's first
scan matcher pose to the first one after which every position error is at most
``evaluation_params.converged_m``, 0.02 m; infinite if the last one is worse), and, for parts
listed in ``evaluation_params.odometry_parts``, the error of the nominal and of the rectified
odometry over the part (``odom_nominal_error_m``, ``odom_rectified_error_m``, with
``distance_carried_m``).
Flattened metric names are ``<part>.<metric>`` so that targets can name them.
"""
import math
import os

import numpy as np

from assembly_line_nav.evaluation import plotting


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def _interp_pose(t_src, pose, t):
    x = np.interp(t, t_src, pose[:, 0])
    y = np.interp(t, t_src, pose[:, 1])
    yaw = np.interp(t, t_src, np.unwrap(pose[:, 2]))
    return np.stack([x, y, _wrap(yaw)], axis=1)


def localization_log_path(log):
    """Where localization_recorder wrote the run's localization log: beside the main log,
    ``<main log without .npz>_localization.npz``."""
    return os.path.splitext(log.path)[0] + '_localization.npz'


def find_localization_log(log, scenario):
    """The run's localization log (:func:`localization_log_path`), checked against the main
    log: both recorders heard the same /ground_truth/odom. (Pairing by ground truth alone
    took another scenario's log when two runs had the same ground truth.)"""
    path = localization_log_path(log)
    if not log.path or not os.path.exists(path):
        raise FileNotFoundError(f'no localization log {path!r} beside the run\'s log (is '
                                'experiments/localization_sim.launch in extra_launch?)')
    d = np.load(path)
    truth = d['truth']
    t = log.t[(log.t >= truth[0, 0]) & (log.t <= truth[-1, 0])] if len(truth) >= 2 else []
    if len(t) < 0.5 * len(log.t):
        raise FileNotFoundError(f'{path} covers too little of the run')
    err = float(np.max(np.abs(np.interp(t, truth[:, 0], truth[:, 1]) - np.interp(t, log.t, log.x))
                       + np.abs(np.interp(t, truth[:, 0], truth[:, 2])
                                - np.interp(t, log.t, log.y))))
    if err > 1e-3:
        raise FileNotFoundError(f'{path} does not match the run (its ground truth differs by '
                                f'{err:.3g} m)')
    return d


def _errors(log, est, t0, t1):
    """Pose and heading errors of an (N, 4+) estimate [t, x, y, yaw, ...] in [t0, t1]."""
    m = (est[:, 0] >= max(t0, log.t[0])) & (est[:, 0] <= min(t1, log.t[-1]))
    t = est[m, 0]
    truth = _interp_pose(log.t, np.stack([log.x, log.y, log.yaw], axis=1), t)
    d = np.hypot(est[m, 1] - truth[:, 0], est[m, 2] - truth[:, 1])
    h = np.abs(_wrap(est[m, 3] - truth[:, 2]))
    return t, d, h, truth


def _velocity_rms(log, t, v):
    true_v = np.stack([np.interp(t, log.t, log.twist[:, i]) for i in range(2)], axis=1)
    return float(np.sqrt(np.mean(np.sum((v[:, :2] - true_v) ** 2, axis=1))))


def _relative(a0, a1):
    c, s = math.cos(a0[2]), math.sin(a0[2])
    d = a1[:2] - a0[:2]
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


def convergence_time(t, d, bound):
    """Seconds from ``t[0]`` to the first sample after which every error ``d`` is <= bound
    (0 if all are; inf if the last is not)."""
    bad = np.flatnonzero(np.asarray(d) > bound)
    if not len(bad):
        return 0.0
    if bad[-1] == len(d) - 1:
        return float('inf')
    return float(t[bad[-1] + 1] - t[0])


def odometry_errors(log, loc, t0, t1):
    """Error of the odometry displacement over [t0, t1], in the robot frame at t0."""
    truth = np.stack([log.x, log.y, log.yaw], axis=1)
    g0, g1 = _interp_pose(log.t, truth, np.array([t0, t1]))
    rel_true = _relative(g0, g1)
    out = {'distance_carried_m': float(np.hypot(*rel_true))}
    for key, name in (('odom_nominal', 'odom_nominal_error_m'), ('odom', 'odom_rectified_error_m')):
        o = loc[key]
        if len(o) < 2:
            out[name] = float('nan')
            continue
        o0, o1 = _interp_pose(o[:, 0], o[:, 1:4], np.array([t0, t1]))
        out[name] = float(np.hypot(*(_relative(o0, o1) - rel_true)))
    return out


def evaluate(log, scenario):
    params = scenario.get('experiment', {}).get('evaluation_params', {}) or {}
    parts = params.get('parts') or {'all': [0.0, float(log.t[-1])]}
    odom_parts = set(params.get('odometry_parts', []))
    converged_m = float(params.get('converged_m', 0.02))
    loc = find_localization_log(log, scenario)
    scan, vel, fused = loc['scan_pose'], loc['scan_velocity'], loc['fused']
    metrics = {}
    for part, (t0, t1) in parts.items():
        t0, t1 = float(t0), float(t1)
        t, d, h, _ = _errors(log, scan, t0, t1)
        res = {'samples': int(len(t))}
        if len(t):
            res.update(pose_rms_m=float(np.sqrt(np.mean(d ** 2))), pose_max_m=float(d.max()),
                       heading_rms_deg=float(np.degrees(np.sqrt(np.mean(h ** 2)))),
                       converge_time_s=convergence_time(t, d, converged_m),
                       degenerate_fraction=float(np.mean(scan[(scan[:, 0] >= t0)
                                                              & (scan[:, 0] <= t1), 7])))
        mv = (vel[:, 0] >= t0) & (vel[:, 0] <= t1) if len(vel) else np.zeros(0, bool)
        if mv.any():
            res['velocity_rms_mps'] = _velocity_rms(log, vel[mv, 0], vel[mv, 1:3])
        if len(fused):
            tf, df, hf, _ = _errors(log, fused, t0, t1)
            if len(tf):
                mf = (fused[:, 0] >= t0) & (fused[:, 0] <= t1)
                res.update(fused_pose_rms_m=float(np.sqrt(np.mean(df ** 2))),
                           fused_pose_max_m=float(df.max()),
                           fused_heading_rms_deg=float(np.degrees(np.sqrt(np.mean(hf ** 2)))),
                           fused_velocity_rms_mps=_velocity_rms(log, fused[mf, 0],
                                                                fused[mf, 4:6]))
        if part in odom_parts:
            res.update(odometry_errors(log, loc, t0, t1))
        for k, v in res.items():
            metrics[f'{part}.{k}'] = v
    return metrics


def plot(logs, scenario, world, out_dir):
    plt = plotting.plt
    params = scenario.get('experiment', {}).get('evaluation_params', {}) or {}
    out = []
    for name, log in logs.items():
        loc = find_localization_log(log, scenario)
        parts = params.get('parts') or {'all': [0.0, float(log.t[-1])]}
        for part, (t0, t1) in parts.items():
            fig, axes = plt.subplots(1, 2, figsize=(12.0, 5.0))
            m = log.window(float(t0), float(t1))
            ax = axes[0]
            plotting.draw_line(ax, world)
            ax.plot(log.x[m], log.y[m], 'k-', lw=2.0, label='ground truth')
            for key, style, label in (('scan_pose', 'tab:blue', 'scan matcher'),
                                      ('fused', 'tab:green', 'fused'),
                                      ('odom_nominal', 'tab:red', 'nominal odometry')):
                e = loc[key]
                if not len(e):
                    continue
                me = (e[:, 0] >= float(t0)) & (e[:, 0] <= float(t1))
                if key == 'odom_nominal' and me.any():
                    # odometry lives in odom: anchor it at the true pose at the part's start
                    g0 = _interp_pose(log.t, np.stack([log.x, log.y, log.yaw], 1),
                                      np.array([e[me][0, 0]]))[0]
                    o = e[me, 1:4] - e[me][0, 1:4]
                    c, s = math.cos(g0[2] - e[me][0, 3]), math.sin(g0[2] - e[me][0, 3])
                    xy = o[:, :2] @ np.array([[c, s], [-s, c]]) + g0[:2]
                    ax.plot(xy[:, 0], xy[:, 1], color=style, lw=1.0, ls='--', label=label)
                elif me.any():
                    ax.plot(e[me, 1], e[me, 2], color=style, lw=1.0, label=label)
            if m.any():
                pad = 0.5
                ax.set_xlim(log.x[m].min() - pad, log.x[m].max() + pad)
                ax.set_ylim(log.y[m].min() - pad, log.y[m].max() + pad)
            ax.set_aspect('equal')
            ax.set_xlabel('map x (m)')
            ax.set_ylabel('map y (m)')
            ax.set_title(f'{part}: estimated vs true track')
            ax.legend(fontsize=8)
            ax = axes[1]
            for key, color, label in (('scan_pose', 'tab:blue', 'scan matcher'),
                                      ('fused', 'tab:green', 'fused')):
                e = loc[key]
                if not len(e):
                    continue
                t, d, _, _ = _errors(log, e, float(t0), float(t1))
                ax.plot(t, 100 * d, color=color, lw=1.0, label=label)
            ax.set_xlabel('sim time (s)')
            ax.set_ylabel('position error (cm)')
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
            out.append(plotting.save(fig, os.path.join(out_dir, f'track_{part}_{name}.png')))
    return out
