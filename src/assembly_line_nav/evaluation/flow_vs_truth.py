"""Evaluation of optic-flow surface sensing against ground truth (paper Fig. 4; issue 4, item 5).

The robot holds a pose with all four wheels on the line while the line rests, starts, runs and
stops again (``line_sim.line_speed.schedule``). The log holds the estimator's outputs (the
filtered belt velocity ``line_velocity``, the fused unfiltered measurement ``line_velocity_raw``,
the per-wheel ``/base/surface_velocity`` with its ``line_moving`` and ``stale`` flags), the
px4flow_node's twists, the treadmill encoder and the ground truth (``/ground_truth/line_velocity``).

Definitions (all times sim seconds, evaluated from ``evaluation_params.start_s`` on):

* **Truth.** From the schedule and ``ramp_time``: an off -> on switch at ``t_on`` starts the
  motion (the ramp up begins there); an on -> off switch at ``t_off`` begins the ramp down and
  the line is at rest from ``t_rest = t_off + ramp_time`` on. The line *moves* on
  ``[t_on, t_rest)`` and *rests* otherwise.
* **Flag.** ``line_moving`` of /base/surface_velocity, OR over the four wheels (the wheels all
  stand on the line, so it is the estimator's on/off detector state), sampled at the estimator's
  output rate.
* ``on_detect_latency_s``: for each ``t_on``, the stamp of the first output at or after ``t_on``
  with the flag set, minus ``t_on``; the worst (largest) of all switches (inf when one is never
  detected before the line rests again). Each switch's value: ``on_detect_latencies_s``.
* ``off_detect_latency_s``: for each ``t_off``, the stamp of the first output at or after
  ``t_off`` with the flag clear, minus ``t_rest`` (the instant the line is at rest; negative when
  the flag clears during the last of the ramp down, while the line still creeps); the worst of
  all switches (inf when never cleared before the next ``t_on``). ``off_detect_from_switch_s``:
  the same measured from ``t_off`` (it includes the ramp).
* ``false_detections``: rising edges of the flag at outputs stamped while the line rests (the
  first output of the window counts as a rising edge when it has the flag set).
  ``rest_observed_s``: the rest time evaluated, ``longest_rest_s``: its longest stretch.
  ``false_rest_detections``: falling edges of the flag while the schedule has the line on
  (``t_on <= t < t_off``), i.e. drop-outs during the motion.
* ``rmse_on_mps``: RMS of the filtered belt velocity (``line_velocity``, along the line's
  direction) minus the true belt velocity interpolated at its stamps, over the outputs stamped
  while the line moves (ramps included). ``rmse_on_steady_mps``: the same from
  ``t_on + ramp_time + 0.5 s`` to ``t_off``. ``raw_rmse_on_mps``: the same for the fused
  unfiltered measurement; ``optic_rmse_on_mps``: for the single sensors' twists made absolute
  (eq. 2b with the true robot velocity) and averaged over the sensors; ``encoder_rmse_on_mps``:
  the treadmill encoder; ``output_rmse_on_mps``: the per-wheel velocity the controller gets
  (zero until the line is detected), mean over the wheels on the line.
* Health of the serial chain: ``stale_outputs`` (outputs with a stale wheel), the PX4Flow
  diagnostics' ``sequence_gaps`` and ``crc_errors`` summed over the sensors at the end of the run,
  ``optic_rate_hz`` (twists per second per sensor), and ``chain_lag_median_s`` /
  ``chain_lag_p99_s`` / ``chain_lag_max_s``: each frame's host receive stamp minus its sensor
  timestamp, less that sensor's 1st percentile (the delay of the pty, the node and ROS beyond
  the frames read in the cycle they were sent), in sim seconds.
* ``max_drift_m``: the robot's largest distance from the held goal (evaluations/hold.py).
"""
import math
import os

import numpy as np

from assembly_line_nav.common.line_world import SpeedProfile, World
from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.evaluation import hold, plotting

TARGET_KEYS = ('rmse_on_mps', 'on_detect_latency_s', 'off_detect_latency_s', 'false_detections',
               'rmse_on_steady_mps', 'stale_outputs', 'sequence_gaps', 'max_drift_m')
