"""Velocity filter over matched poses: ramps and turns followed without lag, standstill noise,
covariance consistency, the motion prior, outliers, gaps and configuration errors.

Synthetic poses at 25 Hz from an integrated body-twist profile, with white noise like the scan
matcher's (3 mm, 0.01 deg) and that covariance given to the filter. Stated bounds:

- noise-free speed ramp at 0.5 m/s^2: the smoothed twist within 0.5 cm/s from 0.2 s after a
  kink of the speed profile and within 2 cm/s at the kinks (it rounds them), the filtered one
  within 1.5 cm/s from 0.4 s into the ramp (a constant-velocity filter lags by about 6 cm/s all
  along the ramp);
- noise-free turn (yaw rate ramped at 1 rad/s^2) and a holonomic spin while driving straight:
  within 0.5 cm/s and 0.01 rad/s of the truth once the change has settled;
- noisy drive (standstill, ramps, turn): smoothed velocity RMS <= 1.6 cm/s (measured 1.2-1.3;
  the filtered twist 4.1-4.5, the former constant-velocity filter 2.9-3.5 cm/s);
- standstill with noise: smoothed RMS <= 1.5 cm/s, its covariance covering the error (normalised
  error squared of (vx, vy) on average below 3);
- a trajectory drawn from the filter's own model (Singer's decaying acceleration) with the
  poses' true covariance: the normalised error squared of the smoothed (vx, vy) averages 2
  (1.5 to 2.6), i.e. the covariance is neither optimistic nor pessimistic.
"""
import math
import unittest

import numpy as np
from scipy.signal import lfilter

from assembly_line_nav.localization.velocity_filter import VelocityFilter

PERIOD = 0.04
POS_STD = 0.003
YAW_STD = math.radians(0.01)
R = np.diag([POS_STD ** 2, POS_STD ** 2, YAW_STD ** 2])


def integrate(profile, duration, start=(0.0, 0.0, 0.0), step=0.001):
    """Poses and body twists of ``profile(t) -> (vx, vy, wz)`` (body frame), sampled at the
    pose period; integrated with 1 ms midpoint steps."""
    pose = np.array(start, dtype=float)
    times, poses, twists = [], [], []
    n_sub = int(round(PERIOD / step))
    for k in range(int(round(duration / PERIOD)) + 1):
        t = k * PERIOD
        times.append(t)
        poses.append(pose.copy())
        twists.append(np.array(profile(t), dtype=float))
        for i in range(n_sub):
            tm = t + (i + 0.5) * step
            vx, vy, wz = profile(tm)
            yaw = pose[2] + 0.5 * wz * step
            c, s = math.cos(yaw), math.sin(yaw)
            pose += step * np.array([c * vx - s * vy, s * vx + c * vy, wz])
    return np.array(times), np.array(poses), np.array(twists)


def run(times, poses, noise=0.0, seed=0, **kwargs):
    """Feed the poses (plus white noise of ``noise`` times the matcher's std); returns the
    filtered twists at each stamp and the smoothed twists with their stamps and covariances."""
    rng = np.random.default_rng(seed)
    vf = VelocityFilter(**kwargs)
    filtered, smoothed = [], []
    for t, p in zip(times, poses):
        z = p + noise * rng.normal(size=3) * np.array([POS_STD, POS_STD, YAW_STD])
        z[2] = (z[2] + math.pi) % (2 * math.pi) - math.pi
        vf.update(z, R, t)
        filtered.append(vf.velocity_body()[0])
        stamp, v, cov = vf.smoothed_velocity()
        smoothed.append((stamp, v, cov))
    return vf, np.array(filtered), smoothed


def smoothed_errors(smoothed, times, twists, t0=-1.0, t1=1e9):
    """Errors (vx, vy, wz) of the smoothed twists against the truth at their own stamps."""
    out, covs = [], []
    for stamp, v, cov in smoothed:
        if t0 <= stamp <= t1:
            k = int(round(stamp / PERIOD))
            assert abs(times[k] - stamp) < 1e-9
            out.append(v - twists[k])
            covs.append(cov)
    return np.array(out), np.array(covs)


def ramp(t, t_start, rate, top):
    return float(np.clip(rate * (t - t_start), 0.0, top))


