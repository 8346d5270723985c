#!/usr/bin/env python3
"""Surface velocity estimator: cost per update, and an offline evaluation of the line detector.

Prints numbers, asserts nothing. Synthetic sensors: the true relative ground velocity at each
optic-flow sensor (inverse of eq. 2b) plus white noise of sigma 3 cm/s per axis at 100 Hz, the
robot holding still fully on the line (the sensors used are a subset: 1, 2 or 4 over the line),
odometry and estimator updates at 50 Hz, the defaults of config/surface_velocity_estimator.yaml.

Definitions: the line is *moving* from the instant its true speed leaves 0 until it is 0 again.
On-latency = first update reporting moving minus the start of the motion; off-latency = first
update reporting at rest minus the instant the line comes to rest. A false detection is a change
of the reported state while the true state does not change (10 minutes at rest per run).

Run: ``.venv/bin/python bench/bench_surface_estimator.py [--quick]`` (``make bench`` pins it to
one core).
"""
import argparse
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'src'))

from assembly_line_nav.common.line_world import World
from assembly_line_nav.common.robot_geometry import (
    OPTIC_NAMES,
    default_urdf_path,
    load_urdf,
)
from assembly_line_nav.sensing.surface_estimation import (
    EstimatorConfig,
    SurfaceVelocityEstimator,
    relative_ground_velocity,
)

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), '..'))
GEOMETRY = load_urdf(default_urdf_path())
LINE = World.load(os.path.join(ROOT, 'config', 'worlds', 'assembly_hall.yaml')).line
SIGMA = 0.03
SENSOR_RATE_HZ = 100.0
UPDATE_HZ = 50.0
POSE = (0.0, 0.0, 0.3)          # fully on the line, yawed 17 degrees
TWIST = (0.0, 0.0, 0.0)
SUBSETS = {1: ('optic_fl',), 2: ('optic_fl', 'optic_br'), 4: OPTIC_NAMES}


def make_estimator(config=None):
    est = SurfaceVelocityEstimator(GEOMETRY.wheel_names, GEOMETRY.steer_axes_xy, LINE,
                                   config or EstimatorConfig())
    for name in OPTIC_NAMES:
        f = GEOMETRY.frame(name)
        est.set_sensor_pose(name, f.rotation, f.xyz)
    return est


def readings_for(speed, names):
    """Noise-free sensor-frame readings (2,) per sensor at belt speed ``speed``."""
    c, s = math.cos(POSE[2]), math.sin(POSE[2])
    rot = np.array([[c, -s], [s, c]])
    out = []
    for name in names:
        f = GEOMETRY.frame(name)
        v_base = rot.T @ (speed * LINE.direction)
        v_rel = relative_ground_velocity(v_base, f.xyz[:2], TWIST)
        out.append((f.rotation.T @ np.r_[v_rel, 0.0])[:2])
    return np.array(out)


def simulate(speed_of_t, duration, names, seed, est=None):
    """Run the estimator on synthetic data; returns stamps, state, speed estimate, truth."""
    est = est or make_estimator()
    rng = np.random.default_rng(seed)
    cov = np.eye(2) * SIGMA ** 2
    unit = readings_for(1.0, names)           # readings are linear in the belt speed
    n = int(round(duration * SENSOR_RATE_HZ))
    every = int(round(SENSOR_RATE_HZ / UPDATE_HZ))
    noise = rng.normal(0.0, SIGMA, (n, len(names), 2))
    stamps, moving, est_speed, truth, out_speed = [], [], [], [], []
    for k in range(1, n + 1):
        t = k / SENSOR_RATE_HZ
        if k % every == 0:
            est.add_robot_state(t, POSE, TWIST)
        v_true = speed_of_t(t)
        for j, name in enumerate(names):
            est.add_measurement(name, t, unit[j] * v_true + noise[k - 1, j], cov, quality=200)
        if k % every == 0:
            e = est.update(t)
            stamps.append(t)
            moving.append(e.line_state_moving)
            est_speed.append(e.line_speed)
            out_speed.append(float(e.velocity[0] @ e.line_direction))
            truth.append(v_true)
    return (np.array(stamps), np.array(moving), np.array(est_speed), np.array(truth),
            np.array(out_speed))


def ramp_profile(t_on, ramp, t_off, speed=0.2):
    def f(t):
        if t < t_on:
            return 0.0
        if ramp > 0 and t < t_on + ramp:
            return speed * (t - t_on) / ramp
        if t < t_off:
            return speed
        if ramp > 0 and t < t_off + ramp:
            return speed * (1.0 - (t - t_off) / ramp)
        return 0.0
    return f


