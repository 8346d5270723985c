"""Occupancy maps in map_server's format (a PGM image plus a YAML description), and a
generator that maps a world description with known poses.

Saved maps use map_server's ``scale`` mode so that the probabilities survive a save/load
round trip: pixel value ``v`` encodes ``p = (255 - v) / 255``; unknown cells are written as 205
(p = 0.196..0.65 band, map_saver's grey) and come back as unknown. ``trinary`` maps written by
map_saver load too (occupied -> p_occupied_load, free -> p_free_load, else unknown).
"""
import math
import os
from dataclasses import dataclass

import numpy as np
import yaml

UNKNOWN_PIXEL = 205


class MapFormatError(ValueError):
    """The map files are missing or malformed; the message names the file and the problem."""


@dataclass
class LoadedMap:
    """A map as probabilities on cells (rows grow with y), with its unknown mask."""

    prob: np.ndarray          # (rows, cols) float, occupancy probability
    unknown: np.ndarray       # (rows, cols) bool
    resolution: float         # m per cell
    origin: np.ndarray        # (3,) x, y, yaw of the lower-left cell corner in map


def write_pgm(path, image):
    image = np.asarray(image, dtype=np.uint8)
    rows, cols = image.shape
    with open(path, 'wb') as f:
        f.write(f'P5\n# assembly_line_nav map\n{cols} {rows}\n255\n'.encode('ascii'))
        f.write(image.tobytes())


def read_pgm(path):
    with open(path, 'rb') as f:
        data = f.read()
    tokens, pos = [], 0
    while len(tokens) < 4:
        while pos < len(data) and data[pos:pos + 1].isspace():
            pos += 1
        if data[pos:pos + 1] == b'#':
            while pos < len(data) and data[pos:pos + 1] not in (b'\n', b'\r'):
                pos += 1
            continue
        start = pos
        while pos < len(data) and not data[pos:pos + 1].isspace():
            pos += 1
        if start == pos:
            raise MapFormatError(f'{path}: truncated PGM header')
        tokens.append(data[start:pos])
    if tokens[0] != b'P5':
        raise MapFormatError(f'{path}: only binary PGM (P5) is supported, got {tokens[0]!r}')
    try:
        cols, rows, maxval = (int(t) for t in tokens[1:])
    except ValueError:
        raise MapFormatError(f'{path}: bad PGM header {tokens}') from None
    if maxval != 255:
        raise MapFormatError(f'{path}: only 8-bit PGM is supported (maxval {maxval})')
    body = data[pos + 1:pos + 1 + rows * cols]
    if len(body) != rows * cols:
        raise MapFormatError(f'{path}: expected {rows * cols} pixels, found {len(body)}')
    return np.frombuffer(body, dtype=np.uint8).reshape(rows, cols)


def save_map(yaml_path, prob, unknown, resolution, origin_xy):
    """Write ``<name>.yaml`` and ``<name>.pgm``. ``prob`` rows grow with y (the image is
    flipped so that its top row is the largest y, as map_server expects)."""
    prob = np.clip(np.asarray(prob, dtype=float), 0.0, 1.0)
    pixels = np.rint(255.0 * (1.0 - prob)).astype(np.uint8)
    pixels[pixels == UNKNOWN_PIXEL] = UNKNOWN_PIXEL - 1     # keep the unknown code unique
    pixels[np.asarray(unknown, dtype=bool)] = UNKNOWN_PIXEL
    base = os.path.splitext(yaml_path)[0]
    pgm_path = base + '.pgm'
    write_pgm(pgm_path, pixels[::-1])
    meta = {'image': os.path.basename(pgm_path), 'resolution': float(resolution),
            'origin': [float(origin_xy[0]), float(origin_xy[1]), 0.0], 'negate': 0,
            'occupied_thresh': 0.65, 'free_thresh': 0.196, 'mode': 'scale'}
    with open(yaml_path, 'w', encoding='utf-8') as f:
        yaml.safe_dump(meta, f, default_flow_style=None, sort_keys=False)
    return pgm_path


