#!/usr/bin/env python3
"""Benchmark: the undercarriage controller's compute time per control cycle (one core).

Prints median / 95th percentile / max of one cycle (set_command + set_surface_velocity +
update) for the nominal and the compensated controller, and of building the WheelCommands
message the node publishes. Run: ``make bench`` or
``taskset -c 0 .venv/bin/python bench/bench_controller.py``. It asserts nothing.
"""
import os
import sys
import time

import numpy as np

try:
    import assembly_line_nav  # noqa: F401  (the built workspace, with messages)
except ImportError:   # not sourced: the pure modules straight from the source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'src'))

from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.control.undercarriage_controller import UndercarriageController

CYCLES = 20000
DT = 0.02


def bench(compensate):
    g = load_urdf(default_urdf_path())
    ctrl = UndercarriageController(g.steer_axes_xy, g.wheel_radius, g.steer_rate_limit,
                                   g.drive_rate_limit, compensate=compensate)
    rng = np.random.default_rng(1)
    angles = np.zeros(4)
    times = np.empty(CYCLES)
    surface = np.tile([0.1, 0.0], (4, 1))
    on_line = np.array([True, True, False, False])
    for k in range(CYCLES):
        t = k * DT
        twist = 0.3 * np.sin([t * 0.5, t * 0.3, t * 0.7]) + rng.normal(0, 0.01, 3)
        start = time.perf_counter()
        ctrl.set_command(t, *twist)
        ctrl.set_surface_velocity(t, surface, on_line)
        out = ctrl.update(t, angles)
        times[k] = time.perf_counter() - start
        angles = angles + out.steer_velocity * DT
    return times


def bench_message():
    try:
        from assembly_line_nav.msg import WheelCommands
    except ImportError:
        return None
    times = np.empty(CYCLES)
    values = np.arange(4, dtype=float)
    for k in range(CYCLES):
        start = time.perf_counter()
        msg = WheelCommands()
        msg.steer_target_position = [float(v) for v in values]
        msg.steer_target_velocity = [float(v) for v in values]
        msg.steer_target_error = [float(v) for v in values]
        msg.drive_target_velocity = [float(v) for v in values]
        times[k] = time.perf_counter() - start
    return times


def report(name, times):
    us = times[100:] * 1e6
    print(f'{name:34s} median {np.median(us):7.1f} us   p95 {np.percentile(us, 95):7.1f} us   '
          f'max {us.max():8.1f} us   ({len(us)} cycles)')


def main():
    print(f'undercarriage controller, {CYCLES} cycles at {1 / DT:.0f} Hz of simulated time; '
          f'budget per cycle at 50 Hz: 20000 us')
    report('nominal (compensate=false)', bench(False))
    report('compensated (Algorithm 1)', bench(True))
    msg_times = bench_message()
    if msg_times is not None:
        report('WheelCommands message build', msg_times)
    else:
        print('WheelCommands message build: skipped (workspace not sourced)')


if __name__ == '__main__':
    main()
