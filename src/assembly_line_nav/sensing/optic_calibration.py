"""Optic-flow sensor self-calibration: each PX4Flow's scale and board yaw from a short drive.

The model (issue 11 item 5). A sensor measures, in its optic frame (x forward, y right, z down),

    m = scale * R(-yaw) * r

where ``r`` is the true velocity of the ground relative to the sensor in the optic frame (what a
perfect sensor reports), ``scale`` is the effective focal length over the configured
``focal_length_px`` (a lens refocused for 184 mm: about 730 / 666.7 = 1.095, i.e. every flow
reads 9.5 % high) and ``yaw`` is the rotation of the board about the optic frame's z axis: the
board's flow_x axis points along the optic x axis turned by ``yaw`` (the PX4 docs' mounting,
Y axis forward, is 90 degrees; a board turned 90 + 3 degrees, 93). R(a) is the 2-D rotation by
``a`` (x towards y). So the measurement is the true flow written in the board's axes, scaled.

:meth:`SensorCalibration.correct` undoes it: ``r = R(yaw) * m / scale`` (variance / scale^2).

The fit (:func:`calibrate_sensor`). ``r`` comes from a reference velocity of the robot (the scan
matcher's on the robot, ground truth in simulation) through the robot geometry
(:func:`reference_flow`: the ground's velocity relative to the sensor's point, rotated into the
optic frame, as the simulator computes what its sensors see). With 2-D vectors as complex
numbers the model is ``m = a * r`` with ``a = scale * exp(-i yaw)``, and the least-squares ``a``
is closed form, ``sum(conj(r) m) / sum(|r|^2)`` (the 2-D similarity / Procrustes fit without
translation: zero flow at zero velocity). Around it:

* **Time alignment**: the measurement is the mean flow over the sensor's integration interval
  and its stamp need not be that interval's middle (px4flow_node stamps the middle through its
  clock filter; a receive time is half a period and the transport later); the reference is
  averaged over one median period of the sensor centred ``lag`` before the stamp, and ``lag``
  is searched in ``[min_lag_s, max_lag_s]`` for the least residual (a grid of 5 ``lag_step_s``,
  then ``lag_step_s`` around its best, refined by a parabola). A best lag at either end of the
  range is refused (the true lag lies outside it). On a turning robot a lag error turns the
  flow, i.e. biases the yaw, so the stamps should be steady: the twists are re-stamped from
  the sensor's own clock (:func:`sensor_clock_stamps`, from the raw messages), because
  px4flow_node's stamp filter moved them by up to 90 ms over a 50 s drive while it settled
  (optic_br's yaw off by 0.75 deg); without the raw messages the lag can be searched again in
  each ``lag_window_s`` of the drive instead (:func:`window_lags`, slower).
* **Outlier rejection**: refit without the samples whose residual exceeds ``outlier_k`` times
  the robust residual sigma (from the median residual norm), a few rounds; more than
  ``max_outlier_fraction`` rejected is refused.
* **Excitation**: the drive must have moved each sensor along both of its axes (the weaker
  principal axis of ``r``, RMS, at least ``min_axis_rms_mps``) and turned the robot
  (yaw-rate RMS at least ``min_yaw_rate_rms_radps``: a turn makes the four sensors see
  different flows, so a sensor on the wrong port fits badly instead of well), over at least
  ``min_samples`` samples. Otherwise :class:`CalibrationRefusedError` says what to drive.
* **Fit quality**: residual RMS over the RMS of ``r`` at most ``max_residual_ratio`` (else: a
  wrong port, a moving floor under it, or a poor texture), and the scale within
  ``[min_scale, max_scale]``.

A calibration measured through an already corrected twist composes with the one applied
(:meth:`SensorCalibration.then`). The result is a YAML file (:func:`calibration_yaml`,
:func:`load_calibration`) that px4flow_node loads (``~calibration_file``) and applies in one
place (:meth:`SensorCalibration.correct`).

Plain Python and numpy; times are passed in (s). Python 3.8 / numpy 1.17 compatible.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

#: The file's schema version (``version:``).
FILE_VERSION = 1
#: m/s, the least robust residual sigma of the outlier test (a near noiseless flow would
#: otherwise make every sample an outlier; a PX4Flow's noise is centimetres per second)
RESIDUAL_SIGMA_FLOOR_MPS = 0.002


class CalibrationRefusedError(ValueError):
    """The drive cannot calibrate a sensor; the message says why and what to do."""


class CalibrationFileError(ValueError):
    """A calibration file is missing, not YAML, or malformed; the message names the file."""


def rotation(angle_rad: float) -> np.ndarray:
    """2-D rotation matrix by ``angle_rad`` (x towards y)."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s], [s, c]])


