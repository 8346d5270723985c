#!/usr/bin/env python3
"""Benchmark: CPU time of the scan matcher per pair of scans (2 x 541 beams), one core.

The hall (config/worlds/assembly_hall.yaml) is mapped with known poses at 0.025 m (3 levels);
then a robot drives a loop through it and every 40 ms a pair of simulated S300 scans is
projected (scan_geometry.project_scan, with footprint filter), and matched jointly from the
constant-velocity prior (scan_matching.ScanLocalizer: motion compensation, rejection, three
levels of Gauss-Newton, covariance, degeneracy analysis, velocity filter). Prints median, 95th
percentile and max of the CPU time (time.process_time) for: projection, matching, and the
mapping-mode map update (all 3 levels plus the snapshot refresh; in the node this runs in a
background thread, off the critical path). Also the pose error, for sanity. Asserts nothing.
Run: ``make bench`` or ``taskset -c 0 .venv/bin/python bench/bench_scan_matcher.py``.
"""
import math
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', 'src'))

from assembly_line_nav.common.line_world import World
from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.localization import map_io
from assembly_line_nav.localization.occupancy_grid import MultiResolutionGrid
from assembly_line_nav.localization.scan_geometry import RayCaster2D, project_scan, simulate_scan
from assembly_line_nav.localization.scan_matching import MODE_LOCALIZATION, ScanLocalizer
from assembly_line_nav.localization.velocity_filter import VelocityFilter

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..')
BEAMS = (-math.radians(135), math.radians(0.5), 541)
PAIRS = int(os.environ.get("PAIRS", 400))


def stats(name, samples):
    s = 1e3 * np.asarray(samples)
    print(f'{name:<34} median {np.median(s):7.2f} ms   p95 {np.percentile(s, 95):7.2f} ms   '
          f'max {s.max():7.2f} ms   (n={len(s)})')


def main():
    world = World.load(os.path.join(ROOT, 'config', 'worlds', 'assembly_hall.yaml'))
    geo = load_urdf(default_urdf_path())
    lasers = [geo.frame(n).transform for n in ('base_laser_front_link', 'base_laser_rear_link')]
    footprint = geo.footprint_polygon(0.05)
    caster = RayCaster2D.from_boxes(map_io.world_boxes(world))
    rng = np.random.default_rng(0)
    grid = MultiResolutionGrid((-16.0, -9.0), (32.0, 18.0), 0.025, levels=3)
    start = time.monotonic()
    map_io.map_with_known_poses(grid, caster, map_io.survey_poses(world, 2.0, 0.8, caster),
                                lasers, BEAMS, 29.0, 0.01, rng, footprint)
    print(f'map: {grid.finest.shape[1]}x{grid.finest.shape[0]} cells of 0.025 m, 3 levels, '
          f'built in {time.monotonic() - start:.1f} s wall')
    loc = ScanLocalizer(grid, VelocityFilter(), MODE_LOCALIZATION, zones=(world.line,))
    # a loop around the hall: an ellipse at 0.4 m/s
    a, b, speed = 10.0, 5.0, 0.4

    def truth(t):
        phi = speed * t / 7.9
        x, y = a * math.cos(phi), b * math.sin(phi)
        return np.array([x, y, math.atan2(b * math.cos(phi), -a * math.sin(phi))])

    loc.set_pose(truth(0.0), 0.0)
    t_proj, t_match, t_update, errors, points = [], [], [], [], []
    for k in range(PAIRS):
        t = 0.04 * k
        ranges = [simulate_scan(caster, truth(t), tf, *BEAMS, 29.0, 0.01, rng) for tf in lasers]
        c0 = time.process_time()
        scans = [project_scan(r, *BEAMS[:2], 0.05, 29.0, tf, t, footprint)
                 for r, tf in zip(ranges, lasers)]
        c1 = time.process_time()
        out = loc.process(scans, t)
        c2 = time.process_time()
        t_proj.append(c1 - c0)
        t_match.append(c2 - c1)
        points.append(out.result.n_points)
        if k % 4 == 0:          # the map update a mapping run would do (not kept in the map)
            pts = np.concatenate([s.points for s in scans])
            c, s = math.cos(out.result.pose[2]), math.sin(out.result.pose[2])
            rot = np.array([[c, s], [-s, c]])
            origins = np.array([sc.origin for sc in scans]) @ rot + out.result.pose[:2]
            index = np.concatenate([np.full(len(sc.points), i) for i, sc in enumerate(scans)])
            saved = [lvl.log_odds.copy() for lvl in grid.levels]
            c3 = time.process_time()
            grid.update(origins, pts @ rot + out.result.pose[:2], index)
            t_update.append(time.process_time() - c3)
            for lvl, lo in zip(grid.levels, saved):
                lvl.log_odds[:] = lo
                lvl.refresh()
        e = out.result.pose - truth(t)
        errors.append(math.hypot(e[0], e[1]))
    print(f'{PAIRS} pairs of scans, {np.mean(points):.0f} points per pair after filtering')
    stats('projection (2 scans)', t_proj)
    stats('matching (pair, incl. filter)', t_match)
    stats('map update (3 levels + refresh)', t_update)
    print(f'pose error: rms {1e3 * math.sqrt(np.mean(np.square(errors))):.2f} mm, '
          f'max {1e3 * max(errors):.2f} mm')
    print('target: matching median <= 5 ms; the map update runs off the critical path')


if __name__ == '__main__':
    main()