def bench_cost(n_updates, velocity_lag_s=None):
    """Cost per call. ``velocity_lag_s`` None: eq. 2b on the odometry's twist; a number: on
    board, eq. 2b on a separate velocity at 25 Hz stamped that far back, for which the flow
    waits (DEFERRED) until a velocity at or after its stamp arrives."""
    separate = velocity_lag_s is not None
    est = make_estimator(EstimatorConfig(velocity_from_odom=not separate))
    unit = readings_for(0.2, OPTIC_NAMES)
    cov = np.eye(2) * SIGMA ** 2
    t_meas, t_vel, t_upd = [], [], []

    def timed(samples, fn, *args):
        t0 = time.perf_counter()
        fn(*args)
        samples.append((time.perf_counter() - t0) * 1e6)

    for k in range(1, n_updates + 1):
        t = k / UPDATE_HZ
        est.add_robot_state(t, POSE, TWIST)
        for j, name in enumerate(OPTIC_NAMES):
            for half in (0.01, 0.0):
                timed(t_meas, est.add_measurement, name, t - half, unit[j], cov, 200)
        if separate and k % 2 == 0 and t > velocity_lag_s:
            timed(t_vel, est.add_robot_velocity, t - velocity_lag_s, TWIST)
        timed(t_upd, est.update, t)
    if separate:
        print(f'cost with a separate velocity at 25 Hz, {velocity_lag_s:g} s late (on board):')
    else:
        print('cost (one core, 4 sensors at 100 Hz, updates at 50 Hz):')
    rows = [('add_measurement', t_meas, 400)]
    if separate:
        rows.append(('add_robot_velocity (+ the waiting flow)', t_vel, 25))
    rows.append(('update', t_upd, 50))
    for label, samples, _ in rows:
        print(f'  {label}: median {np.median(samples):6.1f} us, '
              f'p95 {np.percentile(samples, 95):6.1f} us')
    per_second = sum(rate * np.median(samples) for _, samples, rate in rows)
    print(f'  CPU per second of data: {per_second / 1e3:.1f} ms ({per_second / 1e4:.2f} % of a '
          'core)')


def bench_false_alarms(minutes, seeds):
    print(f'false detections, line at rest, {minutes:g} min per run:')
    for count, names in SUBSETS.items():
        total, worst = 0, 0.0
        for seed in seeds:
            _, moving, est_speed, _, out_speed = simulate(lambda t: 0.0, minutes * 60.0, names,
                                                          seed)
            total += int(np.count_nonzero(np.diff(moving.astype(int)) == 1) + moving[0])
            worst = max(worst, float(np.max(np.abs(out_speed))))
        print(f'  {count} sensor(s) over the line: {total} false detections in '
              f'{len(seeds)} x {minutes:g} min; max |published speed| {worst:.4f} m/s')


def bench_latency(trials):
    print(f'detection latency (s) and filtered rmse while moving, {trials} runs each '
          '(0.2 m/s):')
    for ramp in (0.0, 0.5, 1.0):
        for count, names in SUBSETS.items():
            on_l, off_l, rmse, false = [], [], [], 0
            for seed in range(trials):
                t_on, t_off = 5.0, 15.0
                prof = ramp_profile(t_on, ramp, t_off)
                stamps, moving, est_speed, truth, _ = simulate(prof, 20.0, names, 100 + seed)
                rest_time = t_off + ramp
                after_on = stamps[(stamps >= t_on) & moving]
                on_l.append(after_on[0] - t_on if after_on.size else math.inf)
                after_off = stamps[(stamps >= rest_time) & ~moving]
                off_l.append(after_off[0] - rest_time if after_off.size else math.inf)
                false += int(np.any(moving[stamps < t_on]))
                sel = truth > 0
                rmse.append(float(np.sqrt(np.mean((est_speed[sel] - truth[sel]) ** 2))))
            print(f'  ramp {ramp:3.1f} s, {count} sensor(s): on mean {np.mean(on_l):.3f} '
                  f'max {np.max(on_l):.3f} | off mean {np.mean(off_l):.3f} '
                  f'max {np.max(off_l):.3f} | rmse mean {np.mean(rmse):.4f} '
                  f'max {np.max(rmse):.4f} m/s | early detections {false}')


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--quick', action='store_true', help='fewer and shorter runs')
    args = parser.parse_args()
    cfg = EstimatorConfig()
    print(f'detector: mu = {cfg.detect_speed_mps} m/s, threshold = {cfg.detect_threshold} nats; '
          f'filter gain at the nominal period {cfg.filter.nominal_gain:.4f}')
    bench_cost(500 if args.quick else 3000)
    bench_cost(500 if args.quick else 3000, velocity_lag_s=0.16)
    bench_latency(3 if args.quick else 20)
    bench_false_alarms(1.0 if args.quick else 10.0, (1,) if args.quick else (1, 2, 3))


if __name__ == '__main__':
    main()
