"""Steady-state Kalman filter of the surface speed: gain, variance, variable dt, weighting."""
import math
import unittest

import numpy as np
from filterpy.kalman import KalmanFilter

from assembly_line_nav.sensing.surface_kalman import (
    PAPER_MEASUREMENT_SIGMA_MPS,
    PAPER_PROCESS_SIGMA_MPS,
    SteadyStateSurfaceFilter,
    SurfaceFilterConfig,
    dare_prior_variance,
    fuse_measurements,
    quality_weight,
    steady_state_gain,
    steady_state_prior_variance,
)

Q0 = PAPER_PROCESS_SIGMA_MPS ** 2
R0 = PAPER_MEASUREMENT_SIGMA_MPS ** 2


class TestSurfaceKalman(unittest.TestCase):
    def test_closed_form_riccati_matches_scipy_dare(self):
        for q in (1e-8, Q0, 1e-4, 0.01):
            for r in (1e-6, R0, 0.1):
                p = steady_state_prior_variance(q, r)
                assert math.isclose(p, dare_prior_variance(q, r), rel_tol=1e-7), (q, r)
                # and it is a fixed point of one predict/update cycle
                assert math.isclose(p - p * p / (p + r) + q, p, rel_tol=1e-9)

    def test_time_varying_filterpy_filter_converges_to_the_steady_state_gain(self):
        kf = KalmanFilter(dim_x=1, dim_z=1)
        kf.F[:] = 1.0
        kf.H[:] = 1.0
        kf.Q[:] = Q0
        kf.R[:] = R0
        kf.P[:] = 1.0
        rng = np.random.default_rng(1)
        for _ in range(500):
            kf.predict()
            kf.update(0.2 + rng.normal(0.0, PAPER_MEASUREMENT_SIGMA_MPS))
        k_ss = steady_state_gain(Q0, R0)
        assert math.isclose(kf.K[0, 0], k_ss, rel_tol=1e-6)
        assert math.isclose(kf.P_prior[0, 0], dare_prior_variance(Q0, R0), rel_tol=1e-6)
        # the paper's numbers give a gain of about 0.105 per 10 ms sample (time constant ~95 ms)
        assert 0.09 < k_ss < 0.12

    def test_nominal_steps_use_the_steady_state_gain_and_variance(self):
        cfg = SurfaceFilterConfig()
        f = SteadyStateSurfaceFilter(cfg)
        gains = [f.step(0.01 * k, 0.0, R0) for k in range(1, 20)]
        assert np.allclose(gains, cfg.nominal_gain, rtol=1e-9)
        p_prior = steady_state_prior_variance(Q0, R0)
        assert math.isclose(f.variance(), (1 - cfg.nominal_gain) * p_prior, rel_tol=1e-9)
        # between corrections the variance grows with the process rate
        assert math.isclose(f.variance(f.t + 0.5), f.variance() + cfg.process_rate * 0.5,
                            rel_tol=1e-9)

    def test_output_noise_is_that_of_the_equivalent_low_pass(self):
        """White noise through gain K leaves variance K / (2 - K) sigma^2 (first-order low pass)."""
        f = SteadyStateSurfaceFilter()
        rng = np.random.default_rng(2)
        out = []
        for k in range(1, 40001):
            f.step(0.01 * k, 0.2 + rng.normal(0.0, PAPER_MEASUREMENT_SIGMA_MPS), R0)
            out.append(f.speed)
        out = np.array(out[1000:])
        k_ss = f.config.nominal_gain
        expected = math.sqrt(k_ss / (2 - k_ss)) * PAPER_MEASUREMENT_SIGMA_MPS
        assert abs(np.mean(out) - 0.2) < 0.002
        assert math.isclose(np.std(out), expected, rel_tol=0.08), (np.std(out), expected)

    def test_variable_dt_gain_grows_with_the_gap_and_skips_repeats(self):
        gains = []
        for dt in (0.001, 0.01, 0.1, 1.0, 10.0):
            f = SteadyStateSurfaceFilter()
            f.step(0.0, 0.0, R0)
            gains.append(f.step(dt, 0.1, R0))
        assert all(a < b for a, b in zip(gains, gains[1:])), gains
        assert gains[-1] > 0.9                    # after a long gap: trust the new measurement
        f = SteadyStateSurfaceFilter()
        f.step(1.0, 0.1, R0)
        x = f.speed
        assert f.step(1.0, 0.5, R0) == 0.0        # no time passed: nothing to learn
        assert f.speed == x
        assert f.step(0.5, 0.5, R0) == 0.0        # time never runs backwards
        assert f.speed == x

    def test_prediction_steps_do_not_shrink_the_next_gain(self):
        """A gap of predictions without data counts from the last correction."""
        a = SteadyStateSurfaceFilter()
        a.step(0.0, 0.0, R0)
        for k in range(1, 50):
            a.step(0.02 * k)
        b = SteadyStateSurfaceFilter()
        b.step(0.0, 0.0, R0)
        assert math.isclose(a.step(1.0, 0.1, R0), b.step(1.0, 0.1, R0), rel_tol=1e-12)

    def test_down_weighted_measurements_move_the_estimate_less(self):
        assert quality_weight(None, 50, 150) == 1.0
        assert quality_weight(40, 50, 150) == 0.0
        assert quality_weight(255, 50, 150) == 1.0
        assert math.isclose(quality_weight(50, 50, 150), 0.1)
        assert 0.1 < quality_weight(100, 50, 150) < 1.0
        assert quality_weight(60, 50, 0) == 1.0          # gate only
        full, weak = SteadyStateSurfaceFilter(), SteadyStateSurfaceFilter()
        full.step(0.0, 0.0, R0)
        weak.step(0.0, 0.0, R0)
        g_full = full.step(0.01, 0.2, R0)
        g_weak = weak.step(0.01, 0.2, R0 / quality_weight(60, 50, 150))
        assert 0 < g_weak < g_full
        assert 0 < weak.speed < full.speed

    def test_fusion_is_information_weighted(self):
        z, r = fuse_measurements([0.1, 0.3], [R0, R0])
        assert math.isclose(z, 0.2) and math.isclose(r, R0 / 2)
        z, r = fuse_measurements([0.0, 1.0], [1.0, 3.0])
        assert math.isclose(z, 0.25) and math.isclose(r, 0.75)
        assert fuse_measurements([], []) == (None, math.inf)

    def test_tracks_a_step_within_a_few_time_constants(self):
        f = SteadyStateSurfaceFilter()
        for k in range(1, 31):                    # 0.3 s of noiseless 0.2 m/s at 100 Hz
            f.step(0.01 * k, 0.2, R0)
        assert 0.19 < f.speed < 0.2

    def test_bad_input_is_refused(self):
        f = SteadyStateSurfaceFilter()
        for z, r in ((math.nan, R0), (0.1, 0.0), (0.1, math.inf), (0.1, None)):
            try:
                f.step(1.0, z, r)
            except ValueError:
                continue
            raise AssertionError(f'accepted z={z}, r={r}')
        for kwargs in ({'process_sigma_mps': 0.0}, {'measurement_sigma_mps': -1.0},
                       {'process_period_s': math.nan}):
            try:
                SurfaceFilterConfig(**kwargs)
            except ValueError:
                continue
            raise AssertionError(f'accepted {kwargs}')


if __name__ == '__main__':
    unittest.main()
