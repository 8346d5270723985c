"""Is the line moving or at rest? A CUSUM test on the measured speed along the line.

An assembly line operates in two states, on and off (paper Sec. II), so sensing its motion is a
change-detection problem. :class:`LineStateDetector` runs Page's CUSUM on the log-likelihood
ratio of two Gaussian hypotheses for each (fused) measurement ``z`` of the speed along the line
with variance ``r``:

* at rest: ``s = 0``;
* moving: ``|s| = detect_speed`` (the smallest speed that must be detected).

While the line is at rest, one CUSUM per direction accumulates
``(mu / r) (+-z - mu / 2)``; when one exceeds ``threshold`` the line is declared moving in that
direction. While it moves, a third CUSUM accumulates ``(mu / r) (mu / 2 - dir * z)`` and declares
it at rest. The information-weighted mean of the measurements since the deciding statistic last
left zero (Page's estimate of the change point) is kept as ``change_mean``: the estimator
restarts its filter there, so that a step of the line does not wait for the low pass. Increments
are in nats, so the sum of several independent measurements is the same
whether they come one by one or fused into one (see surface_kalman.fuse_measurements).

Design numbers (sigma 3 cm/s per sample, mu = 5 cm/s): each sample at rest drifts the statistic
down by ``mu^2 / (2 sigma^2) = 1.39`` nats and a sample at the moving speed drifts it up by the
same amount, so the false-alarm run length grows like ``exp(threshold)`` while the delay grows
only linearly, ``threshold / 1.39`` samples at ``mu`` and a few samples at 0.2 m/s. The delay and
the false-alarm rate for the project's sensors are measured by bench/bench_surface_estimator.py.
"""
import math


class LineStateDetector:
    """Two-state (at rest / moving) CUSUM detector of the line's motion.

    :param detect_speed_mps: speed ``mu`` of the moving hypothesis (m/s), > 0
    :param threshold: decision threshold in nats (log-likelihood ratio), > 0
    :param bidirectional: also detect motion against the line's nominal direction
    """

    def __init__(self, detect_speed_mps=0.05, threshold=16.0, bidirectional=True):
        if not (math.isfinite(detect_speed_mps) and detect_speed_mps > 0):
            raise ValueError(f'detect_speed_mps must be > 0, got {detect_speed_mps!r}')
        if not (math.isfinite(threshold) and threshold > 0):
            raise ValueError(f'threshold must be > 0, got {threshold!r}')
        self.mu = float(detect_speed_mps)
        self.threshold = float(threshold)
        self.bidirectional = bool(bidirectional)
        self.moving = False
        self.direction = 0          # +1 along the line's direction, -1 against, 0 at rest
        self.g_pos = 0.0
        self.g_neg = 0.0
        self.g_rest = 0.0
        # information-weighted sums (sum z / r, sum 1 / r) since each statistic last left 0
        self._sums = {'pos': [0.0, 0.0], 'neg': [0.0, 0.0], 'rest': [0.0, 0.0]}
        self.t_change = None        # time of the last decided change (s)
        self.change_mean = None     # m/s, mean of the measurements since the change point
        self.changes = 0

    @property
    def statistic(self):
        """The CUSUM statistic that decides the next change (nats)."""
        return self.g_rest if self.moving else max(self.g_pos, self.g_neg)

    def update(self, t, z, r):
        """Feed one measurement ``z`` (m/s along the line) of variance ``r`` taken at ``t`` (s).

        :return: True when the state changed with this measurement.
        """
        if not (math.isfinite(z) and math.isfinite(r) and r > 0):
            raise ValueError(f'measurement must be finite with variance > 0: z={z!r}, r={r!r}')
        scale = self.mu / r
        half = 0.5 * self.mu
        if self.moving:
            self.g_rest = self._accumulate('rest', self.g_rest,
                                           scale * (half - self.direction * z), z, r)
            if self.g_rest > self.threshold:
                self._set(t, 'rest', moving=False, direction=0)
                return True
            return False
        self.g_pos = self._accumulate('pos', self.g_pos, scale * (z - half), z, r)
        if self.bidirectional:
            self.g_neg = self._accumulate('neg', self.g_neg, scale * (-z - half), z, r)
        if self.g_pos > self.threshold:
            self._set(t, 'pos', moving=True, direction=1)
            return True
        if self.g_neg > self.threshold:
            self._set(t, 'neg', moving=True, direction=-1)
            return True
        return False

    def set_state(self, t, moving, direction=0):
        """Impose the state another detector decided at t (s): the statistics restart from 0,
        ``change_mean`` is left unset. ``direction`` is +1 / -1 when moving, else ignored."""
        if moving and direction not in (1, -1):
            raise ValueError(f'direction must be +1 or -1 when moving, got {direction!r}')
        self._set(t, 'rest', moving=bool(moving), direction=direction if moving else 0)
        self.change_mean = None

    def _accumulate(self, key, g, increment, z, r):
        sums = self._sums[key]
        g = g + increment
        if g <= 0.0:
            sums[0] = sums[1] = 0.0
            return 0.0
        sums[0] += z / r
        sums[1] += 1.0 / r
        return g

    def _set(self, t, key, moving, direction):
        sz, si = self._sums[key]
        self.change_mean = sz / si if si > 0 else None
        self.moving = moving
        self.direction = direction
        self.g_pos = self.g_neg = self.g_rest = 0.0
        for sums in self._sums.values():
            sums[0] = sums[1] = 0.0
        self.t_change = t
        self.changes += 1