def wrap_deg(angle_deg: float) -> float:
    """Angle in (-180, 180] degrees."""
    a = math.fmod(angle_deg, 360.0)
    if a > 180.0:
        a -= 360.0
    elif a <= -180.0:
        a += 360.0
    return a


@dataclass(frozen=True)
class SensorCalibration:
    """One sensor's correction.

    :ivar scale: effective focal length over the configured ``focal_length_px`` (> 0; the
        sensor reads ``scale`` times the true flow).
    :ivar yaw_deg: the board's yaw about the optic z axis, degrees.
    """

    scale: float = 1.0
    yaw_deg: float = 0.0

    def __post_init__(self):
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f'scale must be > 0, got {self.scale}')
        if not math.isfinite(self.yaw_deg):
            raise ValueError(f'yaw_deg must be finite, got {self.yaw_deg}')

    @property
    def identity(self) -> bool:
        return self.scale == 1.0 and self.yaw_deg == 0.0

    def correct(self, vx: float, vy: float) -> tuple[float, float]:
        """The true velocity (optic frame, m/s) from a measured one: ``R(yaw) m / scale``."""
        a = math.radians(self.yaw_deg)
        c, s = math.cos(a), math.sin(a)
        return (c * vx - s * vy) / self.scale, (s * vx + c * vy) / self.scale

    def correct_variance(self, variance: float) -> float:
        """Per-axis variance of the corrected velocity (isotropic: the rotation keeps it)."""
        return variance / self.scale ** 2

    def measure(self, r: np.ndarray) -> np.ndarray:
        """What a sensor with this error reports for true flows ``r`` ((N, 2) or (2,))."""
        r = np.asarray(r, dtype=float)
        return self.scale * (r @ rotation(-math.radians(self.yaw_deg)).T)

    def then(self, residual: SensorCalibration) -> SensorCalibration:
        """The whole error when ``residual`` was measured through this one's correction."""
        return SensorCalibration(self.scale * residual.scale,
                                 wrap_deg(self.yaw_deg + residual.yaw_deg))


IDENTITY = SensorCalibration()


