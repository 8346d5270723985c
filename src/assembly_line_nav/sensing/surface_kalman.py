"""Steady-state Kalman filter on the line's surface speed (paper Sec. VI-A).

The state is one speed ``s`` (m/s): the belt's speed along its known direction of motion. The
process model is a random walk, ``s_k+1 = s_k + w_k``; the paper sizes the process noise from the
variation of the line's speed while it is on, ``3 sigma = 1 cm/s``, and the measurement noise from
bench tests, ``sigma = 3 cm/s``. The filter runs with the steady-state gain, i.e. as a first-order
low pass whose gain is the Kalman gain the time-varying filter converges to.

Conventions used here:

* The process noise is specified per *process period* ``T0`` (the nominal sensor period,
  10 ms = 100 Hz by default): ``Var(w) = process_sigma^2`` over ``T0``. Internally it is a rate
  ``q = process_sigma^2 / T0`` (m^2/s^3), so a step of length ``dt`` adds ``q * dt``. This is the
  *variable-dt form*: when updates come at irregular intervals the gain is the steady-state gain
  of a filter that would run at that interval, which grows with ``dt`` (after a long gap the
  filter trusts the next measurement more) and shrinks to 0 for ``dt -> 0``.
* A measurement carries its own variance ``r`` (m^2/s^2). Several measurements that arrive in the
  same step are fused first (information-weighted mean, see :func:`fuse_measurements`). A
  low-quality measurement is *down-weighted* by dividing its weight into its variance
  (:func:`quality_weight`), which lowers the steady-state gain for that step.

For the scalar random walk the discrete algebraic Riccati equation has the closed form used in
:func:`steady_state_prior_variance`; :func:`dare_prior_variance` solves the same equation with
``scipy.linalg.solve_discrete_are`` and the tests check that both agree with the gain a
time-varying ``filterpy`` filter converges to.
"""
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from filterpy.kalman import KalmanFilter

PAPER_PROCESS_SIGMA_MPS = 0.01 / 3.0     # 3 sigma = 1 cm/s (Sec. VI-A)
PAPER_MEASUREMENT_SIGMA_MPS = 0.03       # 3 cm/s (Sec. VI-A)
DEFAULT_PROCESS_PERIOD_S = 0.01          # nominal sensor period the process noise refers to


def steady_state_prior_variance(q_step, r):
    """Steady-state *prior* variance P of the scalar random walk filter (closed-form DARE).

    ``P = P - P^2 / (P + r) + q`` gives ``P^2 - q P - q r = 0``, whose positive root is returned.

    :param q_step: process noise variance added over one step (m^2/s^2), >= 0
    :param r: measurement variance (m^2/s^2), > 0
    :return: P (m^2/s^2)
    """
    return 0.5 * (q_step + math.sqrt(q_step * q_step + 4.0 * q_step * r))


def dare_prior_variance(q_step, r):
    """The same steady-state prior variance from ``scipy.linalg.solve_discrete_are``.

    The filter's Riccati equation is the dual of the control one: A -> F^T = 1, B -> H^T = 1.
    """
    x = scipy.linalg.solve_discrete_are(np.array([[1.0]]), np.array([[1.0]]),
                                        np.array([[q_step]]), np.array([[r]]))
    return float(x[0, 0])


def steady_state_gain(q_step, r):
    """Steady-state Kalman gain K = P / (P + r) for step noise ``q_step`` and variance ``r``."""
    p = steady_state_prior_variance(q_step, r)
    return p / (p + r)


def quality_weight(quality, zero_below, full_at):
    """Weight in [0, 1] of a measurement from the sensor's quality (0..255): the estimator's
    ``quality_weight_zero_below`` / ``quality_weight_full_at`` ramp.

    ``quality < zero_below`` gives 0 (reject). Between ``zero_below`` and ``full_at`` the weight
    rises linearly from a tenth to 1; at or above ``full_at`` it is 1. With
    ``full_at <= zero_below`` quality only gates (weight 1 above the gate). An unknown quality
    (None) counts as full.
    """
    if quality is None:
        return 1.0
    if quality < zero_below:
        return 0.0
    if full_at <= zero_below or quality >= full_at:
        return 1.0
    frac = (quality - zero_below) / float(full_at - zero_below)
    return 0.1 + 0.9 * frac


