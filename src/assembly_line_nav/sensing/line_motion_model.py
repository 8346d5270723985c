"""The line's starts and stops from the belt's position: scan poses plus integrated optic flow.

Pure core (numpy, time passed in) used by sensing.surface_estimation. A robot standing fully on
the line is carried by it: its optic flow (the ground relative to each sensor) stays zero when
the line starts, and only the robot's absolute motion shows the start. Differentiating the scan
matcher's poses into a velocity needs smoothing, and the smoother's lag (0.16 s, plus the ramp
blurred over it) lets the robot drift centimetres before the estimate follows. Here nothing is
differentiated. For each sensor over the line, the belt's displacement along its direction is

    B(t) = P_s(t) . d + integral of (R(yaw) v_rel,s) . d dt,

the sensor's map position from the scan matcher's pose (``/scan_matcher/pose``, one per scan,
~1 mm noise) plus the integral of its flow (the ground relative to the sensor, rotated into map,
along the line's direction ``d``). The belt cannot move otherwise, so B is flat while the line
rests, whatever the robot does, and grows like ``dv (t - t0)^2 / (2 T)`` after a start at t0
that ramps the speed by ``dv`` over ``T`` (the line's two states and known ramp, paper Sec. II).
:class:`BeltDisplacement` builds the samples of B, one per scan pose, as soon as every sensor's
flow has reached the pose's stamp (or after ``pose_wait_s``).

:func:`ramp_glr` is the sequential test at the newest sample: a generalised likelihood ratio of
"the belt's speed changed by ``dv`` at t0 with the known ramp" against "it did not", maximised
over the onset t0 within ``search_s`` (which backdates the onset), against a reference level
(at rest) or line (moving: the pre-change speed fitted) from the ``reference_s`` before t0.
:class:`RampTracker` then follows the ramp with the learned size and ramp time from the
backdated onset, so the speed follows the ramp with no lag (with ``refit`` it refits the onset
and the size to every new sample of B; off by default: the robot's own walk back against the
belt puts errors of several mm into B through the scans' and the flow's timing, which the fit
followed and the robot answered); after the ramp and ``settle_s`` the estimator hands over to
its Kalman filter on the eq. 2b measurements (which then confirm). :class:`CycleLearner` keeps
the learned on-speed and ramp times (start and stop), from configured defaults, refitted from B
at each completed change (:func:`fit_ramp_time`).

The ramp is detected some 0.25 s after its onset, and until then the published speed was the
old one: the robot was carried (and the odometry, which integrates the published speed, did not
see it) by the ramp's displacement since the backdated onset. While the ramp is followed the
published speed therefore adds a catch-up, the displacement still missing (the ramp's since
shortly before the onset, less the published speed's integral) divided by ``catch_up_s``
(:func:`catch_up_speed`), so that the published speed's integral meets the belt's: the
compensated controller walks the robot back by what it was carried, and the odometry and the
truth agree again.
"""
from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

START = 'start'
STOP = 'stop'


