"""The odometry node's core: rectified (eq. 3) and nominal odometry, one joint-state tick at a time.

Surface velocity messages are kept in a bounded :class:`StampedHistory`; each tick of the wheel
encoders takes the one nearest to its own stamp (joint states may lag behind in their queue),
within ``surface_timeout_s``. With one, eq. 3 is applied (a wheel on the line whose surface
velocity is stale is down-weighted by WheelOdometry); without one the rectified odometry
integrates the encoders' twist with ``unrectified_std`` added to its covariance (on the line it
is then wrong), and the tick says so explicitly: :attr:`OdometryTick.rectified` is False. That
flag, not the covariance, is what consumers must use (the node publishes the rectified twist
only for rectified ticks). Time is passed in; nothing here imports rospy.
"""
import math
from dataclasses import dataclass

import numpy as np

from assembly_line_nav.localization.stamped_history import StampedHistory
from assembly_line_nav.localization.wheel_odometry import TwistEstimate, WheelOdometry

#: How long surface velocity messages are kept (s), and at most how many (20 s at 100 Hz would
#: be 2000; 2 s at up to 200 Hz fits in 400).
SURFACE_HISTORY_S = 2.0
SURFACE_HISTORY_ITEMS = 400


@dataclass(frozen=True)
class OdometryConfig:
    """Parameters of :class:`RectifiedOdometry` (m/s, s)."""

    encoder_velocity_std_mps: float = 0.005
    stale_surface_std_mps: float = 0.5
    surface_timeout_s: float = 0.25
    unrectified_std_mps: float = 0.3

    def __post_init__(self):
        for name, value in vars(self).items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be a finite number > 0, got {value!r}')


@dataclass(frozen=True)
class OdometryTick:
    """What one joint-state tick gives."""

    rectified: bool                # eq. 3 applied with a surface velocity within the timeout
    rectified_twist: TwistEstimate  # the twist integrated into the rectified pose
    nominal_twist: TwistEstimate    # encoders only


class RectifiedOdometry:
    """Rectified and nominal wheel odometry of one robot.

    :param axes_xy: (N, 2) steering-axis positions in base_footprint (m).
    :param wheel_radius: m.
    :param config: :class:`OdometryConfig`.
    """

    def __init__(self, axes_xy, wheel_radius, config=None):
        self.cfg = config or OdometryConfig()
        enc, stale = self.cfg.encoder_velocity_std_mps, self.cfg.stale_surface_std_mps
        self.rectified = WheelOdometry(axes_xy, wheel_radius, enc, stale)
        self.nominal = WheelOdometry(axes_xy, wheel_radius, enc, stale)
        self.surface = StampedHistory(SURFACE_HISTORY_S, SURFACE_HISTORY_ITEMS)
        self.unrectified_ticks = 0

    def add_surface(self, stamp, surface):
        """A surface velocity message (wheel_odometry.SurfaceAtWheels) stamped ``stamp`` (s)."""
        self.surface.add(stamp, surface)

    def tick(self, stamp, steer_angles, drive_rates):
        """Advance both odometries to ``stamp`` (s) with these joint readings."""
        nominal = self.nominal.twist(steer_angles, drive_rates)
        surface = self.surface.nearest(stamp, self.cfg.surface_timeout_s)
        if surface is not None:
            rect = self.rectified.twist(steer_angles, drive_rates, surface)
        else:
            self.unrectified_ticks += 1
            var = self.cfg.unrectified_std_mps ** 2
            rect = TwistEstimate(nominal.twist, nominal.covariance + np.eye(3) * var,
                                 nominal.residual_rms, False)
        self.nominal.integrate(nominal, stamp)
        self.rectified.integrate(rect, stamp)
        return OdometryTick(surface is not None, rect, nominal)