@dataclass(frozen=True)
class CalibrationSettings:
    """The fit's knobs (defaults in config/optic_calibration_tool.yaml; units in the names)."""

    min_lag_s: float = -0.2
    max_lag_s: float = 0.3
    lag_step_s: float = 0.005
    lag_window_s: float = 0.0
    outlier_k: float = 4.0
    outlier_rounds: int = 4
    max_outlier_fraction: float = 0.2
    min_samples: int = 100
    min_axis_rms_mps: float = 0.05
    min_yaw_rate_rms_radps: float = 0.1
    max_residual_ratio: float = 0.5
    min_scale: float = 0.5
    max_scale: float = 2.0

    def __post_init__(self):
        checks = (
            (self.min_lag_s < self.max_lag_s, 'min_lag_s must be < max_lag_s'),
            (0 < self.lag_step_s <= (self.max_lag_s - self.min_lag_s) / 10,
             'lag_step_s must be > 0 and at most a tenth of max_lag_s - min_lag_s'),
            (self.lag_window_s >= 0, 'lag_window_s must be >= 0'),
            (self.outlier_k > 1, 'outlier_k must be > 1'),
            (self.outlier_rounds >= 0, 'outlier_rounds must be >= 0'),
            (0 <= self.max_outlier_fraction < 1, 'max_outlier_fraction must be in [0, 1)'),
            (self.min_samples >= 10, 'min_samples must be >= 10'),
            (self.min_axis_rms_mps >= 0, 'min_axis_rms_mps must be >= 0'),
            (self.min_yaw_rate_rms_radps >= 0, 'min_yaw_rate_rms_radps must be >= 0'),
            (self.max_residual_ratio > 0, 'max_residual_ratio must be > 0'),
            (0 < self.min_scale < 1 < self.max_scale,
             'min_scale must be in (0, 1) and max_scale > 1'),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(message)


@dataclass(frozen=True)
class SensorFit:
    """One sensor's result.

    :ivar calibration: the sensor's whole error (composed with the one applied while recording).
    :ivar residual: the error seen in the recorded twists (= calibration when none was applied).
    """

    name: str
    calibration: SensorCalibration
    residual: SensorCalibration
    lag_s: float
    samples: int
    inliers: int
    residual_rms_mps: float
    signal_rms_mps: float
    weak_axis_rms_mps: float
    info: dict = field(default_factory=dict)


def reference_flow(v_base: np.ndarray, position_xy, rotation_3x3) -> np.ndarray:
    """(N, 2) true flow of one sensor: the ground's velocity relative to the sensor's point, in
    the optic frame, from the robot's twists ``v_base`` ((N, 3): vx, vy m/s and wz rad/s of
    base_footprint in its own axes) on a static floor.

    :param position_xy: the optic frame's origin in base_footprint (m).
    :param rotation_3x3: the optic frame's orientation in base_footprint.
    """
    v = np.asarray(v_base, dtype=float).reshape(-1, 3)
    px, py = float(position_xy[0]), float(position_xy[1])
    point = np.zeros((len(v), 3))
    point[:, 0] = v[:, 0] - v[:, 2] * py
    point[:, 1] = v[:, 1] + v[:, 2] * px
    rot = np.asarray(rotation_3x3, dtype=float).reshape(3, 3)
    return (-point @ rot)[:, :2]     # rot.T @ (-v_point) for each row


class WindowAverager:
    """Means of a piecewise-linear signal ``values(t)`` ((N, k), ``t`` increasing) over windows,
    from its running integral (computed once)."""

    def __init__(self, t, values):
        self.t = np.asarray(t, dtype=float)
        self.values = np.asarray(values, dtype=float).reshape(len(self.t), -1)
        steps = 0.5 * (self.values[1:] + self.values[:-1]) * np.diff(self.t)[:, None]
        self.cumulative = np.vstack([np.zeros((1, self.values.shape[1])),
                                     np.cumsum(steps, axis=0)])
        self.slopes = np.diff(self.values, axis=0) / np.diff(self.t)[:, None]

    def integral(self, x):
        """The integral from ``t[0]`` to each ``x`` (exact: a partial trapezoid in the last
        interval)."""
        i = np.clip(np.searchsorted(self.t, x, side='right') - 1, 0, len(self.t) - 2)
        dt = (x - self.t[i])[:, None]
        return self.cumulative[i] + self.values[i] * dt + 0.5 * self.slopes[i] * dt ** 2

    def mean(self, start, end):
        """(M, k) means over each ``[start, end]``; NaN rows for windows that leave the
        signal's span."""
        start = np.asarray(start, dtype=float)
        end = np.asarray(end, dtype=float)
        width = np.maximum(end - start, 1e-12)
        out = (self.integral(end) - self.integral(start)) / width[:, None]
        out[(start < self.t[0]) | (end > self.t[-1])] = np.nan
        return out


def window_mean(t, values, start, end) -> np.ndarray:
    """:meth:`WindowAverager.mean` of ``values(t)`` over each ``[start, end]``."""
    return WindowAverager(t, values).mean(start, end)


def similarity_fit(r: np.ndarray, m: np.ndarray) -> complex:
    """Least-squares ``a`` of ``m = a r`` with (N, 2) rows as complex numbers (closed form)."""
    zr = r[:, 0] + 1j * r[:, 1]
    zm = m[:, 0] + 1j * m[:, 1]
    power = float(np.sum(np.abs(zr) ** 2))
    if power <= 0:
        raise CalibrationRefusedError('the reference never moved')
    return complex(np.sum(np.conj(zr) * zm) / power)


def robust_fit(r: np.ndarray, m: np.ndarray, settings: CalibrationSettings):
    """(a, inlier mask, residual RMS over the inliers) of :func:`similarity_fit` with rounds of
    outlier rejection at ``outlier_k`` robust sigmas (median residual norm / sqrt(2 ln 2), the
    median of a 2-D Gaussian's norm)."""
    keep = np.ones(len(r), dtype=bool)
    a = similarity_fit(r, m)
    for _ in range(settings.outlier_rounds):
        e = np.hypot(*(m - _apply(a, r)).T)
        sigma = float(np.median(e[keep])) / math.sqrt(2.0 * math.log(2.0))
        new_keep = e <= settings.outlier_k * max(sigma, RESIDUAL_SIGMA_FLOOR_MPS)
        if np.array_equal(new_keep, keep) or new_keep.sum() < 3:
            break
        keep = new_keep
        a = similarity_fit(r[keep], m[keep])
    e = m[keep] - _apply(a, r[keep])
    return a, keep, float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))


