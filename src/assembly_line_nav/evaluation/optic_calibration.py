"""The optic_calibration suite's evaluation (config/scenarios/optic_calibration*.yaml; issue 11
item 5). ``evaluation_params.role`` says which part a run is:

* ``drive``: the calibration the optic_calibration node wrote (``evaluation_params.
  calibration_file``, relative to the package) against the simulated errors
  (``line_sim.px4flow_scale_error`` / ``px4flow_board_yaw_deg``; the true scale is
  1 + scale_error, the true yaw the board yaw). Per sensor ``<sensor>.scale``,
  ``<sensor>.yaw_deg``, ``<sensor>.scale_error_pct`` (100 (estimated / true - 1)),
  ``<sensor>.yaw_error_deg`` (estimated - true, wrapped), ``<sensor>.lag_s`` (from the file's
  ``fit:``); ``max_abs_scale_error_pct``, ``max_abs_yaw_error_deg`` over the sensors (NaN when
  no file was written: ``calibration_written`` 0). ``<sensor>.offline_scale_error_pct`` and
  ``.offline_yaw_error_deg``: the same fit run here on the recorder's log (the twists and the
  ground-truth twist), a cross-check of the node's wiring.
* ``reference``: a short flow_vs_truth with ideal sensors: ``reference.<metric>`` for the
  metrics of :data:`FLOW_KEYS` (:mod:`flow_vs_truth`).
* ``check``: the same with the errors and the calibration loaded: ``calibrated.<metric>``, and
  ``calibrated.rmse_ratio`` = its ``rmse_on_mps`` over the reference's, read from
  ``evaluation_params.reference_metrics`` (the reference part's metrics.json, relative to the
  package; NaN without it); ``calibrated.raw_rmse_ratio`` likewise for ``raw_rmse_on_mps``.
  ``<prefix>.twist_error_rms_mps``: the published twists against the true flow at each sensor
  (:func:`twist_error_rms`), and ``calibrated.twist_error_ratio`` to the reference's: the
  calibration's own effect, apart from the estimator's glitches on a loaded machine.
  ``evaluation_params.prefix`` replaces ``calibrated`` (``uncalibrated``: the errors without
  the calibration, optic_calibration_uncalibrated, to show what it corrects).
"""
import json
import math
import os

import numpy as np

from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.common.robot_geometry import OPTIC_NAMES, default_urdf_path, load_urdf
from assembly_line_nav.evaluation import flow_vs_truth
from assembly_line_nav.evaluation.plotting import plt, save
from assembly_line_nav.sensing import optic_calibration as oc

FLOW_KEYS = ('rmse_on_mps', 'rmse_on_steady_mps', 'raw_rmse_on_mps', 'optic_rmse_on_mps',
             'on_detect_latency_s', 'off_detect_latency_s', 'false_detections', 'stale_outputs',
             'max_drift_m')
SUMMARY_KEYS = ('max_abs_scale_error_pct', 'max_abs_yaw_error_deg', 'calibrated.rmse_ratio',
                'calibrated.twist_error_ratio',
                'calibrated.rmse_on_mps', 'reference.rmse_on_mps', 'uncalibrated.rmse_ratio')


def _params(scenario):
    return scenario.get('experiment', {}).get('evaluation_params', {}) or {}


def _package_path(path):
    return path if os.path.isabs(path) else os.path.join(SOURCE_DIR, path)


def true_errors(scenario, names=OPTIC_NAMES):
    """{sensor: SensorCalibration} of the simulated errors (ideal where the scenario has none)."""
    sim = scenario.get('line_sim', {}) or {}
    scale = sim.get('px4flow_scale_error', {}) or {}
    yaw = sim.get('px4flow_board_yaw_deg', {}) or {}
    return {n: oc.SensorCalibration(1.0 + float(scale.get(n, 0.0)), float(yaw.get(n, 0.0)))
            for n in names}


def _read_fit_info(path):
    import yaml
    with open(path, encoding='utf-8') as f:
        return (yaml.safe_load(f) or {}).get('fit', {}) or {}


def score(estimated, truth):
    """(scale error %, yaw error deg) of one estimate against the truth."""
    return (100.0 * (estimated.scale / truth.scale - 1.0),
            oc.wrap_deg(estimated.yaw_deg - truth.yaw_deg))


