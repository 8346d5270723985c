"""Evaluation of a car-relative goal (issue 12): the robot's pose relative to the true car.

Reads the run's car log (``log_<controller>_car_goal.npz`` beside the main log, written by
experiments/car_goal_recorder: line_sim's ground truth of the cars, the tracker's /cars and the
robot's ground truth) and the scenario's goal (``path_follower.car_goal``: car, x_m, y_m,
yaw_deg). The goal's car is the true car nearest the robot at ``evaluation_params.start_s``.
At every ground-truth robot pose from ``start_s`` on, the robot's pose relative to the true
car (interpolated at its stamp) is compared with the offset:

- ``time_to_goal_s``: from ``start_s`` to the first pose within ``reached_m`` (0.02 m) of the
  offset (inf if never);
- ``crossing_max_deviation_m`` / ``crossing_rms_deviation_m``: over the approach (start_s to
  that moment), the distance of the relative position from the straight approach in the car's
  frame (the follower's path: from the relative pose at ``start_s`` to the offset);
- ``riding_rel_pos_rms_m`` / ``riding_rel_pos_max_m`` / ``riding_rel_yaw_rms_deg`` /
  ``riding_rel_yaw_max_deg``: from ``settle_s`` (2 s) after reaching the goal to the end of
  the run, the relative position error (m) and heading error (deg);
- ``car_speed_min_mps`` / ``car_speed_max_mps`` (while moving) and ``car_stops`` over the
  riding part, from the true car;
- the tracker against the true car, at its stamps, for the goal's car after its track's
  first ``settle_s``: ``tracker_along_rms_m``, ``tracker_across_rms_m``,
  ``tracker_yaw_rms_deg``, ``tracker_speed_rms_mps``, ``tracker_ids`` (ids that tracked it);
- ``peak_wheel_torque_nm`` over the run.
"""
import math
import os

import numpy as np

from assembly_line_nav.evaluation import plotting

TARGET_KEYS = ('riding_rel_pos_rms_m', 'riding_rel_pos_max_m', 'riding_rel_yaw_rms_deg')
SUMMARY_KEYS = ('time_to_goal_s', 'crossing_max_deviation_m', 'riding_rel_pos_rms_m',
                'riding_rel_pos_max_m', 'riding_rel_yaw_rms_deg', 'tracker_along_rms_m')


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def params(scenario):
    p = scenario.get('experiment', {}).get('evaluation_params', {}) or {}
    return (float(p.get('start_s', 2.0)), float(p.get('reached_m', 0.02)),
            float(p.get('settle_s', 2.0)))


def goal_offset(scenario):
    g = scenario['path_follower']['car_goal']
    return np.array([float(g.get('x_m', 0.0)), float(g.get('y_m', 0.0)),
                     math.radians(float(g.get('yaw_deg', 0.0)))])


def car_log_path(log):
    return os.path.splitext(log.path)[0] + '_car_goal.npz'


def true_car_track(d, k):
    """(t, x, y, yaw) arrays of true car k."""
    rows = d['truth_cars']
    rows = rows[rows[:, 1] == k]
    _, first = np.unique(rows[:, 0], return_index=True)   # line_sim repeats t0 at start-up
    rows = rows[first]
    return rows[:, 0], rows[:, 2], rows[:, 3], np.unwrap(rows[:, 4])


def relative(car_xy_yaw, robot):
    """(N, 3) robot poses (x, y, yaw arrays) in the frames of the car poses."""
    cx, cy, cyaw = car_xy_yaw
    rx, ry, ryaw = robot
    c, s = np.cos(cyaw), np.sin(cyaw)
    dx, dy = rx - cx, ry - cy
    return np.stack([c * dx + s * dy, -s * dx + c * dy, _wrap(ryaw - cyaw)], axis=1)


def segment_distance(points, a, b):
    """Distance of points (N, 2) from the segment a-b."""
    ab = b - a
    u = np.clip(((points - a) @ ab) / max(ab @ ab, 1e-12), 0.0, 1.0)
    return np.hypot(*(points - (a + u[:, None] * ab)).T)


def _goal_car(d, log, t0):
    ks = np.unique(d['truth_cars'][:, 1]).astype(int)
    rx, ry = np.interp(t0, log.t, log.x), np.interp(t0, log.t, log.y)

    def dist(k):
        t, x, y, _ = true_car_track(d, k)
        return math.hypot(np.interp(t0, t, x) - rx, np.interp(t0, t, y) - ry)
    return int(min(ks, key=dist))


def _tracker_errors(d, k, settle_s):
    t, x, y, yaw = true_car_track(d, k)
    tr = d['tracked']
    if len(tr) == 0:
        return {'tracker_ids': []}
    tx, ty = np.interp(tr[:, 0], t, x), np.interp(tr[:, 0], t, y)
    near = np.hypot(tr[:, 2] - tx, tr[:, 3] - ty) < 1.0
    tr, tx, ty = tr[near], tx[near], ty[near]
    if len(tr) == 0:
        return {'tracker_ids': []}
    tr_yaw = np.interp(tr[:, 0], t, yaw)
    keep = tr[:, 0] >= tr[0, 0] + settle_s
    c, s = np.cos(tr_yaw), np.sin(tr_yaw)
    ex, ey = tr[:, 2] - tx, tr[:, 3] - ty
    vt = np.gradient(x, t) if len(t) > 2 else np.zeros_like(t)
    true_v = np.interp(tr[:, 0], t, vt)

    def rms(a):
        return float(np.sqrt(np.mean(a[keep] ** 2))) if keep.any() else math.inf
    return {'tracker_along_rms_m': rms(c * ex + s * ey),
            'tracker_across_rms_m': rms(-s * ex + c * ey),
            'tracker_yaw_rms_deg': math.degrees(rms(_wrap(tr[:, 4] - tr_yaw))),
            'tracker_speed_rms_mps': rms(np.hypot(tr[:, 5], tr[:, 6]) - np.abs(true_v)),
            'tracker_ids': sorted({int(i) for i in tr[:, 1]}),
            'tracker_length_m': float(tr[-1, 8]), 'tracker_width_m': float(tr[-1, 9])}