def _apply(a: complex, r: np.ndarray) -> np.ndarray:
    return np.column_stack([a.real * r[:, 0] - a.imag * r[:, 1],
                            a.imag * r[:, 0] + a.real * r[:, 1]])


def _aligned(t_meas, period_s, reference, lag_s):
    """The reference flow averaged over each measurement's integration interval: one period
    centred ``lag_s`` before its stamp."""
    middle = t_meas - lag_s
    return reference.mean(middle - 0.5 * period_s, middle + 0.5 * period_s)


def _lag_costs(lags, t_meas, m, period_s, reference, settings):
    quick = dataclasses.replace(settings, outlier_rounds=1)
    costs = np.full(len(lags), np.inf)
    for k, lag in enumerate(lags):
        r = _aligned(t_meas, period_s, reference, lag)
        ok = np.isfinite(r[:, 0])
        if ok.sum() >= settings.min_samples:
            costs[k] = robust_fit(r[ok], m[ok], quick)[2]
    return costs


def _lag_search(t_meas, m, period_s, reference, settings):
    """Best lag (s): a coarse grid (5 steps) over the range, then ``lag_step_s`` around its
    best, refined by a parabola through the best three."""
    step = settings.lag_step_s
    coarse = np.arange(settings.min_lag_s, settings.max_lag_s + 0.5 * step, 5 * step)
    costs = _lag_costs(coarse, t_meas, m, period_s, reference, settings)
    best = int(np.argmin(costs))
    if not np.isfinite(costs[best]):
        raise CalibrationRefusedError(f'fewer than {settings.min_samples} samples overlap the '
                                      'reference')
    if best in (0, len(coarse) - 1):
        raise CalibrationRefusedError(
            f'the best time lag {coarse[best]:.3f} s lies at the end of the search range '
            f'[{settings.min_lag_s}, {settings.max_lag_s}] s: widen ~fit/min_lag_s and '
            '~fit/max_lag_s, or check the sensor and reference clocks')
    fine = coarse[best] + step * np.arange(-5, 6)
    costs = _lag_costs(fine, t_meas, m, period_s, reference, settings)
    k = int(np.clip(np.argmin(costs), 1, len(fine) - 2))
    c0, c1, c2 = costs[k - 1:k + 2]
    curvature = c0 - 2 * c1 + c2
    shift = 0.5 * (c0 - c2) / curvature if curvature > 0 and np.isfinite(curvature) else 0.0
    return float(fine[k] + np.clip(shift, -1, 1) * step)