def drive_metrics(log, scenario):
    path = _package_path(_params(scenario).get('calibration_file', ''))
    truth = true_errors(scenario)
    metrics = {'calibration_written': 0}
    try:
        table = oc.load_calibration(path)
        info = _read_fit_info(path)
        metrics['calibration_written'] = 1
    except oc.CalibrationFileError:
        table, info = {}, {}
    offline = offline_fits(log)
    worst_scale = worst_yaw = 0.0
    for name in OPTIC_NAMES:
        est = table.get(name)
        s_err, y_err = score(est, truth[name]) if est else (math.nan, math.nan)
        worst_scale = max(worst_scale, abs(s_err)) if est else math.nan
        worst_yaw = max(worst_yaw, abs(y_err)) if est else math.nan
        metrics.update({f'{name}.scale': est.scale if est else math.nan,
                        f'{name}.yaw_deg': est.yaw_deg if est else math.nan,
                        f'{name}.scale_error_pct': s_err, f'{name}.yaw_error_deg': y_err,
                        f'{name}.lag_s': float(info.get(name, {}).get('lag_s', math.nan))})
        fit = offline.get(name)
        o_s, o_y = score(fit.calibration, truth[name]) if fit else (math.nan, math.nan)
        metrics[f'{name}.offline_scale_error_pct'] = o_s
        metrics[f'{name}.offline_yaw_error_deg'] = o_y
    if len(table) < len(OPTIC_NAMES):
        worst_scale = worst_yaw = math.nan
    metrics['max_abs_scale_error_pct'] = worst_scale
    metrics['max_abs_yaw_error_deg'] = worst_yaw
    return metrics


def _log_inputs(log):
    """(measurements {name: (t, m)}, frames {name: (xy, R)}, clocks {name: (raw stamps,
    sensor times)}) of the recorder's optic twists and raw messages."""
    geometry = load_urdf(default_urdf_path())
    meas, frames, clocks = {}, {}, {}
    for i, name in enumerate(log.optic_sensors):
        sel = log.optic_index == i
        meas[name] = (log.optic_t[sel], log.optic_v[sel])
        frames[name] = (geometry.frame(name).xyz[:2], geometry.frame(name).rotation)
        raw = log.optic_raw_index == i
        clocks[name] = (log.optic_raw_t[raw], log.optic_device_t[raw])
    return meas, frames, clocks


def offline_fits(log):
    """{name: SensorFit} of the log's twists against its ground truth ({} when refused)."""
    if not len(log.optic_t) or len(log.t) < 2:
        return {}
    meas, frames, clocks = _log_inputs(log)
    keep = np.concatenate([[True], np.diff(log.t) > 0])
    try:
        return oc.calibrate(meas, log.t[keep], log.twist[keep], frames, clocks=clocks)
    except oc.CalibrationRefusedError:
        return {}


def flow_metrics(log, scenario, prefix):
    metrics = flow_vs_truth.evaluate(log, scenario)
    out = {f'{prefix}.{k}': metrics[k] for k in FLOW_KEYS if k in metrics}
    out[f'{prefix}.twist_error_rms_mps'] = twist_error_rms(log)
    return out


def twist_error_rms(log):
    """RMS over the four sensors of each published twist minus the true flow at its sensor
    (ground truth through the mounts, the belt's velocity added where the sensor is over the
    line, re-stamped from the sensor clock, best lag): what the calibration corrects, apart
    from the estimator. NaN without the twists."""
    if not len(log.optic_t) or len(log.t) < 2 or not len(log.line_t):
        return math.nan
    meas, frames, clocks = _log_inputs(log)
    keep = np.concatenate([[True], np.diff(log.t) > 0])
    t, twist = log.t[keep], log.twist[keep]
    belt = np.column_stack([np.interp(t, log.line_t, log.line_v[:, k]) for k in range(2)])
    errors = []
    for name, (tm, m) in meas.items():
        tm = oc.sensor_clock_stamps(tm, *clocks[name])
        ok = np.isfinite(tm)
        true = _true_flow(log, t, twist, belt, frames[name])
        ref = oc.WindowAverager(t, true)
        period = float(np.median(np.diff(tm[ok])))
        best = math.inf
        for lag in np.arange(-0.2, 0.2, 0.01):
            r = ref.mean(tm[ok] - lag - period / 2, tm[ok] - lag + period / 2)
            e = m[ok] - r
            good = np.isfinite(e[:, 0])
            best = min(best, float(np.mean(np.sum(e[good] ** 2, axis=1))))
        errors.append(best)
    return float(math.sqrt(np.mean(errors)))