def load_map(yaml_path, p_occupied_load=0.95, p_free_load=0.05):
    """Read a map_server map. Returns a :class:`LoadedMap`."""
    try:
        with open(yaml_path, encoding='utf-8') as f:
            meta = yaml.safe_load(f)
    except OSError as exc:
        raise MapFormatError(f'cannot read map description {yaml_path}: {exc}') from None
    except yaml.YAMLError as exc:
        raise MapFormatError(f'{yaml_path} is not valid YAML: {exc}') from None
    try:
        image = meta['image']
        resolution = float(meta['resolution'])
        origin = np.array([float(v) for v in meta['origin']], dtype=float).reshape(3)
        negate = int(meta.get('negate', 0))
        occ_t = float(meta.get('occupied_thresh', 0.65))
        free_t = float(meta.get('free_thresh', 0.196))
        mode = str(meta.get('mode', 'trinary'))
    except (KeyError, TypeError, ValueError) as exc:
        raise MapFormatError(f'{yaml_path}: needs image, resolution, origin [x, y, yaw] '
                             f'({exc!r})') from None
    if not resolution > 0:
        raise MapFormatError(f'{yaml_path}: resolution must be > 0')
    if abs(origin[2]) > 1e-9:
        raise MapFormatError(f'{yaml_path}: rotated map origins are not supported')
    if mode not in ('trinary', 'scale'):
        raise MapFormatError(f'{yaml_path}: mode {mode!r} not supported (trinary or scale)')
    pgm = image if os.path.isabs(image) else os.path.join(os.path.dirname(yaml_path), image)
    try:
        pixels = read_pgm(pgm).astype(float)
    except OSError as exc:
        raise MapFormatError(f'cannot read map image {pgm}: {exc}') from None
    pixels = pixels[::-1]
    p = pixels / 255.0 if negate else (255.0 - pixels) / 255.0
    if mode == 'scale':
        unknown = (pixels == UNKNOWN_PIXEL) if not negate else np.zeros(p.shape, dtype=bool)
        prob = p
    else:
        occupied, free = p > occ_t, p < free_t
        unknown = ~(occupied | free)
        prob = np.where(occupied, p_occupied_load, np.where(free, p_free_load, 0.5))
    return LoadedMap(prob=prob, unknown=unknown, resolution=resolution, origin=origin)


def world_boxes(world, include_cars=False):
    """(center, size, yaw) of every static box of a :class:`line_world.World`."""
    boxes = [(b.center, b.size, b.yaw) for b in tuple(world.walls) + tuple(world.obstacles)]
    if include_cars:
        line = world.line
        for x_along, length, width, _ in world.cars:
            boxes.append((line.center + x_along * line.direction, np.array([length, width]),
                          line.yaw))
    return boxes


def survey_poses(world, spacing_m, clearance_m, caster):
    """Poses (x, y, yaw) on a grid over the hall at least ``clearance_m`` from any surface."""
    walls = list(world.walls)
    if not walls:
        raise MapFormatError('the world has no walls to bound the survey')
    xs = [b.center[0] for b in walls]
    ys = [b.center[1] for b in walls]
    gx = np.arange(min(xs) + clearance_m, max(xs) - clearance_m + 1e-9, spacing_m)
    gy = np.arange(min(ys) + clearance_m, max(ys) - clearance_m + 1e-9, spacing_m)
    dirs = np.array([[math.cos(a), math.sin(a)] for a in np.linspace(0, 2 * math.pi, 16,
                                                                       endpoint=False)])
    poses = []
    for i, x in enumerate(gx):
        for y in gy:
            if caster.cast((x, y), dirs, clearance_m).min() < clearance_m:
                continue
            poses.append((x, y, 0.5 * i))
    return np.array(poses)


def map_with_known_poses(grid, caster, poses, laser_transforms, beams, range_max=29.5,
                         noise_std=0.0, rng=None, footprint=None):
    """Integrate simulated scans from known poses into ``grid`` (mapping with known poses).

    ``beams`` is ``(angle_min, angle_increment, count)``; ``laser_transforms`` are 4x4
    T_base_laser. Used to build the shipped hall map and the maps of the tests.
    """
    from assembly_line_nav.localization.scan_geometry import (
        project_scan,
        simulate_scan,
        transform_points,
    )
    angle_min, angle_inc, count = beams
    for pose in poses:
        pts, origins, index = [], [], []
        for k, t in enumerate(laser_transforms):
            ranges = simulate_scan(caster, pose, t, angle_min, angle_inc, count, range_max,
                                   noise_std, rng)
            scan = project_scan(ranges, angle_min, angle_inc, 0.05, range_max, t,
                                footprint=footprint)
            pts.append(transform_points(pose, scan.points))
            origins.append(transform_points(pose, scan.origin[None])[0])
            index.append(np.full(len(scan.points), k))
        for level in grid.levels:
            level.update(np.array(origins), np.concatenate(pts), np.concatenate(index),
                         refresh=False)
    for level in grid.levels:
        level.refresh()
    return grid