def drive(t):
    """Standstill, ramp to 0.3 m/s at 0.5 m/s^2, a left turn, ramp down, standstill."""
    vx = ramp(t, 1.0, 0.5, 0.3) - ramp(t, 8.0, 0.5, 0.3)
    wz = ramp(t, 3.0, 1.0, 0.3) - ramp(t, 5.0, 1.0, 0.3)
    vy = 0.1 * (ramp(t, 5.5, 0.5, 0.1) - ramp(t, 6.5, 0.5, 0.1)) / 0.1
    return vx, vy, wz


class TestLagFreeTracking(unittest.TestCase):
    def test_speed_ramp_without_lag(self):
        times, poses, twists = integrate(lambda t: (ramp(t, 1.0, 0.5, 0.6), 0.0, 0.0), 2.5)
        _, filtered, smoothed = run(times, poses)
        window = (times >= 1.4) & (times <= 2.2)          # on the ramp (it ends at 2.2 s)
        err = np.abs(filtered[window, 0] - twists[window, 0])
        self.assertLess(err.max(), 0.015, 'the filtered twist lags the ramp')
        e, _ = smoothed_errors(smoothed, times, twists, 1.2, 2.0)
        self.assertLess(np.abs(e[:, 0]).max(), 0.005, 'the smoothed twist lags the ramp')
        e, _ = smoothed_errors(smoothed, times, twists, 0.0, 2.5)
        self.assertLess(np.abs(e[:, 0]).max(), 0.02, 'the smoothed twist misses a kink')

    def test_turn_rate_ramp(self):
        times, poses, twists = integrate(lambda t: (0.3, 0.0, ramp(t, 1.0, 1.0, 0.3)), 3.0)
        _, filtered, smoothed = run(times, poses)
        settled = times >= 1.8                            # the ramp ended at 1.3 s
        self.assertLess(np.abs(filtered[settled, :2] - twists[settled, :2]).max(), 0.005)
        self.assertLess(np.abs(filtered[settled, 2] - twists[settled, 2]).max(), 0.01)
        e, _ = smoothed_errors(smoothed, times, twists, 1.8)
        self.assertLess(np.abs(e[:, :2]).max(), 0.005)
        self.assertLess(np.abs(e[:, 2]).max(), 0.01)

    def test_holonomic_spin_while_driving_straight(self):
        # map velocity (0.3, 0) while turning at 0.2 rad/s: the body velocity rotates
        wz = 0.2

        def spin(t):
            yaw = wz * t
            return 0.3 * math.cos(yaw), -0.3 * math.sin(yaw), wz
        times, poses, twists = integrate(spin, 6.0)
        vf, filtered, smoothed = run(times, poses)
        settled = times >= 2.0
        self.assertLess(np.abs(filtered[settled, :2] - twists[settled, :2]).max(), 0.005)
        e, _ = smoothed_errors(smoothed, times, twists, 2.0)
        self.assertLess(np.abs(e[:, :2]).max(), 0.005)
        v_map, _ = vf.velocity_map()
        np.testing.assert_allclose(v_map[:2], [0.3, 0.0], atol=0.005)