SUMMARY_KEYS = ('rmse_on_mps', 'rmse_on_steady_mps', 'raw_rmse_on_mps', 'optic_rmse_on_mps',
                'encoder_rmse_on_mps', 'on_detect_latency_s', 'off_detect_latency_s',
                'false_detections', 'false_rest_detections', 'rest_observed_s',
                'stale_outputs', 'sequence_gaps', 'chain_lag_p99_s', 'max_drift_m')
STEADY_MARGIN_S = 0.5


def _params(scenario):
    return scenario.get('experiment', {}).get('evaluation_params', {}) or {}


def start_time(scenario):
    return float(_params(scenario).get('start_s', 0.0))


def motion_intervals(scenario):
    """[(t_on, t_off, t_rest)] of the line's motions from the scenario's schedule.

    ``t_off`` and ``t_rest`` are inf for a motion that never ends. Switches that do not change
    the state (on while on) are no switches.
    """
    cfg = scenario.get('line_sim', {}).get('line_speed', {}) or {}
    profile = SpeedProfile.from_dict(cfg) if cfg else SpeedProfile(on_speed=0.1)
    out, t_on = [], None
    for ts, on in profile.schedule:
        if on and t_on is None:
            t_on = ts
        elif not on and t_on is not None:
            out.append((t_on, ts, ts + profile.ramp_time))
            t_on = None
    if t_on is not None:
        out.append((t_on, math.inf, math.inf))
    return out


def _within(t, intervals, end):
    """Boolean mask: ``t`` lies in [t_on, interval[end]) of any (t_on, t_off, t_rest) interval."""
    t = np.asarray(t, dtype=float)
    m = np.zeros(t.shape, dtype=bool)
    for interval in intervals:
        m |= (t >= interval[0]) & (t < interval[end])
    return m


def truly_moving(t, intervals):
    """Boolean mask: the line moves at times ``t`` ([t_on, t_rest) of any interval)."""
    return _within(t, intervals, 2)


def schedule_on(t, intervals):
    """Boolean mask: the schedule has the line on at times ``t`` ([t_on, t_off))."""
    return _within(t, intervals, 1)


def detector_flag(log):
    """(stamps, flag): the estimator's line_moving, OR over the wheels."""
    if not len(log.est_t):
        return np.zeros(0), np.zeros(0, dtype=bool)
    return log.est_t, np.asarray(log.est_line_moving, dtype=bool).any(axis=1)


def detection_latencies(t, flag, intervals):
    """(on latencies, off latencies from t_rest, off latencies from t_off), one per switch."""
    on_lat, off_lat, off_from_switch = [], [], []
    for k, (t_on, t_off, t_rest) in enumerate(intervals):
        hit = np.flatnonzero((t >= t_on) & (t < t_rest) & flag)
        on_lat.append(float(t[hit[0]] - t_on) if len(hit) else math.inf)
        if not math.isfinite(t_off):
            continue
        if t_off > t[-1]:
            continue
        t_next = intervals[k + 1][0] if k + 1 < len(intervals) else math.inf
        clear = np.flatnonzero((t >= t_off) & (t < t_next) & ~flag)
        if len(clear):
            off_lat.append(float(t[clear[0]] - t_rest))
            off_from_switch.append(float(t[clear[0]] - t_off))
        else:
            off_lat.append(math.inf)
            off_from_switch.append(math.inf)
    return on_lat, off_lat, off_from_switch


def edge_counts(t, flag, intervals, t_start):
    """(false detections, false rest detections, rest time observed, longest rest) from
    ``t_start`` on (see the module docstring)."""
    m = t >= t_start
    t, flag = t[m], flag[m]
    if not len(t):
        return 0, 0, 0.0, 0.0
    prev = np.r_[False, flag[:-1]]
    rising = flag & ~prev
    falling = ~flag & np.r_[False, flag[:-1]]
    rest = ~truly_moving(t, intervals)
    false_det = int(np.count_nonzero(rising & rest))
    false_rest = int(np.count_nonzero(falling & schedule_on(t, intervals)))
    dt = np.diff(t)
    rest_time = float(np.sum(dt[rest[:-1] & rest[1:]]))
    longest, run = 0.0, 0.0
    for k in range(len(dt)):
        run = run + dt[k] if rest[k] and rest[k + 1] else 0.0
        longest = max(longest, run)
    return false_det, false_rest, rest_time, float(longest)