def check_excitation(name: str, r: np.ndarray, yaw_rate: np.ndarray,
                     settings: CalibrationSettings) -> float:
    """Refuse a drive that did not move the sensor along both axes or turn the robot; returns
    the weaker axis' RMS flow (m/s)."""
    n = len(r)
    if n < 2:
        raise CalibrationRefusedError(f'{name}: no reference while it was recorded: check the '
                                 'reference topic and the clocks')
    second_moment = r.T @ r / n
    weak = float(math.sqrt(max(np.linalg.eigvalsh(second_moment)[0], 0.0)))
    if weak < settings.min_axis_rms_mps:
        raise CalibrationRefusedError(
            f'{name}: the drive moved it along one axis only (weaker axis RMS {weak:.3f} m/s < '
            f'{settings.min_axis_rms_mps} m/s): drive forward and sideways')
    turn = float(np.sqrt(np.mean(np.square(yaw_rate)))) if len(yaw_rate) else 0.0
    if turn < settings.min_yaw_rate_rms_radps:
        raise CalibrationRefusedError(
            f'{name}: the robot hardly turned (yaw rate RMS {turn:.3f} rad/s < '
            f'{settings.min_yaw_rate_rms_radps} rad/s): include turns on the spot, so that a '
            'sensor on the wrong port shows')
    return weak


def calibrate_sensor(name: str, t_meas, m, t_ref, v_base, position_xy, rotation_3x3,
                     settings: CalibrationSettings = CalibrationSettings(),
                     applied: SensorCalibration = IDENTITY) -> SensorFit:
    """One sensor's fit; raises :class:`CalibrationRefusedError`.

    :param t_meas: (N,) stamps of the sensor's twists, s.
    :param m: (N, 2) their velocities (optic frame, m/s), as published (``applied`` corrected).
    :param t_ref: (M,) increasing stamps of the reference twists, s.
    :param v_base: (M, 3) the reference twists of base_footprint (vx, vy m/s, wz rad/s).
    :param position_xy, rotation_3x3: the optic frame in base_footprint.
    """
    t_meas = np.asarray(t_meas, dtype=float)
    m = np.asarray(m, dtype=float).reshape(-1, 2)
    t_ref = np.asarray(t_ref, dtype=float)
    v_base = np.asarray(v_base, dtype=float).reshape(-1, 3)
    if len(t_ref) < 2 or np.any(np.diff(t_ref) <= 0):
        raise CalibrationRefusedError(f'{name}: the reference needs 2 or more increasing stamps')
    finite = np.all(np.isfinite(m), axis=1) & np.isfinite(t_meas)
    t_meas, m = t_meas[finite], m[finite]
    if len(t_meas) < settings.min_samples:
        raise CalibrationRefusedError(f'{name}: only {len(t_meas)} twists recorded (need '
                                 f'{settings.min_samples}): is the sensor publishing?')
    period = float(np.median(np.diff(t_meas)))
    r_ref = reference_flow(v_base, position_xy, rotation_3x3)
    span = (t_ref >= t_meas[0] - period) & (t_ref <= t_meas[-1])
    weak = check_excitation(name, r_ref[span], v_base[span, 2], settings)
    reference = WindowAverager(t_ref, r_ref)
    lag = _lag_search(t_meas, m, period, reference, settings)
    lags = window_lags(t_meas, m, period, reference, settings, lag)
    return _finish_fit(name, t_meas, m, period, reference, lags, weak, settings, applied)


