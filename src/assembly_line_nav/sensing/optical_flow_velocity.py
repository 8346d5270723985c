"""PX4Flow flow fields -> velocity of the ground relative to the sensor, in the sensor's frame.

Axis and sign convention (the contract the simulated sensor in :mod:`sim_serial_devices`
reproduces):

* The ``optic_xx`` frames look down: x forward, y right, z down (base_link rolled by pi), which
  is the PX4 body convention (front, right, down) the PX4Flow firmware uses for its own axes.
  The sensor is mounted so that the axis along which it reports ``flow_x`` points along
  ``optic_xx`` +x (robot forward) and the ``flow_y`` axis along +y (robot right).
* The firmware's velocity is the *sensor's* velocity over the ground,
  ``flow_comp_m = -(flow/10) * h / (f_px * T)``. This module returns the *ground's* velocity
  relative to the sensor, the opposite sign::

      v_x = +(flow_x / 10) * h / (f_px * T),   v_y = +(flow_y / 10) * h / (f_px * T)

  with ``h`` the fixed mounting height (not the sonar, which cannot read 0.18 m), ``f_px`` the
  focal length in pixels and ``T`` the time covered by the message: the difference of
  consecutive ``time_usec`` (the flow is summed since the previous message the sensor sent).
  When a message was lost, the one after it covers only the time since the lost one, so ``T``
  is the running period estimate instead; a loss is known from the sequence numbers
  (``lost_before``) or, for a sender whose sequence number does not advance, from the sensor's
  own ``time_usec`` (a gap of more than :data:`GAP_RATIO` periods). Periods across a loss never
  enter the estimate.
* OPTICAL_FLOW_RAD swaps axes on the sensor (``integrated_x = sum px_y / f``,
  ``integrated_y = -sum px_x / f``), so ``v_x = -integrated_y * h / T_int`` and
  ``v_y = +integrated_x * h / T_int`` with ``T_int = integration_time_us``. The gyro terms are
  not used: the sensor does not tilt on a flat floor, and the yaw-induced flow is part of the
  ground's velocity at the sensor's point, which is what the estimator wants.

Noise model: the velocity variance per axis is ``sigma^2 * 255 / quality`` (the firmware's
quality is the share of textured tiles that matched, and the mean over fewer tiles is noisier)
plus the deci-pixel quantisation ``(0.1 h / (f_px T))^2 / 12``. Messages whose quality is below
``min_quality`` are not valid. Note the firmware's quantisation of quality: 0 (10 tiles or
fewer matched, flow forced to 0) or at least 112, in steps of about 10.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from assembly_line_nav.sensing.mavlink_flow import OpticalFlow, OpticalFlowRad
from assembly_line_nav.sensing.surface_kalman import PAPER_MEASUREMENT_SIGMA_MPS

#: Lens 16 mm over 6 um pixels binned 4x4 (24 um super-pixels): the PX4Flow's default optics.
DEFAULT_FOCAL_LENGTH_PX = 16.0 / 0.024
FULL_QUALITY = 255
#: A gap between consecutive ``time_usec`` longer than this many estimated periods means a
#: message was lost, even when the sequence numbers say nothing.
GAP_RATIO = 1.5
#: After this many gaps in a row without a sequence loss the sensor's rate changed: the
#: estimate restarts from the measured period.
RATE_CHANGE_COUNT = 3


def focal_length_px_from_mm(focal_length_mm: float, pixel_size_um: float) -> float:
    """Focal length in pixels from the lens focal length and the *effective* pixel pitch.

    :param pixel_size_um: pitch of the pixels the flow is measured in, binning included
        (PX4Flow: 6 um MT9V034 pixels binned 4x4 = 24 um).
    """
    if not (focal_length_mm > 0 and pixel_size_um > 0):
        raise ValueError("focal length (mm) and pixel size (um) must both be > 0, got "
                         f"{focal_length_mm} and {pixel_size_um}")
    return focal_length_mm / (pixel_size_um * 1e-3)


def velocity_from_flow(flow_x_dpix: float, flow_y_dpix: float, period_s: float,
                       focal_length_px: float, height_m: float) -> tuple[float, float]:
    """Ground velocity relative to the sensor (m/s, optic frame) from OPTICAL_FLOW counts."""
    scale = 0.1 * height_m / (focal_length_px * period_s)
    return flow_x_dpix * scale, flow_y_dpix * scale


def flow_from_velocity(vx_mps: float, vy_mps: float, period_s: float, focal_length_px: float,
                       height_m: float) -> tuple[float, float]:
    """Inverse of :func:`velocity_from_flow`: unrounded deci-pixels a sensor would sum."""
    scale = 10.0 * focal_length_px * period_s / height_m
    return vx_mps * scale, vy_mps * scale


def rad_flow_angles(msg: OpticalFlowRad) -> tuple[float, float]:
    """Flow of an OPTICAL_FLOW_RAD (rad) along optic +x and +y: the sensor swaps its axes
    (``integrated_x = sum px_y / f``, ``integrated_y = -sum px_x / f``); this swaps them back."""
    return -msg.integrated_y, msg.integrated_x


def rad_flow_dpix(msg: OpticalFlowRad, focal_length_px: float) -> tuple[float, float]:
    """The OPTICAL_FLOW deci-pixels (optic +x, +y, unrounded) equal to an OPTICAL_FLOW_RAD."""
    ax, ay = rad_flow_angles(msg)
    return 10.0 * focal_length_px * ax, 10.0 * focal_length_px * ay


@dataclass(frozen=True)
class FlowVelocityConfig:
    """Parameters of :class:`FlowVelocityConverter`.

    :ivar mount_height_m: height of the sensor above the floor, > 0 (no default: the robot
        description holds it, see :mod:`~assembly_line_nav.sensing.driver_config`).
    :ivar focal_length_px: focal length in (binned) pixels, > 0.
    :ivar min_quality: messages with quality below this are not valid, 0..255.
    :ivar sigma_mps: velocity noise (1 sigma, per axis) at full quality, > 0 (default: the
        paper's measurement sigma).
    :ivar max_period_s: a message covering more time than this is not valid (s).
    :ivar period_smoothing: weight of a new period in the running period estimate that
        replaces ``T`` when a message may have been lost, (0, 1].
    :ivar period_mode: ``measured``: ``T`` = difference of consecutive ``time_usec``;
        ``smoothed``: ``T`` = the running estimate. Use ``smoothed`` with firmware that stamps
        in whole milliseconds (2013: ``time_usec = boot_ms * 1000``, +-1 ms on an 8 ms period
        is +-12 % of velocity) while the true period is a fixed number of camera frames.
    """

    mount_height_m: float
    focal_length_px: float = DEFAULT_FOCAL_LENGTH_PX
    min_quality: int = 50
    sigma_mps: float = PAPER_MEASUREMENT_SIGMA_MPS
    max_period_s: float = 0.5
    period_smoothing: float = 0.1
    period_mode: str = "measured"

    def __post_init__(self):
        checks = (
            (math.isfinite(self.focal_length_px) and self.focal_length_px > 0,
             f"focal_length_px must be > 0, got {self.focal_length_px}"),
            (math.isfinite(self.mount_height_m) and self.mount_height_m > 0,
             f"mount_height_m must be > 0, got {self.mount_height_m}"),
            (0 <= self.min_quality <= FULL_QUALITY,
             f"min_quality must be in 0..255, got {self.min_quality}"),
            (math.isfinite(self.sigma_mps) and self.sigma_mps > 0,
             f"sigma_mps must be > 0, got {self.sigma_mps}"),
            (math.isfinite(self.max_period_s) and self.max_period_s > 0,
             f"max_period_s must be > 0, got {self.max_period_s}"),
            (0 < self.period_smoothing <= 1,
             f"period_smoothing must be in (0, 1], got {self.period_smoothing}"),
            (self.period_mode in ("measured", "smoothed"),
             f"period_mode must be 'measured' or 'smoothed', got {self.period_mode!r}"),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(message)


@dataclass(frozen=True)
class FlowVelocity:
    """Result of converting one message.

    :ivar valid: True if ``vx``/``vy`` may be used.
    :ivar reason: ``ok``, ``low_quality``, ``no_period`` (first message, period unknown),
        ``bad_period`` (time went backwards or the gap exceeds ``max_period_s``) or
        ``non_finite``.
    :ivar vx: ground velocity relative to the sensor along optic +x, m/s (NaN if not valid).
    :ivar vy: along optic +y, m/s (NaN if not valid).
    :ivar variance: per-axis velocity variance, (m/s)^2 (NaN if not valid).
    :ivar period_s: time the message covers, s (NaN if unknown).
    """

    valid: bool
    reason: str
    vx: float
    vy: float
    variance: float
    period_s: float
    quality: int


class FlowVelocityConverter:
    """Turns a stream of OPTICAL_FLOW / OPTICAL_FLOW_RAD messages from one sensor into
    velocities. Keeps the previous ``time_usec`` and a running period estimate.
    """

    def __init__(self, config: FlowVelocityConfig):
        self.config = config
        self._last_time_usec: int | None = None
        self._period_estimate_s: float | None = None
        self._time_gaps_in_row = 0
        #: messages converted with the period estimate because one before them was lost
        self.bridged = 0

    @property
    def period_estimate_s(self) -> float | None:
        """Running estimate of the sensor's message period (s), None before two messages."""
        return self._period_estimate_s

    def reset(self) -> None:
        """Forget the previous message (after a reconnect or sensor reboot)."""
        self._last_time_usec = None
        self._time_gaps_in_row = 0

    def _invalid(self, reason: str, period_s: float, quality: int) -> FlowVelocity:
        return FlowVelocity(False, reason, math.nan, math.nan, math.nan, period_s, quality)

    def _period(self, time_usec: int, lost_before: int) -> tuple[float | None, str]:
        """Time covered by this message, or None and why not."""
        last = self._last_time_usec
        self._last_time_usec = time_usec
        if last is None:
            return None, "no_period"
        dt = (time_usec - last) * 1e-6
        if not 0 < dt <= self.config.max_period_s:
            return None, "bad_period"
        estimate = self._period_estimate_s
        time_gap = estimate is not None and dt > GAP_RATIO * estimate
        self._time_gaps_in_row = self._time_gaps_in_row + 1 if time_gap and not lost_before else 0
        if self._time_gaps_in_row >= RATE_CHANGE_COUNT:
            self._time_gaps_in_row = 0
            self._period_estimate_s = estimate = None   # the rate changed: measure it again
        elif lost_before or time_gap:
            # A lost message may have been a flow message: this one covers only the time since
            # that one, so the gap between the messages we saw overstates T.
            if estimate is None:
                return None, "no_period"
            self.bridged += 1
            return estimate, "ok"
        if estimate is None:
            self._period_estimate_s = dt
        else:
            self._period_estimate_s += self.config.period_smoothing * (dt - estimate)
        if self.config.period_mode == "smoothed":
            return self._period_estimate_s, "ok"
        return dt, "ok"

    def _finish(self, vx: float, vy: float, period_s: float, quality: int) -> FlowVelocity:
        cfg = self.config
        if not (math.isfinite(vx) and math.isfinite(vy)):
            return self._invalid("non_finite", period_s, quality)
        if quality < cfg.min_quality or quality <= 0:
            return self._invalid("low_quality", period_s, quality)
        step = 0.1 * cfg.mount_height_m / (cfg.focal_length_px * period_s)
        variance = cfg.sigma_mps ** 2 * FULL_QUALITY / quality + step ** 2 / 12.0
        return FlowVelocity(True, "ok", vx, vy, variance, period_s, quality)

    def convert_optical_flow(self, msg: OpticalFlow, lost_before: int = 0) -> FlowVelocity:
        """Velocity from an OPTICAL_FLOW message.

        :param lost_before: messages lost just before this one (``MavlinkFrame.lost_before``).
        """
        period_s, reason = self._period(msg.time_usec, lost_before)
        if period_s is None:
            return self._invalid(reason, math.nan, msg.quality)
        cfg = self.config
        vx, vy = velocity_from_flow(msg.flow_x, msg.flow_y, period_s, cfg.focal_length_px,
                                    cfg.mount_height_m)
        return self._finish(vx, vy, period_s, msg.quality)

    def convert_optical_flow_rad(self, msg: OpticalFlowRad) -> FlowVelocity:
        """Velocity from an OPTICAL_FLOW_RAD message (its own integration time is used)."""
        self._last_time_usec = msg.time_usec
        period_s = msg.integration_time_us * 1e-6
        if msg.quality <= 0:   # no frame of the interval matched: the firmware sends T = 0
            return self._invalid("low_quality", period_s, msg.quality)
        if not 0 < period_s <= self.config.max_period_s:
            return self._invalid("bad_period", period_s, msg.quality)
        h = self.config.mount_height_m
        ax, ay = rad_flow_angles(msg)
        vx, vy = ax * h / period_s, ay * h / period_s
        return self._finish(vx, vy, period_s, msg.quality)


def twist_covariance(variance: float, unmeasured_variance: float = 1e6) -> list[float]:
    """Row-major 6x6 covariance for a TwistWithCovariance that measures linear x and y only.

    Linear z and the angular rates are not measured and get ``unmeasured_variance``.
    """
    cov = [0.0] * 36
    for i in range(6):
        cov[i * 7] = unmeasured_variance
    cov[0] = variance
    cov[7] = variance
    return cov