def line_direction(scenario):
    world = scenario.get('line_sim', {}).get('world', 'config/worlds/assembly_hall.yaml')
    if isinstance(world, dict):
        return World.from_dict(world).line.direction
    path = world if os.path.isabs(world) else os.path.join(SOURCE_DIR, world)
    return World.load(path).line.direction


def true_speed_at(log, t, direction):
    """The true belt velocity along ``direction`` (m/s) interpolated at times ``t``."""
    along = log.line_v @ np.asarray(direction)
    return np.interp(t, log.line_t, along)


def _rms(x):
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x ** 2))) if len(x) else math.nan


def windowed_rmse(t, value, log, direction, mask_fn, t_start):
    m = (t >= t_start) & mask_fn(t)
    if not m.any() or not len(log.line_t):
        return math.nan
    return _rms(value[m] - true_speed_at(log, t[m], direction))


def optic_absolute_along(log, direction, geometry=None):
    """(stamps, sensor index, absolute surface speed along ``direction``) of each px4flow twist:
    the relative ground velocity in the sensor frame rotated into base_footprint (URDF mount),
    plus the robot's true velocity at the sensor (eq. 2b, rotation term included), in map."""
    if not len(log.optic_t) or not len(log.t):
        return np.zeros(0), np.zeros(0, dtype=int), np.zeros(0)
    geometry = geometry or load_urdf(default_urdf_path())
    names = log.optic_sensors
    t, idx = log.optic_t, log.optic_index
    vx, vy, wz = (np.interp(t, log.t, log.twist[:, i]) for i in range(3))
    yaw = np.interp(t, log.t, np.unwrap(log.yaw))
    out = np.full(len(t), np.nan)
    for i, name in enumerate(names):
        m = idx == i
        if not m.any():
            continue
        f = geometry.frame(name)
        rot, (px, py) = f.rotation[:2, :2], f.xyz[:2]
        v_rel = log.optic_v[m] @ rot.T                    # base axes
        v_abs = np.stack([v_rel[:, 0] + vx[m] - wz[m] * py,
                          v_rel[:, 1] + vy[m] + wz[m] * px], axis=1)
        c, s = np.cos(yaw[m]), np.sin(yaw[m])
        v_map = np.stack([c * v_abs[:, 0] - s * v_abs[:, 1],
                          s * v_abs[:, 0] + c * v_abs[:, 1]], axis=1)
        out[m] = v_map @ np.asarray(direction)
    return t, idx, out


def chain_lag(log, baseline_percentile=1.0):
    """(median, p99, max) of each frame's receive delay beyond its sensor's fastest frames, s.

    The delay of a frame is its host receive stamp minus its sensor timestamp (which counts
    from the sensor's own boot: the offset is unknown, so only differences mean anything); the
    baseline is that sensor's ``baseline_percentile`` percentile (not the minimum: a node whose
    /clock lags stamps a few frames early). nan without data.
    """
    if not len(log.optic_raw_t):
        return math.nan, math.nan, math.nan
    lags = []
    for i in np.unique(log.optic_raw_index):
        m = log.optic_raw_index == i
        d = log.optic_raw_t[m] - log.optic_device_t[m]
        lags.append(d - np.percentile(d, baseline_percentile))
    lags = np.concatenate(lags)
    return float(np.median(lags)), float(np.percentile(lags, 99)), float(lags.max())


def px4flow_counts(log):
    """(sequence gaps, crc errors) summed over the PX4Flow diagnostics at the end of the run."""
    gaps = crc = 0
    found = False
    for name, values in log.meta.get('diagnostics', {}).items():
        if 'PX4Flow' not in name:
            continue
        found = True
        gaps += int(values.get('sequence gaps', 0))
        crc += int(values.get('crc errors', 0))
    return (gaps, crc) if found else (-1, -1)