def window_lags(t_meas, m, period, reference, settings, lag):
    """(N,) lag of each sample: searched again in each ``lag_window_s`` of the drive (the
    sensor's clock filter may still be settling: px4flow_node's stamps moved by 90 ms over a
    50 s drive), ``lag`` (the whole drive's) for a window with fewer than
    ``min_samples / 4`` samples, a flow below ``min_axis_rms_mps`` or no clear best lag."""
    lags = np.full(len(t_meas), lag)
    if settings.lag_window_s <= 0:
        return lags
    index = np.floor((t_meas - t_meas[0]) / settings.lag_window_s).astype(int)
    for k in np.unique(index):
        sel = index == k
        r = _aligned(t_meas[sel], period, reference, lag)
        moving = np.sqrt(np.nanmean(np.sum(r ** 2, axis=1))) if sel.sum() else 0.0
        if sel.sum() < settings.min_samples // 4 or not moving >= settings.min_axis_rms_mps:
            continue
        quick = dataclasses.replace(   # around the whole drive's lag: +-0.1 s
            settings, min_samples=max(10, settings.min_samples // 4),
            min_lag_s=max(settings.min_lag_s, lag - 0.1),
            max_lag_s=min(settings.max_lag_s, lag + 0.1))
        try:
            lags[sel] = _lag_search(t_meas[sel], m[sel], period, reference, quick)
        except CalibrationRefusedError:
            pass                                   # keep the whole drive's lag
    return lags


def _finish_fit(name, t_meas, m, period, reference, lags, weak, settings, applied):
    r = _aligned(t_meas, period, reference, lags)
    ok = np.isfinite(r[:, 0])
    r, m, lags = r[ok], m[ok], lags[ok]
    a, keep, rms = robust_fit(r, m, settings)
    rejected = 1.0 - keep.mean()
    if rejected > settings.max_outlier_fraction:
        raise CalibrationRefusedError(
            f'{name}: {100 * rejected:.0f} % of the samples are outliers (> '
            f'{100 * settings.max_outlier_fraction:.0f} %): the flow does not follow the '
            'reference (moving floor, poor texture, or the reference drops out)')
    signal = float(np.sqrt(np.mean(np.sum(r[keep] ** 2, axis=1))))
    if rms > settings.max_residual_ratio * signal:
        raise CalibrationRefusedError(
            f'{name}: the residual {rms:.3f} m/s is {rms / signal:.2f} of the flow '
            f'{signal:.3f} m/s (> {settings.max_residual_ratio}): a sensor on the wrong port, '
            'a floor that moved, or a poor texture')
    residual = SensorCalibration(abs(a), wrap_deg(-math.degrees(math.atan2(a.imag, a.real))))
    whole = applied.then(residual)
    if not settings.min_scale <= whole.scale <= settings.max_scale:
        raise CalibrationRefusedError(
            f'{name}: scale {whole.scale:.3f} outside [{settings.min_scale}, '
            f'{settings.max_scale}]: check ~focal_length_px and the mount height')
    return SensorFit(name, whole, residual, float(np.median(lags)), int(len(r)),
                     int(keep.sum()), rms, signal, weak,
                     {'period_s': period, 'lag_min_s': float(lags.min()),
                      'lag_max_s': float(lags.max())})


def sensor_clock_stamps(t_meas, raw_t, raw_device_s, wrap_s: float = 2 ** 32 * 1e-6,
                        max_jump_s: float = 1.0) -> np.ndarray:
    """The twists' stamps ``t_meas`` re-made from the sensor's own clock: each twist is paired
    with the raw message of the same stamp (px4flow_node publishes ``twist`` and ``opt_flow``
    of a frame with one stamp) and gets its sensor time (``raw_device_s``, the 32-bit
    microsecond counter in s, unwrapped) plus the median host-minus-sensor offset of its boot
    (a jump of more than ``max_jump_s`` between the two clocks' steps starts a new one). A
    stamp filter still settling moves the stamps by tens of milliseconds; the sensor's crystal
    does not. NaN for a twist without its raw message."""
    raw_t = np.asarray(raw_t, dtype=float)
    device = np.asarray(raw_device_s, dtype=float).copy()
    out = np.full(len(t_meas), np.nan)
    if len(raw_t) < 2:
        return out
    order = np.argsort(raw_t, kind='stable')
    raw_t, device = raw_t[order], device[order]
    steps = np.diff(device)
    steps[steps < -0.5 * wrap_s] += wrap_s                 # the counter wrapped
    device = device[0] + np.concatenate([[0.0], np.cumsum(steps)])
    boot = np.concatenate([[0], np.cumsum(np.abs(np.diff(raw_t) - steps) > max_jump_s)])
    offset = np.empty(len(raw_t))
    for b in np.unique(boot):
        sel = boot == b
        offset[sel] = np.median(raw_t[sel] - device[sel])
    k = np.clip(np.searchsorted(raw_t, t_meas), 0, len(raw_t) - 1)
    same = np.abs(raw_t[k] - np.asarray(t_meas, dtype=float)) < 1e-6
    out[same] = device[k[same]] + offset[k[same]]
    return out


def calibrate(measurements: dict, t_ref, v_base, frames: dict,
              settings: CalibrationSettings = CalibrationSettings(),
              applied: dict | None = None, clocks: dict | None = None) -> dict:
    """{name: SensorFit} for every sensor of ``measurements`` ({name: (t (N,), m (N, 2))});
    ``frames``: {name: (position_xy, rotation_3x3)}; ``applied``: {name: SensorCalibration}
    corrected in the recorded twists; ``clocks``: {name: (raw stamps, sensor times s)} of the
    sensors' raw messages, to re-stamp the twists by :func:`sensor_clock_stamps`. All or
    nothing: raises :class:`CalibrationRefusedError` with every refused sensor's reason, one
    per ``; ``."""
    applied = applied or {}
    fits, reasons = {}, []
    for name, (t_meas, m) in measurements.items():
        try:
            if clocks and name in clocks:
                t_meas = sensor_clock_stamps(t_meas, *clocks[name])
            position, rot = frames[name]
            fits[name] = calibrate_sensor(name, t_meas, m, t_ref, v_base, position, rot,
                                          settings, applied.get(name, IDENTITY))
        except CalibrationRefusedError as exc:
            text = str(exc)
            reasons.append(text if text.startswith(name) else f'{name}: {text}')
    if reasons:
        raise CalibrationRefusedError('; '.join(reasons))
    return fits


def calibration_yaml(fits: dict, header: str = '') -> str:
    """The calibration file for ``fits`` ({name: SensorFit}): ``sensors: {name: {scale,
    yaw_deg}}`` (what the stack loads) and ``fit:`` (lag, samples, residuals; for people)."""
    lines = [f'# {line}' if line else '#' for line in header.splitlines()]
    lines += [f'version: {FILE_VERSION}', 'sensors:']
    for name, fit in fits.items():
        cal = fit.calibration
        lines.append(f'  {name}: {{scale: {cal.scale:.5f}, yaw_deg: {cal.yaw_deg:.3f}}}')
    lines.append('fit:   # lag s (median, range over the drive), samples used / recorded, '
                 'residual and flow RMS m/s')
    for name, fit in fits.items():
        lag_range = [round(fit.info.get(k, fit.lag_s), 4) for k in ('lag_min_s', 'lag_max_s')]
        lines.append(f'  {name}: {{lag_s: {fit.lag_s:.4f}, lag_range_s: {lag_range}, '
                     f'inliers: {fit.inliers}, '
                     f'samples: {fit.samples}, residual_rms_mps: {fit.residual_rms_mps:.4f}, '
                     f'flow_rms_mps: {fit.signal_rms_mps:.4f}, '
                     f'weak_axis_rms_mps: {fit.weak_axis_rms_mps:.4f}}}')
    return '\n'.join(lines) + '\n'


def parse_calibration(data, what: str = 'calibration') -> dict:
    """{name: SensorCalibration} from a loaded calibration file; CalibrationFileError."""
    if not isinstance(data, dict) or not isinstance(data.get('sensors'), dict):
        raise CalibrationFileError(f'{what}: expected a mapping with "sensors: {{<optic '
                                   'frame>: {scale: .., yaw_deg: ..}}}"')
    unknown = sorted(set(data) - {'version', 'sensors', 'fit'})
    if unknown or data.get('version', FILE_VERSION) != FILE_VERSION:
        raise CalibrationFileError(f'{what}: unknown keys {unknown} or version '
                                   f'{data.get("version")!r} (expected {FILE_VERSION})')
    out = {}
    for name, entry in data['sensors'].items():
        if not isinstance(entry, dict) or set(entry) != {'scale', 'yaw_deg'}:
            raise CalibrationFileError(f'{what}: sensors/{name} must have exactly scale and '
                                       f'yaw_deg, got {entry!r}')
        values = [entry['scale'], entry['yaw_deg']]
        if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
            raise CalibrationFileError(f'{what}: sensors/{name}: scale and yaw_deg must be '
                                       f'numbers, got {entry!r}')
        try:
            out[str(name)] = SensorCalibration(float(values[0]), float(values[1]))
        except ValueError as exc:
            raise CalibrationFileError(f'{what}: sensors/{name}: {exc}') from None
    return out


def load_calibration(path: str) -> dict:
    """{name: SensorCalibration} of a calibration file; CalibrationFileError naming it."""
    import yaml
    try:
        with open(path, encoding='utf-8') as f:
            data = yaml.safe_load(f)
    except OSError as exc:
        raise CalibrationFileError(f'cannot read {path}: {exc.strerror}') from None
    except yaml.YAMLError:
        raise CalibrationFileError(f'{path} is not valid YAML') from None
    return parse_calibration(data, path)


def sensor_calibration(path: str, name: str) -> SensorCalibration:
    """The calibration of sensor ``name`` in the file ``path`` ('' = none: IDENTITY);
    CalibrationFileError when the file does not have it."""
    if not path:
        return IDENTITY
    table = load_calibration(path)
    if name not in table:
        raise CalibrationFileError(f'{path} has no calibration of {name} (has: '
                                   f'{", ".join(sorted(table)) or "none"})')
    return table[name]


def read_node_calibration(path: str, name: str, param: str = '~calibration_file'):
    """px4flow_node's calibration: :func:`sensor_calibration` of ``path`` for sensor ``name``,
    a bad file raised as the ConfigError (one line, exit status 2) naming ``param``."""
    from assembly_line_nav.ros.params import ConfigError
    try:
        return sensor_calibration(path, name)
    except CalibrationFileError as exc:
        raise ConfigError(f'{param}: {exc}') from None


#: px4flow_node's /diagnostics keys of the calibration it applies (preflight reads them).
DIAGNOSTIC_SCALE_KEY = 'calibration scale'
DIAGNOSTIC_YAW_KEY = 'calibration yaw (deg)'


def diagnostic_values(calibration: SensorCalibration):
    """[(key, value)] of the calibration applied, for the node's /diagnostics."""
    return [(DIAGNOSTIC_SCALE_KEY, f'{calibration.scale:.6g}'),
            (DIAGNOSTIC_YAW_KEY, f'{calibration.yaw_deg:.6g}')]


def describe(calibration: SensorCalibration, path: str) -> str:
    """One line for logs and diagnostics."""
    if not path:
        return 'none (uncalibrated)'
    return f'scale {calibration.scale:.4f}, yaw {calibration.yaw_deg:.2f} deg from {path}'