class TestNoise(unittest.TestCase):
    def test_noisy_drive(self):
        times, poses, twists = integrate(drive, 10.0)
        sm_rms, f_rms = [], []
        for seed in range(3):
            _, filtered, smoothed = run(times, poses, noise=1.0, seed=seed)
            e, _ = smoothed_errors(smoothed, times, twists, 0.5)
            sm_rms.append(np.sqrt(np.mean(np.sum(e[:, :2] ** 2, axis=1))))
            m = times >= 0.5
            f_rms.append(np.sqrt(np.mean(np.sum((filtered[m, :2] - twists[m, :2]) ** 2, 1))))
        self.assertLess(max(sm_rms), 0.016)
        self.assertLess(np.mean(sm_rms), np.mean(f_rms), 'smoothing should beat filtering')

    def test_standstill_noise_and_consistency(self):
        times, poses, twists = integrate(lambda t: (0.0, 0.0, 0.0), 20.0)
        errs, nees = [], []
        for seed in range(3):
            _, _, smoothed = run(times, poses, noise=1.0, seed=seed)
            e, covs = smoothed_errors(smoothed, times, twists, 2.0)
            errs.append(e)
            nees.extend(ei[:2] @ np.linalg.solve(c[:2, :2], ei[:2]) for ei, c in
                        zip(e, covs))
        e = np.concatenate(errs)
        self.assertLess(np.sqrt(np.mean(np.sum(e[:, :2] ** 2, axis=1))), 0.015)
        self.assertLess(np.mean(nees), 3.0, 'velocity covariance does not cover the error')

    def test_covariance_consistent_on_the_model(self):
        # Singer's model: the twist rate a first-order Gauss-Markov process
        sigma, sigma_ang, tau = 0.3, 0.2, 0.6
        step, duration = 0.001, 6.0
        decay = math.exp(-step / tau)
        drive_std = np.array([sigma, sigma, sigma_ang]) * math.sqrt(1.0 - decay ** 2)
        nees = []
        for seed in range(4):
            rng = np.random.default_rng(100 + seed)
            n = int(duration / step) + 1
            drive = rng.normal(size=(n, 3)) * drive_std
            drive[0] = rng.normal(size=3) * [sigma, sigma, sigma_ang]    # stationary start
            rate = lfilter([1.0], [1.0, -decay], drive, axis=0)     # AR(1): the exact decay
            twist = np.cumsum(rate, axis=0) * step

            def profile(t, twist=twist):
                return twist[min(int(t / step), len(twist) - 1)]
            times, poses, twists = integrate(profile, duration, step=step)
            _, _, smoothed = run(times, poses, noise=1.0, seed=seed,
                                 maneuver_accel_std=sigma, angular_maneuver_accel_std=sigma_ang,
                                 maneuver_time_s=tau)
            e, covs = smoothed_errors(smoothed, times, twists, 2.0)
            nees.extend(ei[:2] @ np.linalg.solve(c[:2, :2], ei[:2]) for ei, c in
                        zip(e, covs))
        self.assertGreater(np.mean(nees), 1.5, 'velocity covariance pessimistic')
        self.assertLess(np.mean(nees), 2.6, 'velocity covariance optimistic')


class TestSmoother(unittest.TestCase):
    def test_smoothed_stamp_lags_by_the_configured_time(self):
        times, poses, _ = integrate(lambda t: (0.2, 0.0, 0.0), 1.0)
        vf = VelocityFilter(smoothing_lag_s=0.16)
        vf.update(poses[0], R, times[0])
        self.assertEqual(vf.smoothed_velocity()[0], times[0])     # only one pose yet
        for t, p in zip(times[1:], poses[1:]):
            vf.update(p, R, t)
        stamp = vf.smoothed_velocity()[0]
        self.assertAlmostEqual(stamp, times[-1] - 0.16, places=6)

    def test_zero_lag_is_the_filtered_twist(self):
        times, poses, _ = integrate(lambda t: (0.2, 0.05, 0.1), 1.0)
        vf = VelocityFilter(smoothing_lag_s=0.0)
        for t, p in zip(times, poses):
            vf.update(p, R, t)
        stamp, v, cov = vf.smoothed_velocity()
        self.assertEqual(stamp, times[-1])
        np.testing.assert_allclose(v, vf.velocity_body()[0])
        np.testing.assert_allclose(cov, vf.velocity_body()[1])

    def test_smoothed_covariance_smaller_than_filtered(self):
        times, poses, _ = integrate(lambda t: (0.2, 0.0, 0.0), 2.0)
        vf = VelocityFilter()
        for t, p in zip(times, poses):
            vf.update(p, R, t)
        _, _, cov_s = vf.smoothed_velocity()
        cov_f = vf.velocity_body()[1]
        self.assertTrue(np.all(np.linalg.eigvalsh(cov_f - cov_s) > -1e-12))
        self.assertLess(cov_s[0, 0], 0.5 * cov_f[0, 0])