def output_along(log, direction):
    """Mean over the wheels on the line of the per-wheel output along ``direction`` (m/s)."""
    if not len(log.est_t) or not len(log.t):
        return np.zeros(0)
    yaw = np.interp(log.est_t, log.t, np.unwrap(log.yaw))
    c, s = np.cos(yaw), np.sin(yaw)
    d = np.asarray(direction)
    # the direction in base axes at each stamp: R(yaw)^T d
    d_base = np.stack([c * d[0] + s * d[1], -s * d[0] + c * d[1]], axis=1)
    along = np.einsum('nwk,nk->nw', log.est_velocity, d_base)
    on = np.asarray(log.est_on_line, dtype=bool)
    count = on.sum(axis=1)
    with np.errstate(invalid='ignore', divide='ignore'):
        return np.where(count > 0, (along * on).sum(axis=1) / np.maximum(count, 1), np.nan)


def evaluate(log, scenario):
    """The metrics of the module docstring, in the order metrics.json lists them."""
    intervals = motion_intervals(scenario)
    t0 = start_time(scenario)
    direction = line_direction(scenario)
    metrics = speed_errors(log, scenario, intervals, t0, direction)
    metrics.update(detection_metrics(log, intervals, t0))
    metrics.update(chain_health(log, t0))
    hold_metrics = hold.evaluate(log, scenario) if 'path_follower' in scenario else {}
    metrics['max_drift_m'] = hold_metrics.get('max_drift_m', math.nan)
    metrics['max_heading_drift_deg'] = hold_metrics.get('max_heading_drift_deg', math.nan)
    return metrics


def speed_errors(log, scenario, intervals, t0, direction):
    """The ``*rmse_on*`` metrics: filtered, fused raw, single optic sensors, encoder, output."""
    cfg = scenario.get('line_sim', {}).get('line_speed', {}) or {}
    ramp = float(cfg.get('ramp_time', 1.0))
    moving = lambda t: truly_moving(t, intervals)  # noqa: E731
    steady = [(a + ramp + STEADY_MARGIN_S, b, b) for a, b, _ in intervals]
    steady_fn = lambda t: truly_moving(t, steady)  # noqa: E731

    def rmse(t, value, mask_fn=moving):
        return windowed_rmse(t, value, log, direction, mask_fn, t0)

    est_along = log.line_est_v @ direction if len(log.line_est_t) else np.zeros(0)
    raw_along = log.line_raw_v @ direction if len(log.line_raw_t) else np.zeros(0)
    t_opt, idx_opt, opt_along = optic_absolute_along(log, direction)
    per_sensor = [rmse(t_opt[idx_opt == i], opt_along[idx_opt == i]) for i in np.unique(idx_opt)]
    per_sensor = [v for v in per_sensor if math.isfinite(v)]
    return {
        'rmse_on_mps': rmse(log.line_est_t, est_along),
        'rmse_on_steady_mps': rmse(log.line_est_t, est_along, steady_fn),
        'raw_rmse_on_mps': rmse(log.line_raw_t, raw_along),
        'optic_rmse_on_mps': float(np.mean(per_sensor)) if per_sensor else math.nan,
        'encoder_rmse_on_mps': rmse(log.encoder_t, log.encoder_speed),
        'output_rmse_on_mps': rmse(log.est_t, output_along(log, direction)),
    }


def _worst(values):
    return float(max(values)) if values else math.nan


def detection_metrics(log, intervals, t0):
    """The on/off detector's latencies and false detections from ``t0`` on."""
    t_flag, flag = detector_flag(log)
    m = t_flag >= t0
    t_flag, flag = t_flag[m], flag[m]
    intervals_seen = [iv for iv in intervals if len(t_flag) and iv[0] >= t0
                      and iv[0] <= t_flag[-1]]
    if len(t_flag):
        on_lat, off_lat, off_sw = detection_latencies(t_flag, flag, intervals_seen)
    else:
        on_lat, off_lat, off_sw = [], [], []
    false_det, false_rest, rest_time, longest = edge_counts(t_flag, flag, intervals, t0)
    return {
        'on_detect_latency_s': _worst(on_lat),
        'off_detect_latency_s': _worst(off_lat),
        'on_detect_latencies_s': on_lat,
        'off_detect_latencies_s': off_lat,
        'off_detect_from_switch_s': off_sw,
        'line_motions': len(intervals_seen),
        'false_detections': false_det,
        'false_rest_detections': false_rest,
        'rest_observed_s': rest_time,
        'longest_rest_s': longest,
    }