@dataclass(frozen=True)
class LineMotionConfig:
    """Parameters of the position-domain start/stop detection (SI units)."""

    enabled: bool = True
    pose_sigma_m: float = 0.0012           # noise of one sample of B (scan pose + flow), m
    threshold: float = 12.0                # GLR decision threshold, nats
    reference_s: float = 0.6               # reference window before a start's onset, s
    stop_reference_s: float = 1.0          # reference window (line fit) before a stop, s
    search_s: float = 0.5                  # onsets searched this far back from the newest, s
    onset_step_s: float = 0.01             # onset grid step, s
    min_reference_samples: int = 8
    rest_slope_max_mps: float = 0.02       # a start is tested only on a flat reference
    on_speed_mps: float = 0.20             # default on-speed before one is learned, m/s
    ramp_s: float = 1.0                    # default ramp time (start and stop), s
    settle_s: float = 0.5                  # after a ramp, model kept this long, s
    model_speed_sigma_mps: float = 0.01    # sigma of the speed while following the model
    refit: bool = False                    # refit the followed ramp to every new sample
    pose_delay_s: float = 0.02             # a scan pose is the robot's this long before its
    #                                        stamp (s): B is smoothest so (a recorded run)
    catch_up_s: float = 0.0                # time constant of the displacement catch-up, s (0: off)
    max_catch_up_mps: float = 0.05         # the catch-up's largest speed, m/s
    flow_gap_s: float = 0.05               # a flow gap longer than this breaks its integral, s
    pose_wait_s: float = 0.1               # a pose waits at most this long for the flow, s
    history_s: float = 3.0                 # samples of B kept, s

    def __post_init__(self):
        for name in ('pose_sigma_m', 'threshold', 'reference_s', 'stop_reference_s',
                     'search_s', 'onset_step_s', 'rest_slope_max_mps', 'on_speed_mps',
                     'ramp_s', 'model_speed_sigma_mps', 'flow_gap_s', 'pose_wait_s',
                     'history_s'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')
        for name in ('settle_s', 'catch_up_s', 'max_catch_up_mps', 'pose_delay_s'):
            if not getattr(self, name) >= 0:
                raise ValueError(f'{name} must be >= 0, got {getattr(self, name)!r}')
        if self.min_reference_samples < 2:
            raise ValueError('min_reference_samples must be >= 2')
        if self.history_s < self.stop_reference_s + self.search_s:
            raise ValueError('history_s must cover stop_reference_s + search_s')


def ramp_shape(tau, ramp_s):
    """Displacement per unit change of speed ``tau`` s after the onset of a linear ramp of
    ``ramp_s`` s (s): 0 before, ``tau^2 / (2 T)`` during, ``tau - T / 2`` after."""
    tau = np.maximum(np.asarray(tau, dtype=float), 0.0)
    return np.where(tau < ramp_s, 0.5 * tau * tau / ramp_s, tau - 0.5 * ramp_s)


def ramp_speed(tau, ramp_s):
    """Fraction of the change of speed reached ``tau`` s after the onset (0..1)."""
    return min(1.0, max(0.0, tau / ramp_s))


def glr_projection(t, q, sigma_m, fit_slope):
    """(n, n) matrix P with ``s^T P z`` the generalised likelihood ratio's correlation of a
    signal s with the samples z once the nuisance level (and, with ``fit_slope``, slope) is
    profiled out: ``P = W - W A (A^T W A)^-1 A^T W``, W the inverse of the samples' covariance
    (white scan noise ``sigma_m`` plus the flow integral's random walk, steps of variance q)."""
    n = t.size
    walk = np.cumsum(q) - q[0]
    cov = sigma_m * sigma_m * np.eye(n) + np.minimum.outer(walk, walk)
    w = np.linalg.inv(cov)
    cols = [np.ones(n), t] if fit_slope else [np.ones(n)]
    a = np.stack(cols, axis=1)
    wa = w @ a
    return w - wa @ np.linalg.solve(a.T @ wa, wa.T)


def _slope(t, z):
    """Least-squares slope of z over t (nan for fewer than two distinct times)."""
    tc = t - t.mean()
    den = float(tc @ tc)
    return float(tc @ (z - z.mean())) / den if den > 0 else math.nan


def ramp_glr(t, z, q, dv, ramp_s, config, moving=False):
    """The sequential test at the newest sample of B.

    The alternative: the speed changed by ``dv`` at an onset t0 within ``search_s`` of the
    newest sample, ramped over ``ramp_s``; the null: it did not. The samples of the last
    ``search_s`` + reference window are used; the unknown level (and, while the line moves,
    the speed before the change) is profiled out. At rest the samples before the search window
    must be flat (slope below ``rest_slope_max_mps``): a belt already moving is no start.

    :param t: (n,) ascending sample times (s)
    :param z: (n,) belt displacement samples B (m)
    :param q: (n,) variance of the flow integral's step ending at each sample (m^2)
    :param dv: change of speed of the alternative (m/s)
    :param ramp_s: ramp time of the alternative (s)
    :param config: :class:`LineMotionConfig`
    :param moving: the line moves (a stop is tested: slope profiled out)
    :return: ``(statistic (nats), onset (s))`` of the best onset, or None when too few
        reference samples
    """
    t, z, q = (np.asarray(a, dtype=float) for a in (t, z, q))
    window = config.search_s + (config.stop_reference_s if moving else config.reference_s)
    keep = t > t[-1] - window if t.size else np.zeros(0, dtype=bool)
    t, z, q = t[keep], z[keep], q[keep]
    n_ref = config.min_reference_samples
    if t.size < n_ref + 1:
        return None
    tr = t - t[-1]
    old = tr <= -config.search_s
    if not moving and (np.count_nonzero(old) < n_ref
                       or not abs(_slope(tr[old], z[old])) <= config.rest_slope_max_mps):
        return None
    n = int(config.search_s / config.onset_step_s)
    onsets = -config.onset_step_s * np.arange(1, n + 1)
    onsets = onsets[onsets >= tr[n_ref - 1]]
    if onsets.size == 0:
        return None
    proj = glr_projection(tr, q, config.pose_sigma_m, moving)
    signal = dv * ramp_shape(tr[None, :] - onsets[:, None], ramp_s)
    sp = signal @ proj
    stat = sp @ z - 0.5 * np.einsum('ij,ij->i', sp, signal)
    best = int(np.argmax(stat))
    return float(stat[best]), float(onsets[best] + t[-1])


def fit_ramp(t, z, v_from, onsets, ramp_s, dv_prior, prior_weight):
    """Least-squares onset and change of speed of one ramp in the samples of B.

    Model: ``z = c + v_from t + dv G(t - t0)``, c and dv fitted per onset (dv with a prior
    ``dv_prior`` of weight ``prior_weight`` = sigma_B^2 / sigma_prior^2), the onset the best of
    ``onsets``.

    :return: ``(t0, dv, sse)``
    """
    t = np.asarray(t, dtype=float)
    tr = t - t[-1]
    y = np.asarray(z, dtype=float) - v_from * tr
    onsets = np.asarray(onsets, dtype=float) - t[-1]
    g = ramp_shape(tr[None, :] - onsets[:, None], ramp_s)
    n = float(t.size)
    sg, sgg, sy, sgy = g.sum(axis=1), (g * g).sum(axis=1), y.sum(), g @ y
    a11, a12, a22 = n, sg, sgg + prior_weight
    det = a11 * a22 - a12 * a12
    b2 = sgy + prior_weight * dv_prior
    dv = (a11 * b2 - a12 * sy) / det
    c = (sy - a12 * dv) / a11
    res = y[None, :] - c[:, None] - dv[:, None] * g
    sse = (res * res).sum(axis=1) + prior_weight * (dv - dv_prior) ** 2
    best = int(np.argmin(sse))
    return float(onsets[best] + t[-1]), float(dv[best]), float(sse[best])


def fit_ramp_time(t, z, v_from, onset, ramp_s, span_s=0.15, step_s=0.005):
    """The ramp time that best explains a completed change: onsets within ``span_s`` of
    ``onset`` and ramp times from half to twice ``ramp_s``; returns ``(t0, T, dv)``."""
    best = None
    onsets = onset + np.arange(-span_s, span_s + 0.5 * step_s, step_s)
    for ramp in np.linspace(0.5 * ramp_s, 2.0 * ramp_s, 31):
        t0, dv, sse = fit_ramp(t, z, v_from, onsets, ramp, 0.0, 0.0)
        if best is None or sse < best[0]:
            best = (sse, t0, float(ramp), dv)
    return best[1], best[2], best[3]


def catch_up_speed(missing_m, config):
    """Speed (m/s) added to the followed ramp's to publish ``missing_m`` more displacement
    within about ``catch_up_s`` (0: none), at most ``max_catch_up_mps``."""
    if config.catch_up_s <= 0:
        return 0.0
    limit = config.max_catch_up_mps
    return min(limit, max(-limit, missing_m / config.catch_up_s))


class BeltDisplacement:
    """Samples of the belt's displacement B along its direction (see the module docstring).

    Feed every flow measurement (:meth:`add_flow`) and every scan pose (:meth:`add_pose`, with
    the along-line map position of each sensor over the line), then call :meth:`process` to turn
    the poses whose flow is complete into samples (``self.t``, ``self.z``).
    """

    def __init__(self, config):
        self.config = config
        self._flow = {}        # name -> (stamps, integrals, variances, segment ids)
        self._segment = {}     # name -> current segment id
        self._poses = deque()  # (t, {name: along position}) waiting for the flow
        self._last_pose = None
        self.t = deque()
        self.z = deque()
        self.q = deque()       # variance of the flow integral's step ending at each sample
        self.gaps = 0
        self.skipped = 0       # poses dropped because no sensor's flow had reached them

    def add_flow(self, name, t, along_mps, var_mps2):
        """Flow of the ground relative to sensor ``name`` at t, along the line in map (m/s),
        the mean over the period that ends at t, with its variance (m^2/s^2)."""
        stamps, values, variances, segs = self._flow.setdefault(name, ([], [], [], []))
        if stamps and t <= stamps[-1]:
            return
        seg = self._segment.get(name, 0)
        if stamps and t - stamps[-1] <= self.config.flow_gap_s:
            dt = t - stamps[-1]
            value = values[-1] + along_mps * dt
            variance = variances[-1] + var_mps2 * dt * dt
        else:
            seg += 1
            self._segment[name] = seg
            value = variance = 0.0
        stamps.append(t)
        values.append(value)
        variances.append(variance)
        segs.append(seg)
        keep = t - self.config.history_s
        while stamps[0] < keep:
            del stamps[0], values[0], variances[0], segs[0]

    def add_pose(self, t, positions):
        """A scan pose at t: ``{sensor name: along-line map position (m)}`` of the sensors
        over the line (an empty dict breaks the samples)."""
        self._poses.append((t, dict(positions)))

    def _integral(self, name, t):
        """(flow integral at t, its variance, segment id) or None outside the sensor's flow
        history."""
        entry = self._flow.get(name)
        if entry is None:
            return None
        stamps, values, variances, segs = entry
        i = bisect.bisect_left(stamps, t)
        if i == 0 or i == len(stamps):
            if i < len(stamps) and stamps[i] == t:
                return values[i], variances[i], segs[i]
            return None
        if segs[i] != segs[i - 1]:
            return None
        a = (t - stamps[i - 1]) / (stamps[i] - stamps[i - 1])
        return (values[i - 1] + a * (values[i] - values[i - 1]),
                variances[i - 1] + a * (variances[i] - variances[i - 1]), segs[i])

    def _newest_flow(self, name):
        """Stamp of sensor ``name``'s newest flow, or None before its first."""
        entry = self._flow.get(name)
        return entry[0][-1] if entry is not None and entry[0] else None

    def _flow_short_of(self, name, t):
        """Sensor ``name`` has flow, but not yet up to t."""
        newest = self._newest_flow(name)
        return newest is not None and newest < t

    def _ready(self, t_pose, positions, now):
        if now - t_pose > self.config.pose_wait_s:
            return True
        for name in positions:
            newest = self._newest_flow(name)
            if newest is None or newest < t_pose:
                return False
        return True

    def process(self, now):
        """Turn the waiting poses whose flow has arrived into samples; returns how many."""
        made = 0
        while self._poses and self._ready(self._poses[0][0], self._poses[0][1], now):
            t, positions = self._poses.popleft()
            made += self._sample(t, positions)
        return made

    def _sample(self, t, positions):
        here = {}
        for name, pos in positions.items():
            integral = self._integral(name, t)
            if integral is not None:
                here[name] = (pos + integral[0], integral[1], integral[2])
        if positions and not here and all(self._flow_short_of(n, t) for n in positions):
            # the pose gave up waiting (pose_wait_s) while every sensor's flow was still short
            # of its stamp (a late flow, not a gap in it): drop the pose and step from the last
            # one when the next comes; the flow integrals stay continuous meanwhile. Taking it
            # as a break restarted B, and a start or stop in the next second went undetected.
            self.skipped += 1
            return 0
        last, self._last_pose = self._last_pose, (t, here)
        if last is None or t <= last[0]:
            return 0
        steps = [(b - last[1][n][0], v - last[1][n][1]) for n, (b, v, seg) in here.items()
                 if n in last[1] and last[1][n][2] == seg]
        if not steps:
            self._break()
            return 0
        if not self.z:
            self.t.append(last[0])
            self.z.append(0.0)
            self.q.append(0.0)
        k = len(steps)
        self.t.append(t)
        self.z.append(self.z[-1] + sum(d for d, _ in steps) / k)
        self.q.append(sum(v for _, v in steps) / (k * k))
        keep = t - self.config.history_s
        while self.t[0] < keep:
            self.t.popleft()
            self.z.popleft()
            self.q.popleft()
        return 1

    def _break(self):
        if self.z:
            self.gaps += 1
        self.t.clear()
        self.z.clear()
        self.q.clear()

    def arrays(self, since=-math.inf):
        """(t, z, q) arrays of the samples at or after ``since``."""
        t, z, q = (np.fromiter(d, dtype=float, count=len(d)) for d in (self.t, self.z, self.q))
        keep = t >= since
        return t[keep], z[keep], q[keep]


@dataclass
class Ramp:
    """A change of the line's speed in progress: ``v_from`` + ``dv`` ramped over ``ramp_s``
    from ``t0``."""

    kind: str           # START or STOP
    t0: float           # s, onset (backdated by the test, refitted)
    dv: float           # m/s, change of speed (refitted)
    v_from: float       # m/s, speed before it
    ramp_s: float       # s
    t_detect: float     # s, stamp of the sample that decided it
    dv_prior: float     # m/s, the learned change

    def speed(self, t):
        return self.v_from + self.dv * ramp_speed(t - self.t0, self.ramp_s)

    def displacement(self, t_a, t_b):
        """The belt's displacement from t_a to t_b (m) on this ramp."""
        return (self.v_from * (t_b - t_a)
                + self.dv * float(ramp_shape(t_b - self.t0, self.ramp_s)
                                  - ramp_shape(t_a - self.t0, self.ramp_s)))

    @property
    def v_to(self):
        return self.v_from + self.dv

    def settled(self, t, settle_s):
        return t >= self.t0 + self.ramp_s + settle_s


class CycleLearner:
    """Learned on-speed (signed along the line) and ramp times, from configured defaults."""

    def __init__(self, config):
        self.on_speed = config.on_speed_mps
        self.start_ramp_s = config.ramp_s
        self.stop_ramp_s = config.ramp_s
        self._stop_learned = False
        self.cycles = 0

    def learn(self, ramp, ramp_s):
        """A completed change: its fitted ramp time (until a stop is learned, a start's is the
        stops' too), and for a start the level reached."""
        if ramp.kind == START:
            self.on_speed = abs(ramp.v_to)
            self.start_ramp_s = ramp_s
            if not self._stop_learned:
                self.stop_ramp_s = ramp_s
        else:
            self.stop_ramp_s = ramp_s
            self._stop_learned = True
        self.cycles += 1


class RampTracker:
    """Detects starts and stops in B and follows a detected ramp (see the module docstring)."""

    def __init__(self, config):
        self.config = config
        self.belt = BeltDisplacement(config)
        self.learner = CycleLearner(config)
        self.ramp = None            # the Ramp being followed, or None
        self.detections = 0
        self.last_statistic = 0.0
        self.quiet_since = -math.inf   # s, the line's speed has been steady since

    def restart(self, t):
        """The line's state changed at t by another detector: test only later samples."""
        self.ramp = None
        self.quiet_since = t

    def test(self, moving, speed):
        """Run the test at the newest sample: a start when ``moving`` is False, else a stop of
        the belt moving at ``speed`` (m/s); returns a new :class:`Ramp` or None."""
        cfg = self.config
        if self.ramp is not None:
            return None
        t, z, q = self.belt.arrays(since=self.quiet_since)
        if moving:
            ramp_s = self.learner.stop_ramp_s
            changes = [-speed]
        else:
            ramp_s = self.learner.start_ramp_s
            changes = [self.learner.on_speed, -self.learner.on_speed]
        best = None
        for dv in changes:
            result = ramp_glr(t, z, q, dv, ramp_s, cfg, moving)
            if result is not None and (best is None or result[0] > best[0]):
                best = (*result, dv)
        self.last_statistic = 0.0 if best is None else best[0]
        if best is None or best[0] < cfg.threshold:
            return None
        v_from = speed if moving else 0.0
        self.ramp = Ramp(STOP if moving else START, best[1], best[2], v_from, ramp_s,
                         float(t[-1]), best[2])
        self.detections += 1
        return self.ramp

    def refit(self):
        """Refit the followed ramp's onset and size to the samples since its reference."""
        ramp, cfg = self.ramp, self.config
        if ramp is None:
            return
        t, z, _ = self.belt.arrays(since=ramp.t0 - cfg.reference_s)
        if t.size < cfg.min_reference_samples or t[-1] <= ramp.t0:
            return
        onsets = ramp.t0 + np.arange(-0.1, 0.1 + 1e-9, 0.005)
        onsets = onsets[(onsets > t[0]) & (onsets < t[-1])]
        if onsets.size == 0:
            return
        # a firm prior: the robot's own reaction to the detection (walking back against the
        # belt) puts centimetre-per-second errors into B through the scan stamps' and the
        # flow's timing, which a free fit would follow and the robot would answer
        prior_sigma = 0.1 * abs(ramp.dv_prior) + 0.005
        weight = (cfg.pose_sigma_m / prior_sigma) ** 2
        ramp.t0, ramp.dv, _ = fit_ramp(t, z, ramp.v_from, onsets, ramp.ramp_s, ramp.dv_prior,
                                       weight)

    def finish(self):
        """End the followed ramp: learn its ramp time (and on-speed); returns it."""
        ramp, cfg = self.ramp, self.config
        self.ramp = None
        if ramp is None:
            return None
        self.quiet_since = ramp.t0 + ramp.ramp_s
        t, z, _ = self.belt.arrays(since=ramp.t0 - cfg.reference_s)
        if t.size > cfg.min_reference_samples and t[-1] > ramp.t0 + ramp.ramp_s:
            t0, ramp_s, dv = fit_ramp_time(t, z, ramp.v_from, ramp.t0, ramp.ramp_s)
            ramp.t0, ramp.dv = t0, dv
            self.learner.learn(ramp, ramp_s)
            self.quiet_since = ramp.t0 + ramp_s
        return ramp
