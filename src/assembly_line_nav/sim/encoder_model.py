"""What the wheel encoders report: joint positions and rates with noise and quantization.

The Rob@Work 3 motors carry incremental encoders (the reference driver config: 4096 counts times
gear 21 on the drives, 8000 counts times belt 4 on the steering). A reading is quantized to whole
counts after white noise is added; rates get their own white noise and are quantized to the rate
one count per control period would give (``velocity_resolution``; 0 disables). Steering positions
are wrapped to [-pi, pi); drive positions are continuous. Deterministic for a given rng.
"""
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EncoderSpec:
    """Encoder of one group of joints. Units: counts per joint revolution, rad, rad/s."""

    counts_per_rev: float = 0.0          # 0 = no position quantization
    position_noise: float = 0.0          # rad, standard deviation
    velocity_noise: float = 0.0          # rad/s, standard deviation
    velocity_resolution: float = 0.0     # rad/s, 0 = no rate quantization

    def validate(self, what):
        for name in ('counts_per_rev', 'position_noise', 'velocity_noise', 'velocity_resolution'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f'{what} encoder: {name} must be finite and >= 0, got {value}')


def quantize(values, step):
    """Round values to the nearest multiple of step (no-op for step 0)."""
    values = np.asarray(values, dtype=float)
    if step <= 0:
        return values.copy()
    return np.round(values / step) * step


class EncoderModel:
    """Turns true joint positions and rates into encoder readings."""

    def __init__(self, spec, rng, wrap=False):
        spec.validate('joint')
        self.spec = spec
        self.rng = rng
        self.wrap = wrap

    def measure(self, positions, velocities):
        """(positions, velocities) as the encoders report them, same shapes as the inputs."""
        s = self.spec
        p = np.asarray(positions, dtype=float)
        v = np.asarray(velocities, dtype=float)
        if s.position_noise > 0:
            p = p + self.rng.normal(0.0, s.position_noise, p.shape)
        if s.velocity_noise > 0:
            v = v + self.rng.normal(0.0, s.velocity_noise, v.shape)
        p = quantize(p, 2 * math.pi / s.counts_per_rev if s.counts_per_rev > 0 else 0.0)
        v = quantize(v, s.velocity_resolution)
        if self.wrap:
            p = (p + math.pi) % (2 * math.pi) - math.pi
        return p, v