def chain_health(log, t0):
    """Stale outputs, wheels on the line, PX4Flow counters, twist rate and chain lag."""
    lag_p50, lag_p99, lag_max = chain_lag(log)
    gaps, crc = px4flow_counts(log)
    stale = np.asarray(log.est_stale, dtype=bool)
    stale_m = (log.est_t >= t0) if len(log.est_t) else np.zeros(0, dtype=bool)
    span = float(log.est_t[stale_m][-1] - log.est_t[stale_m][0]) if stale_m.sum() > 1 else 0.0
    optic_rate = (float(np.count_nonzero(log.optic_t >= t0)) / max(len(log.optic_sensors), 1)
                  / span) if span > 0 else math.nan
    return {
        'stale_outputs': int(np.count_nonzero(stale[stale_m].any(axis=1))) if len(stale) else 0,
        'outputs': int(np.count_nonzero(stale_m)),
        'wheels_on_line_fraction': (float(np.mean(np.asarray(log.est_on_line, bool)[stale_m]))
                                    if stale_m.any() else math.nan),
        'sequence_gaps': gaps,
        'crc_errors': crc,
        'optic_rate_hz': optic_rate,
        'chain_lag_median_s': lag_p50,
        'chain_lag_p99_s': lag_p99,
        'chain_lag_max_s': lag_max,
    }


# ------------------------------------------------------------------------------------ plots
def _shade_flag(ax, t, flag, label):
    if not len(t):
        return
    edges = np.flatnonzero(np.diff(np.r_[0, flag.astype(int), 0]))
    for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color='tab:green', alpha=0.12, lw=0,
                   label=label if k == 0 else None)


def plot(logs, scenario, world, out_dir):
    """Per log: Fig. 4 over the first motion evaluated (flow_vs_truth.png) and the detector over
    the whole run (line_state.png); the hold's plots when the scenario holds a pose."""
    out = []
    intervals = motion_intervals(scenario)
    t0 = start_time(scenario)
    direction = world.line.direction
    for name in [n for n in plotting.ORDER if n in logs]:
        log = logs[name]
        detector = detector_flag(log)
        optic = optic_absolute_along(log, direction)
        shown = [iv for iv in intervals if iv[0] >= t0 and len(log.t) and iv[0] < log.t[-1]]
        if shown:
            out.append(plot_motion(log, scenario, shown[0], direction, detector, optic,
                                   os.path.join(out_dir, 'flow_vs_truth.png')))
        out.append(plot_line_state(log, intervals, t0, direction, detector,
                                   os.path.join(out_dir, 'line_state.png')))
    if 'path_follower' in scenario:
        out += hold.plot(logs, scenario, world, out_dir)
    return out