def relative_errors(log, scenario):
    """(t, relative poses (N, 3), offset, car track) from start_s on."""
    d = np.load(car_log_path(log))
    t0, _, _ = params(scenario)
    k = _goal_car(d, log, t0)
    ct, cx, cy, cyaw = true_car_track(d, k)
    m = (log.t >= max(t0, ct[0])) & (log.t <= ct[-1])
    t = log.t[m]
    car = (np.interp(t, ct, cx), np.interp(t, ct, cy), np.interp(t, ct, cyaw))
    rel = relative(car, (log.x[m], log.y[m], log.yaw[m]))
    return t, rel, goal_offset(scenario), d, k, (ct, cx, cy, cyaw)


def evaluate(log, scenario):
    t0, reached_m, settle_s = params(scenario)
    t, rel, off, d, k, (ct, cx, _, _) = relative_errors(log, scenario)
    pos_err = np.hypot(rel[:, 0] - off[0], rel[:, 1] - off[1])
    yaw_err = np.degrees(np.abs(_wrap(rel[:, 2] - off[2])))
    hit = np.flatnonzero(pos_err <= reached_m)
    out = {'goal_car': k}
    if len(hit) == 0:
        out.update(time_to_goal_s=math.inf, riding_rel_pos_rms_m=math.inf,
                   riding_rel_pos_max_m=math.inf, riding_rel_yaw_rms_deg=math.inf)
        return out
    t_reach = float(t[hit[0]])
    approach = t <= t_reach
    dev = segment_distance(rel[approach, :2], rel[0, :2], off[:2])
    riding = t >= t_reach + settle_s
    speed = np.abs(np.gradient(cx, ct))
    ride_speed = speed[ct >= t_reach + settle_s]
    moving = ride_speed > 0.02
    out.update(
        time_to_goal_s=t_reach - t0,
        crossing_max_deviation_m=float(dev.max()),
        crossing_rms_deviation_m=float(np.sqrt(np.mean(dev ** 2))),
        riding_s=float(t[riding][-1] - t[riding][0]) if riding.any() else 0.0,
        riding_rel_pos_rms_m=float(np.sqrt(np.mean(pos_err[riding] ** 2))),
        riding_rel_pos_max_m=float(pos_err[riding].max()),
        riding_rel_yaw_rms_deg=float(np.sqrt(np.mean(yaw_err[riding] ** 2))),
        riding_rel_yaw_max_deg=float(yaw_err[riding].max()),
        car_speed_min_mps=float(ride_speed[moving].min()) if moving.any() else 0.0,
        car_speed_max_mps=float(ride_speed.max()) if len(ride_speed) else 0.0,
        car_stops=int(np.count_nonzero(np.diff(moving.astype(int)) < 0)),
        peak_wheel_torque_nm=log.peak_torques(t0)[0])
    out.update(_tracker_errors(d, k, settle_s))
    return out


def plot(logs, scenario, world, out_dir):
    plt = plotting.plt
    out = []
    for name, log in logs.items():
        t, rel, off, d, k, (ct, cx, cy, _) = relative_errors(log, scenario)
        pos_err = np.hypot(rel[:, 0] - off[0], rel[:, 1] - off[1])
        fig, axes = plt.subplots(3, 1, figsize=(8.0, 8.0))
        ax = axes[0]
        plotting.draw_line(ax, world)
        ax.plot(cx, cy, color='tab:blue', lw=1.0, label='car centre (truth)')
        tr = d['tracked']
        if len(tr):
            ax.plot(tr[:, 2], tr[:, 3], '.', ms=1.0, color='tab:red', label='car track')
        ax.plot(log.x, log.y, color=plotting.COLORS.get(name, 'k'), label='robot (truth)')
        ax.set_aspect('equal')
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m)')
        ax.legend(fontsize=7, loc='upper right')
        axes[1].semilogy(t, np.maximum(100 * pos_err, 1e-3), label='position error to the goal')
        axes[1].axhline(1.0, color='k', ls='--', lw=0.8, label='1 cm')
        axes[1].set_ylabel('relative error (cm)')
        axes[1].legend(fontsize=7)
        speed = np.abs(np.gradient(cx, ct))
        axes[2].plot(ct, speed, color='tab:orange', label='car speed (truth)')
        axes[2].plot(t, np.degrees(np.abs(_wrap(rel[:, 2] - off[2]))), color='tab:purple',
                     label='relative heading error (deg)')
        axes[2].set_xlabel('sim time (s)')
        axes[2].legend(fontsize=7)
        out.append(plotting.save(fig, os.path.join(out_dir, f'car_goal_{name}.png')))
    return out