def fuse_measurements(values, variances):
    """Information-weighted mean of independent scalar measurements.

    :return: ``(z, r)``: the fused value and its variance, or ``(None, inf)`` for no input.
    """
    values = np.asarray(values, dtype=float)
    variances = np.asarray(variances, dtype=float)
    if values.size == 0:
        return None, math.inf
    info = 1.0 / variances
    total = float(np.sum(info))
    return float(np.sum(values * info) / total), 1.0 / total


@dataclass(frozen=True)
class SurfaceFilterConfig:
    """Noise model of :class:`SteadyStateSurfaceFilter` (SI units)."""

    process_sigma_mps: float = PAPER_PROCESS_SIGMA_MPS
    process_period_s: float = DEFAULT_PROCESS_PERIOD_S
    measurement_sigma_mps: float = PAPER_MEASUREMENT_SIGMA_MPS

    def __post_init__(self):
        for name in ('process_sigma_mps', 'process_period_s', 'measurement_sigma_mps'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')

    @property
    def process_rate(self):
        """Process noise rate q (m^2/s^3): variance added per second of prediction."""
        return self.process_sigma_mps ** 2 / self.process_period_s

    @property
    def nominal_gain(self):
        """Steady-state gain at the nominal period with the nominal measurement noise."""
        return steady_state_gain(self.process_sigma_mps ** 2, self.measurement_sigma_mps ** 2)


class SteadyStateSurfaceFilter:
    """Scalar steady-state Kalman filter of the line's speed, on a filterpy ``KalmanFilter``.

    ``step(t, z, r)`` predicts to ``t`` and, if ``z`` is given, corrects with the steady-state gain
    for the time since the last correction and the measurement's variance. ``variance(t)`` is the
    steady-state posterior variance of the last correction plus the process noise accumulated
    since.
    """

    def __init__(self, config=None, initial_speed=0.0):
        self.config = config or SurfaceFilterConfig()
        self.kf = KalmanFilter(dim_x=1, dim_z=1)
        self.kf.F[:] = 1.0
        self.kf.H[:] = 1.0
        q0 = self.config.process_sigma_mps ** 2
        r0 = self.config.measurement_sigma_mps ** 2
        p_prior = steady_state_prior_variance(q0, r0)
        self.kf.Q[:] = q0
        self.kf.R[:] = r0
        self.kf.K[:] = p_prior / (p_prior + r0)
        self._posterior_var = (1.0 - self.kf.K[0, 0]) * p_prior
        self.kf.P[:] = self._posterior_var
        self.kf.x[:] = initial_speed
        self.t = None            # time of the last step (s)
        self._t_corr = None      # time of the last correction (s)
        self.updates = 0

    @property
    def speed(self):
        return float(self.kf.x[0, 0])

    @property
    def last_gain(self):
        return float(self.kf.K[0, 0])

    def variance(self, t=None):
        """Variance (m^2/s^2) of the estimate at time t (default: the last step)."""
        t = self.t if t is None else t
        extra = 0.0
        if t is not None and self._t_corr is not None and t > self._t_corr:
            extra = self.config.process_rate * (t - self._t_corr)
        return self._posterior_var + extra

    def reset(self, speed):
        """Set the state, e.g. to 0 when the line is known to be at rest."""
        self.kf.x[:] = speed

    def step(self, t, z=None, r=None):
        """Advance to time ``t`` (s); correct with measurement ``z`` (m/s) of variance ``r``.

        The gain is the steady-state gain for the time since the last correction (the first
        correction uses the nominal period). Time never runs backwards: an older ``t`` counts as
        no time passing, and a correction after no time passing is skipped. Returns the gain used
        (0 when nothing was corrected).
        """
        self.t = t if self.t is None else max(self.t, t)
        self.kf.predict_steadystate()
        if z is None:
            return 0.0
        if not (math.isfinite(z) and r is not None and math.isfinite(r) and r > 0):
            raise ValueError(f'measurement must be finite with variance > 0: z={z!r}, r={r!r}')
        if self._t_corr is None:
            dt = self.config.process_period_s
        else:
            dt = self.t - self._t_corr
        if dt <= 0.0:
            return 0.0
        p_prior = steady_state_prior_variance(self.config.process_rate * dt, r)
        gain = p_prior / (p_prior + r)
        self.kf.K[:] = gain
        self.kf.update_steadystate(z)
        self._posterior_var = (1.0 - gain) * p_prior
        self.kf.P[:] = self._posterior_var
        self._t_corr = self.t
        self.updates += 1
        return gain