class TestPriorAndRobustness(unittest.TestCase):
    def test_carried_robot_is_predicted_to_move(self):
        times, poses, _ = integrate(lambda t: (0.0, 0.2, 0.0), 2.0)   # carried sideways
        vf, _, _ = run(times, poses)
        pose, cov = vf.predict_pose(times[-1] + 0.1)
        self.assertAlmostEqual(pose[1] - poses[-1][1], 0.02, delta=0.002)
        self.assertEqual(cov.shape, (3, 3))
        # a gap restarts the pose but keeps the twist
        vf.update(poses[-1] + [0.0, 0.3, 0.0], R, times[-1] + 1.5)
        self.assertEqual(vf.restarts, 1)
        self.assertAlmostEqual(vf.velocity_body()[0][1], 0.2, delta=0.01)

    def test_prediction_over_a_gap_does_not_extrapolate_a_ramp(self):
        # speed ramp at 0.5 m/s^2 that ends at 1.6 s; the poses stop at 1.6 s
        times, poses, _ = integrate(lambda t: (ramp(t, 1.0, 0.5, 0.3), 0.0, 0.0), 1.6)
        vf, _, _ = run(times, poses)
        for gap in (0.2, 0.5, 0.9):
            pose, _ = vf.predict_pose(times[-1] + gap)
            cruise = poses[-1][0] + 0.3 * gap                 # it cruises on at 0.3 m/s
            ramp_on = cruise + 0.25 * gap ** 2                 # a ramp extrapolated
            self.assertLess(abs(pose[0] - cruise), 0.5 * (ramp_on - cruise) + 0.002,
                            f'gap {gap} s')

    def test_outlier_refused_then_restart(self):
        times, poses, _ = integrate(lambda t: (0.2, 0.0, 0.0), 2.0)
        vf, _, _ = run(times, poses)
        v_before = vf.velocity_body()[0]
        t = times[-1]
        jump = poses[-1] + [0.5, 0.0, 0.0]
        for k in range(1, 5):
            self.assertFalse(vf.update(jump + [0.2 * PERIOD * k, 0, 0], R, t + PERIOD * k))
        self.assertAlmostEqual(vf.velocity_body()[0][0], v_before[0], delta=0.005)
        self.assertTrue(vf.update(jump + [0.2 * PERIOD * 5, 0, 0], R, t + PERIOD * 5))
        self.assertEqual(vf.restarts, 1)
        np.testing.assert_allclose(vf.pose()[0][:2], (jump + [0.2 * PERIOD * 5, 0, 0])[:2])

    def test_single_outlier_moves_the_twist_little(self):
        # standstill, one pose 1.5 cm off (a partial match): the Huber update caps its pull
        times, poses, twists = integrate(lambda t: (0.0, 0.0, 0.0), 4.0)
        peaks = []
        for robust in (7.81, 1e6):
            vf = VelocityFilter(robust_chi2=robust)
            peak = 0.0
            for k, (t, p) in enumerate(zip(times, poses)):
                vf.update(p + ([0.015, 0.0, 0.0] if k == 50 else 0.0), R, t)
                peak = max(peak, abs(vf.smoothed_velocity()[1][0]))
            peaks.append(peak)
        self.assertLess(peaks[0], 0.9 * peaks[1])       # measured: 0.018 against 0.021 m/s

    def test_bad_poses_refused(self):
        vf = VelocityFilter()
        self.assertTrue(vf.update([0.0, 0.0, 0.0], R, 1.0))
        self.assertFalse(vf.update([math.nan, 0.0, 0.0], R, 1.04))
        self.assertFalse(vf.update([0.0, 0.0, 0.0], np.full((3, 3), math.inf), 1.04))
        self.assertFalse(vf.update([0.0, 0.0, 0.0], R, 0.9))          # older than the state
        self.assertTrue(np.all(np.isfinite(vf.velocity_body()[0])))

    def test_turning_through_pi(self):
        times, poses, twists = integrate(lambda t: (0.3, 0.0, 0.5), 10.0, start=(0, 0, 3.0))
        _, filtered, smoothed = run(times, poses)
        m = times >= 1.0
        self.assertLess(np.abs(filtered[m] - twists[m]).max(), 0.005)
        e, _ = smoothed_errors(smoothed, times, twists, 1.0)
        self.assertLess(np.abs(e).max(), 0.005)

    def test_bad_configuration(self):
        for kwargs in ({'maneuver_accel_std': 0.0}, {'angular_maneuver_accel_std': -1.0},
                       {'maneuver_time_s': math.nan}, {'gate_chi2': 'x'}, {'max_rejections': 0},
                       {'smoothing_lag_s': -0.1}, {'smoothing_lag_s': 5.0},
                       {'initial_velocity_std': 0.0}, {'robust_chi2': 0.0}):
            with self.assertRaises(ValueError, msg=str(kwargs)):
                VelocityFilter(**kwargs)
        with self.assertRaises(TypeError):
            VelocityFilter(accel_noise=0.005)         # the constant-velocity model's parameter


if __name__ == '__main__':
    unittest.main()