def plot_motion(log, scenario, motion, direction, detector, optic, path):
    """Fig. 4: one motion (t_on, t_off, t_rest), start to stop: the belt speed seen by each
    source against the truth, and below it the filtered estimate's error."""
    t_on, _, t_rest = motion
    t_end = min(t_rest if math.isfinite(t_rest) else log.t[-1], log.t[-1])
    lo, hi = t_on - 2.0, t_end + 3.0
    fig, axes = plotting.plt.subplots(2, 1, figsize=(10.0, 7.0), sharex=True,
                                      gridspec_kw={'height_ratios': [3, 1.3]})
    ax = axes[0]
    _shade_flag(ax, *detector, 'line_moving (detector)')
    _draw_speeds(ax, log, direction, optic, lo, hi)
    _mark_switches(ax, motion, lo, hi)
    ax.set_ylabel('belt speed along the line (m/s)')
    ax.set_title('optic-flow surface sensing against ground truth (cf. paper Fig. 4)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc='lower center', ncol=3, markerscale=6)
    target = scenario.get('experiment', {}).get('targets', {}).get('rmse_on_mps')
    _draw_error(axes[1], log, direction, target, lo, hi)
    return plotting.save(fig, path)


def _draw_speeds(ax, log, direction, optic, lo, hi):
    """Each sensor's absolute twists, the fused raw and filtered estimates, the truth and the
    encoder, on [lo, hi]."""
    t_opt, idx_opt, opt_along = optic
    for i, sensor in enumerate(log.optic_sensors):
        m = (idx_opt == i) & (t_opt >= lo) & (t_opt <= hi)
        ax.plot(t_opt[m], opt_along[m], '.', ms=1.5, alpha=0.35,
                label=f'{sensor} raw (absolute)')
    m = (log.line_raw_t >= lo) & (log.line_raw_t <= hi)
    if m.any():
        ax.plot(log.line_raw_t[m], log.line_raw_v[m] @ direction, color='0.55',
                lw=0.6, label='fused raw (line_velocity_raw)')
    m = (log.line_est_t >= lo) & (log.line_est_t <= hi)
    if m.any():
        ax.plot(log.line_est_t[m], log.line_est_v[m] @ direction, color='tab:blue',
                lw=1.4, label='filtered (line_velocity)')
    m = (log.line_t >= lo) & (log.line_t <= hi)
    ax.plot(log.line_t[m], log.line_v[m] @ direction, 'k-', lw=2.0,
            label='ground truth (line_sim)')
    m = (log.encoder_t >= lo) & (log.encoder_t <= hi)
    if m.any():   # on top of the truth, which it follows to about 1 mm/s
        ax.plot(log.encoder_t[m], log.encoder_speed[m], color='tab:orange', lw=1.0,
                ls='--', label='treadmill encoder')


def _mark_switches(ax, motion, lo, hi):
    """Dotted lines at the motion's switch on, switch off and rest, where they are in view."""
    top = ax.get_ylim()[1]
    for k, (ts, text) in enumerate(zip(motion, ('on', 'off', 'at rest'))):
        if math.isfinite(ts) and lo <= ts <= hi:
            ax.axvline(ts, color='k', ls=':', lw=0.8)
            ax.text(ts, top * (0.97 - 0.07 * k), f' {text}', va='top', fontsize=8)


def _draw_error(ax, log, direction, target, lo, hi):
    """The filtered estimate minus the truth on [lo, hi] (cm/s), with the RMSE target."""
    m = (log.line_est_t >= lo) & (log.line_est_t <= hi)
    if m.any():
        err = log.line_est_v[m] @ direction - true_speed_at(log, log.line_est_t[m], direction)
        ax.plot(log.line_est_t[m], 100 * err, color='tab:blue', lw=1.0,
                label='filtered - truth')
    if target:
        for sign in (-1, 1):
            ax.axhline(sign * 100 * target, color='k', ls='--', lw=0.7,
                       label='rmse_on_mps target (an RMS bound)' if sign > 0 else None)
    ax.set_ylabel('error (cm/s)')
    ax.set_xlabel('sim time (s)')
    ax.set_xlim(lo, hi)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='upper right')


def plot_line_state(log, intervals, t0, direction, detector, path):
    """The whole run: the true speed against the detector, the false detections marked."""
    t_flag, flag = detector
    fig, ax = plotting.plt.subplots(1, 1, figsize=(10.0, 3.6))
    ax.plot(log.line_t, log.line_v @ direction, 'k-', lw=0.8, label='ground truth speed')
    if len(t_flag):
        level = float(np.nanmax(np.abs(log.line_v @ direction))) if len(log.line_t) else 0.2
        ax.step(t_flag, flag * max(level, 0.05), where='post', color='tab:green', lw=0.8,
                label='line_moving (scaled)')
        m = t_flag >= t0
        tf, ff = t_flag[m], flag[m]
        rising = ff & ~np.r_[False, ff[:-1]]
        bad = rising & ~truly_moving(tf, intervals)
        if bad.any():
            ax.plot(tf[bad], np.full(bad.sum(), level), 'rx', ms=8,
                    label=f'false detections ({int(bad.sum())})')
    ax.set_xlabel('sim time (s)')
    ax.set_ylabel('m/s')
    ax.set_title('line on/off detection over the whole run')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='upper left')
    return plotting.save(fig, path)