def _true_flow(log, t, twist, belt, frame):
    """(T, 2) the ground's velocity relative to a sensor in its optic frame: the robot's part
    (:func:`oc.reference_flow`) plus the belt's in base axes, rotated into the optic frame
    (the robot holds fully on the line in these runs)."""
    flow = oc.reference_flow(twist, *frame)
    yaw = np.interp(t, log.t, np.unwrap(log.yaw))
    c, s = np.cos(yaw), np.sin(yaw)
    belt_base = np.column_stack([c * belt[:, 0] + s * belt[:, 1], -s * belt[:, 0] + c * belt[:, 1],
                                 np.zeros(len(t))])
    return flow + (belt_base @ np.asarray(frame[1]))[:, :2]


def check_metrics(log, scenario):
    prefix = _params(scenario).get('prefix', 'calibrated')
    metrics = flow_metrics(log, scenario, prefix)
    ref = {}
    path = _params(scenario).get('reference_metrics')
    if path and os.path.exists(_package_path(path)):
        with open(_package_path(path), encoding='utf-8') as f:
            ref = json.load(f).get('compensated', {})
    for key, name in (('rmse_on_mps', 'rmse_ratio'), ('raw_rmse_on_mps', 'raw_rmse_ratio'),
                      ('twist_error_rms_mps', 'twist_error_ratio')):
        mine, theirs = metrics.get(f'{prefix}.{key}'), ref.get(f'reference.{key}')
        ok = isinstance(theirs, (int, float)) and theirs and math.isfinite(theirs)
        metrics[f'{prefix}.{name}'] = mine / theirs if ok else math.nan
    return metrics


def evaluate(log, scenario):
    role = _params(scenario).get('role')
    if role == 'drive':
        return drive_metrics(log, scenario)
    if role == 'reference':
        return flow_metrics(log, scenario, 'reference')
    if role == 'check':
        return check_metrics(log, scenario)
    raise ValueError(f'evaluation_params.role must be drive, reference or check, got {role!r}')


def plot(logs, scenario, world, out_dir):
    """drive: ``calibration_fit.png``, each sensor's measured flow against the reference's,
    before and after the calibration; reference/check: flow_vs_truth's plots."""
    if _params(scenario).get('role') != 'drive':
        return flow_vs_truth.plot(logs, scenario, world, out_dir)
    log = logs.get('compensated') or next(iter(logs.values()))
    if not len(log.optic_t):
        return []
    path = _package_path(_params(scenario).get('calibration_file', ''))
    try:
        table = oc.load_calibration(path)
    except oc.CalibrationFileError:
        table = {}
    out = os.path.join(out_dir, 'calibration_fit.png')
    _plot_fit(log, table, out)
    return [out]


def _plot_fit(log, table, out):
    meas, frames, _ = _log_inputs(log)
    fig, axes = plt.subplots(len(meas), 2, figsize=(11, 2.4 * len(meas)), sharex=True,
                             squeeze=False)
    for row, (name, (t, m)) in enumerate(meas.items()):
        ref = oc.reference_flow(log.twist, *frames[name])
        cal = table.get(name, oc.IDENTITY)
        corrected = np.array([cal.correct(*v) for v in m]).reshape(-1, 2)
        for col, axis in enumerate('xy'):
            ax = axes[row, col]
            ax.plot(log.t, ref[:, col], 'k-', lw=1.0, label='reference (ground truth)')
            ax.plot(t, m[:, col], '.', ms=2, color='tab:red', label='measured')
            ax.plot(t, corrected[:, col], '.', ms=2, color='tab:green',
                    label=f'calibrated (scale {cal.scale:.3f}, yaw {cal.yaw_deg:.1f} deg)')
            ax.set_ylabel(f'{name} v{axis} (m/s)')
            ax.grid(alpha=0.3)
            if col == 0:
                ax.legend(loc='upper right', fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel('sim time (s)')
    fig.suptitle('optic-flow calibration drive: flow in each optic frame')
    save(fig, out)
