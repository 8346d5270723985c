#!/usr/bin/env python3
"""Benchmark: line_sim's real-time factor on one core (simulated seconds per wall second).

Prints the RTF of (1) raw physics (``mj_step`` only, 2 ms steps), (2) the stepping core with
a swerve driver at the 20 ms control period, and (3) the same with every sensor on: both S300
scans at 25 Hz, encoder model, ideal surface velocity, ground truth and the four optic-flow
frames' relative ground velocity every cycle. The robot straddles the running line. Run:
``make bench`` or ``taskset -c 0 .venv/bin/python bench/bench_sim.py``. Asserts nothing.
"""
import math
import os
import sys
import time

try:
    import assembly_line_nav  # noqa: F401  (the built workspace)
except ImportError:   # not sourced: the pure modules straight from the source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'src'))

import mujoco

from assembly_line_nav.common.line_world import SpeedProfile, World
from assembly_line_nav.common.robot_geometry import OPTIC_NAMES, default_urdf_path
from assembly_line_nav.sim.line_simulation import LineSimulation
from assembly_line_nav.sim.simple_swerve_drive import SimpleSwerveDrive

SIM_SECONDS = 20.0
ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')


def make():
    with open(default_urdf_path(), encoding='utf-8') as f:
        urdf = f.read()
    world = World.load(os.path.join(ROOT, 'config', 'worlds', 'assembly_hall.yaml'))
    profile = SpeedProfile(on_speed=0.2, ramp_time=1.0, schedule=((0.0, True),))
    return LineSimulation(urdf, world, profile, (0.0, -0.75, 0.0), seed=0)


def raw_physics():
    sim = make()
    n = round(SIM_SECONDS / sim.model.opt.timestep)
    start = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(sim.model, sim.data)
    wall = time.perf_counter() - start
    return SIM_SECONDS / wall, wall / n * 1e6


def core(sensors):
    sim = make()
    drive = SimpleSwerveDrive(sim.geometry)
    g = sim.geometry
    k = g.num_wheels
    cycles = round(SIM_SECONDS / sim.control_period)
    scan_every = round(1.0 / (sim.config.scan.rate * sim.control_period))
    scan_time = 0.0
    start = time.perf_counter()
    for c in range(cycles):
        p, _ = sim.measured_joint_state()
        surface, _ = sim.surface_velocity()
        steer, rates = drive.rates((0.0, 0.0, 0.0), p[:k], surface)
        if sensors:
            sim.base_pose_3d()
            sim.base_twist_3d()
            sim.joint_efforts()
            for name in OPTIC_NAMES:
                sim.ground_velocity_in_frame(name)
            if c % scan_every == 0:
                t0 = time.perf_counter()
                for frame in sim.scanners:
                    sim.scan(frame)
                scan_time += time.perf_counter() - t0
        sim.set_wheel_targets(g.steer_joints, steer, g.drive_joints, rates)
        sim.step()
    wall = time.perf_counter() - start
    scans = 2 * math.ceil(cycles / scan_every)
    return SIM_SECONDS / wall, wall / cycles * 1e3, (scan_time / scans * 1e3 if sensors else 0)


def main():
    rtf, step_us = raw_physics()
    print(f'raw physics (mj_step, 2 ms):            RTF {rtf:7.1f}   {step_us:6.1f} us/step')
    rtf, cycle_ms, _ = core(sensors=False)
    print(f'core + swerve driver (20 ms cycles):    RTF {rtf:7.1f}   {cycle_ms:6.3f} ms/cycle')
    rtf, cycle_ms, scan_ms = core(sensors=True)
    print(f'core + every sensor (2 scans @ 25 Hz):  RTF {rtf:7.1f}   {cycle_ms:6.3f} ms/cycle'
          f'   ({scan_ms:.3f} ms per 541-beam scan)')
    print('(the ROS node adds message publishing and the lockstep round trip with the '
          'controller; see the experiment runs\' wall_time_s in results/*/metrics.json)')


if __name__ == '__main__':
    main()
