#!/usr/bin/env python3
"""Map a world description with known poses and save it in map_server's format.

    maps/generate_hall_map.py [--world config/worlds/assembly_hall.yaml]
                              [--out maps/assembly_hall.yaml] [--resolution 0.025]

Simulated S300 scans (the URDF's laser mounts, 1 cm range noise) from a grid of poses over the
hall are integrated exactly as the scan matcher's mapping mode would with known poses; the line
carries no cars. The result is what a mapping run of the empty hall gives, without its drift.
"""
import argparse
import math
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, 'src'))

from assembly_line_nav.common.line_world import World  # noqa: E402
from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf  # noqa: E402
from assembly_line_nav.localization import map_io  # noqa: E402
from assembly_line_nav.localization.occupancy_grid import MultiResolutionGrid  # noqa: E402
from assembly_line_nav.localization.scan_geometry import RayCaster2D  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--world', default=os.path.join(ROOT, 'config', 'worlds',
                                                    'assembly_hall.yaml'))
    ap.add_argument('--out', default=os.path.join(ROOT, 'maps', 'assembly_hall.yaml'))
    ap.add_argument('--resolution', type=float, default=0.025)
    ap.add_argument('--spacing', type=float, default=1.0, help='m between survey poses')
    ap.add_argument('--seed', type=int, default=0)
    args = ap.parse_args()
    world = World.load(args.world)
    geo = load_urdf(default_urdf_path())
    lasers = [geo.frame(n).transform for n in ('base_laser_front_link', 'base_laser_rear_link')]
    caster = RayCaster2D.from_boxes(map_io.world_boxes(world))
    walls = np.array([b.center for b in world.walls])
    lo, hi = walls.min(axis=0) - 1.0, walls.max(axis=0) + 1.0
    grid = MultiResolutionGrid(lo, hi - lo, args.resolution, levels=1, analysis_sigma_cells=0)
    poses = map_io.survey_poses(world, args.spacing, 0.8, caster)
    start = time.monotonic()
    map_io.map_with_known_poses(grid, caster, poses, lasers,
                                (-math.radians(135), math.radians(0.5), 541), 29.0, 0.01,
                                np.random.default_rng(args.seed), geo.footprint_polygon(0.05))
    level = grid.finest
    lo_odds = level.log_odds.astype(float)
    prob = 1.0 / (1.0 + np.exp(-lo_odds))
    path = map_io.save_map(args.out, prob, np.abs(lo_odds) < 1e-3, level.resolution,
                           level.origin)
    print(f'{len(poses)} poses, {level.shape[1]}x{level.shape[0]} cells of '
          f'{level.resolution} m in {time.monotonic() - start:.1f} s -> {args.out}, {path}')


if __name__ == '__main__':
    main()
