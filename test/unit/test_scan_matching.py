"""Scan matcher: scans ray-cast from known poses in a known map, recovered from perturbed
starts; corridor degeneracy; rejection of the line and of known free space; the pipeline.

Stated accuracy (0.025 m cells, 1 cm range noise, starts perturbed by up to 8 cm and 3 deg):
position error <= 1 cm and heading error <= 0.3 deg.
"""
import math
import time
import unittest

import numpy as np

from assembly_line_nav.common.line_world import LineGeometry, World
from assembly_line_nav.common.robot_geometry import default_urdf_path, load_urdf
from assembly_line_nav.localization import map_io, scan_matching
from assembly_line_nav.localization.correlative_search import (
    RecoveryConfig,
    RecoveryConfigError,
    ScoreField,
    correlative_search,
)
from assembly_line_nav.localization.occupancy_grid import MultiResolutionGrid
from assembly_line_nav.localization.scan_geometry import (
    RayCaster2D,
    ScanProjector,
    beam_table,
    points_in_convex_polygon,
    project_scan,
    simulate_scan,
    transform_points,
)
from assembly_line_nav.localization.scan_matching import (
    MODE_LOCALIZATION,
    MODE_MAPPING,
    MatcherConfig,
    MatcherConfigError,
    ScanLocalizer,
    assess_match,
    compensate_motion,
    match_points,
    reject_points,
    se2_compose,
    se2_exp,
    wrap,
)
from assembly_line_nav.localization.velocity_filter import VelocityFilter

BEAMS = (-math.radians(135), math.radians(0.5), 541)
RES = 0.025
ROOM = {
    'line': {'center': [0.0, 0.0], 'length': 12.0, 'width': 1.2, 'yaw_deg': 0.0},
    'walls': [[0, 4, 12, 0.2, 0], [0, -4, 12, 0.2, 0], [-6, 0, 0.2, 8.2, 0],
              [6, 0, 0.2, 8.2, 0]],
    'obstacles': [[-3, 2.5, 0.5, 0.5, 0], [2.5, -2.6, 0.8, 0.4, 30], [4.0, 2.0, 0.3, 1.2, 0],
                  [-4.0, -2.5, 1.0, 0.5, 60]],
}

_GEOMETRY = load_urdf(default_urdf_path())
LASERS = [_GEOMETRY.frame(n).transform for n in ('base_laser_front_link', 'base_laser_rear_link')]
FOOTPRINT = _GEOMETRY.footprint_polygon(0.05)
_ROOM_CACHE = {}


def room_map():
    """The room mapped with known poses (cached: several tests share it)."""
    if 'grid' not in _ROOM_CACHE:
        world = World.from_dict(ROOM)
        caster = RayCaster2D.from_boxes(map_io.world_boxes(world))
        grid = MultiResolutionGrid((-7.0, -5.0), (14.0, 10.0), RES, levels=3)
        poses = [(x, y, 0.7 * i) for i, (x, y) in enumerate(
            [(-4.5, 1.0), (-1.5, 2.5), (1.5, 2.5), (4.5, 0.5), (3.5, -1.5), (0.0, -2.5),
             (-3.0, -1.0), (0.0, 1.2), (-1.0, -1.2), (1.0, -1.2)])]
        map_io.map_with_known_poses(grid, caster, poses, LASERS, BEAMS, noise_std=0.01,
                                    rng=np.random.default_rng(0), footprint=FOOTPRINT)
        _ROOM_CACHE.update(grid=grid, world=world, caster=caster)
    return _ROOM_CACHE['grid'], _ROOM_CACHE['world'], _ROOM_CACHE['caster']


def scan_points(caster, pose, rng, noise=0.01, range_max=29.5):
    pts = []
    for t in LASERS:
        r = simulate_scan(caster, pose, t, *BEAMS, range_max, noise, rng)
        pts.append(project_scan(r, *BEAMS[:2], 0.05, range_max, t, footprint=FOOTPRINT).points)
    return np.concatenate(pts)


def pose_error(a, b):
    return math.hypot(a[0] - b[0], a[1] - b[1]), abs(wrap(a[2] - b[2]))


class TestMatchQuality(unittest.TestCase):
    """Issue 10 item 7 groundwork: a match locked on a wrong pose has a sharp Hessian (a
    confident covariance) but few matched points; the matcher says so itself."""

    def test_wrong_lock_is_poor_and_uncertain_good_match_is_not(self):
        grid, _, caster = room_map()
        rng = np.random.default_rng(3)
        truth = np.array([-2.0, 0.8, 0.3])
        pts = scan_points(caster, truth, rng)
        good = match_points(grid, pts, truth + [0.02, 0.0, 0.01])
        self.assertTrue(good.ok)
        self.assertFalse(good.poor)
        self.assertGreater(good.inlier_ratio, 0.9)
        self.assertLess(math.sqrt(good.covariance[0, 0]), 0.01)
        bad = match_points(grid, pts, truth + [0.5, 0.0, math.radians(15)])
        self.assertGreater(pose_error(bad.pose, truth)[0], 0.2)     # locked off
        self.assertTrue(bad.ok)
        self.assertTrue(bad.poor, bad.inlier_ratio)
        self.assertLess(bad.inlier_ratio, 0.2)
        self.assertGreaterEqual(math.sqrt(bad.covariance[0, 0]), 0.5)
        self.assertGreaterEqual(math.sqrt(bad.covariance[2, 2]), 0.26)
        self.assertIn('poor match', bad.message)

    def test_threshold_zero_never_judges_poor(self):
        grid, _, caster = room_map()
        truth = np.array([1.0, 1.5, -2.0])
        pts = scan_points(caster, truth, np.random.default_rng(4))
        bad = match_points(grid, pts, truth + [0.5, 0.0, math.radians(15)],
                           MatcherConfig(poor_inlier_ratio=0.0))
        self.assertFalse(bad.poor)
        self.assertEqual(assess_match(bad, MatcherConfig(poor_inlier_ratio=0.0)).poor, False)

    def test_bad_thresholds_refused(self):
        for bad in (dict(poor_inlier_ratio=1.0), dict(poor_inlier_ratio=-0.1),
                    dict(poor_match_std_m=0.0)):
            with self.assertRaises(MatcherConfigError):
                MatcherConfig(**bad)


class TestRecovery(unittest.TestCase):
    def test_recovers_known_poses_from_perturbed_starts(self):
        grid, _, caster = room_map()
        rng = np.random.default_rng(7)
        worst_p, worst_h = 0.0, 0.0
        truths = [(-2.0, 0.8, 0.3), (1.0, 1.5, -2.0), (3.0, -1.0, 2.8), (-4.2, -1.3, 1.2),
                  (0.5, -2.0, -0.6)]
        for truth in truths:
            pts = scan_points(caster, truth, rng)
            for _ in range(4):
                d = rng.uniform(-1, 1, 3) * np.array([0.08, 0.08, math.radians(3)])
                result = match_points(grid, pts, np.array(truth) + d)
                self.assertTrue(result.ok, result.message)
                self.assertFalse(result.degenerate)
                ep, eh = pose_error(result.pose, truth)
                worst_p, worst_h = max(worst_p, ep), max(worst_h, eh)
        self.assertLess(worst_p, 0.01)
        self.assertLess(math.degrees(worst_h), 0.3)

    def test_covariance_is_si_and_shrinks_with_more_points(self):
        grid, _, caster = room_map()
        rng = np.random.default_rng(3)
        truth = (-1.0, 1.0, 0.4)
        pts = scan_points(caster, truth, rng, noise=0.02)
        cfg = MatcherConfig(position_std_floor_m=1e-6, heading_std_floor_rad=1e-6)
        full = match_points(grid, pts, truth, cfg)
        few = match_points(grid, pts[::8], truth, cfg)
        for r in (full, few):
            np.testing.assert_allclose(r.covariance, r.covariance.T)
            self.assertTrue(np.all(np.linalg.eigvalsh(r.covariance) > 0))
            # a metre-scale std would mean cell units or a raw Hessian
            self.assertLess(math.sqrt(r.covariance[0, 0]), 0.05)
        self.assertGreater(few.covariance[0, 0], 2.0 * full.covariance[0, 0])
        self.assertGreater(few.covariance[2, 2], 2.0 * full.covariance[2, 2])
        # the published covariance is not the Hessian (hector's bug, #35)
        self.assertFalse(np.allclose(full.covariance, full.hessian))


CORRIDOR_RANGE_M = 8.0


def corridor_map():
    """A 40 m corridor 2 m wide, scanned to 8 m (cached): nothing fixes x."""
    if 'corridor' not in _ROOM_CACHE:
        walls = [[0.0, 1.0, 40.0, 0.2, 0.0], [0.0, -1.0, 40.0, 0.2, 0.0]]
        caster = RayCaster2D.from_boxes(
            [(np.array(w[:2]), np.array(w[2:4]), 0.0) for w in walls])
        grid = MultiResolutionGrid((-22.0, -3.0), (44.0, 6.0), 0.05, levels=3)
        poses = [(x, 0.0, 0.0) for x in np.arange(-12.0, 12.1, 2.0)]
        map_io.map_with_known_poses(grid, caster, poses, LASERS, BEAMS, CORRIDOR_RANGE_M, 0.01,
                                    np.random.default_rng(0), FOOTPRINT)
        _ROOM_CACHE['corridor'] = grid, caster
    return _ROOM_CACHE['corridor']


class TestDegeneracy(unittest.TestCase):
    def test_corridor_gives_large_variance_along_it(self):
        grid, caster = corridor_map()
        range_max = CORRIDOR_RANGE_M
        rng = np.random.default_rng(0)
        truth = np.array([1.3, 0.1, 0.05])
        pts = scan_points(caster, truth, rng, range_max=range_max)
        prior = truth + np.array([0.3, -0.05, 0.02])
        result = match_points(grid, pts, prior)
        self.assertTrue(result.ok)
        self.assertTrue(result.degenerate)
        weak = result.weak_directions
        self.assertEqual(len(weak), 1)
        self.assertGreater(abs(weak[0][0]), 0.95)       # along the corridor (map x)
        cov = result.covariance
        self.assertGreater(cov[0, 0], 100 * cov[1, 1])
        # the constrained directions are fixed, the weak one keeps the prior
        self.assertLess(abs(result.pose[1] - truth[1]), 0.01)
        self.assertLess(abs(result.pose[2] - truth[2]), math.radians(0.3))
        self.assertLess(abs(result.pose[0] - prior[0]), 0.02)

    def test_along_the_corridor_the_result_keeps_the_odometry(self):
        grid, caster = corridor_map()
        rng = np.random.default_rng(3)
        truth = np.array([-2.0, -0.1, -0.04])
        pts = scan_points(caster, truth, rng, range_max=CORRIDOR_RANGE_M)
        prior = truth + np.array([-0.25, 0.04, 0.02])
        odom = truth + np.array([0.004, 0.03, -0.01])
        result = match_points(grid, pts, prior, weak_prior=odom)
        self.assertTrue(result.degenerate)
        self.assertLess(abs(result.pose[0] - odom[0]), 0.01)        # x from the odometry
        self.assertLess(abs(result.pose[1] - truth[1]), 0.01)       # y and yaw from the scans
        self.assertLess(abs(result.pose[2] - truth[2]), math.radians(0.3))

    def test_carried_along_a_corridor_the_odometry_keeps_the_pose(self):
        """A robot carried along the corridor at 0.2 m/s from a standing start: the filter
        cannot learn the speed from poses that carry no information along it; with the
        odometry's prior it stays within 1 cm, without it falls behind (checks the check)."""
        grid, caster = corridor_map()
        errors = {}
        for with_odom in (True, False):
            rng = np.random.default_rng(4)
            loc = ScanLocalizer(grid, VelocityFilter(), MODE_LOCALIZATION)
            truth = np.array([-4.0, 0.05, 0.02])
            loc.set_pose(truth, 0.0)
            worst = 0.0
            for k in range(1, 76):                 # 3 s
                t = 0.04 * k
                truth = truth + np.array([0.2 * 0.04, 0.0, 0.0])
                odom = truth + rng.normal(0.0, 0.001, 3) if with_odom else None
                scans = [project_scan(simulate_scan(caster, truth, tf, *BEAMS,
                                                    CORRIDOR_RANGE_M, 0.01, rng),
                                      *BEAMS[:2], 0.05, CORRIDOR_RANGE_M, tf, stamp=t,
                                      footprint=FOOTPRINT) for tf in LASERS]
                out = loc.process(scans, t, odom_prior=odom)
                self.assertTrue(out.result.degenerate)
                worst = max(worst, pose_error(out.result.pose, truth)[0])
            errors[with_odom] = worst
        self.assertLess(errors[True], 0.01)
        self.assertGreater(errors[False], 0.3)

    def test_room_is_not_degenerate(self):
        grid, _, caster = room_map()
        result = match_points(grid, scan_points(caster, (0.0, 1.5, 0.0),
                                                np.random.default_rng(1)), (0.0, 1.5, 0.0))
        self.assertFalse(result.degenerate)
        self.assertEqual(len(result.weak_directions), 0)


class TestRejection(unittest.TestCase):
    def test_points_over_the_line_are_rejected_and_never_mapped(self):
        grid, world, _ = room_map()
        car = (np.array([0.5, 0.0]), np.array([2.5, 1.0]), 0.0)   # rides on the line
        boxes = map_io.world_boxes(world) + [car]
        caster = RayCaster2D.from_boxes(boxes)
        truth = (0.5, 2.0, -1.2)
        pts = scan_points(caster, truth, np.random.default_rng(2))
        result = match_points(grid, pts, np.array(truth) + [0.04, -0.03, 0.02],
                              zones=(world.line,))
        self.assertGreater(result.n_rejected_line, 20)
        map_pts = pts[result.map_mask]
        c, s = math.cos(result.pose[2]), math.sin(result.pose[2])
        world_pts = map_pts @ np.array([[c, s], [-s, c]]) + result.pose[:2]
        self.assertFalse(world.line.contains(world_pts, margin=0.2).any())
        ep, eh = pose_error(result.pose, truth)
        self.assertLess(ep, 0.01)
        self.assertLess(math.degrees(eh), 0.3)

    def test_points_in_known_free_space_are_rejected(self):
        grid, world, _ = room_map()
        intruder = (np.array([-1.0, 2.2]), np.array([0.6, 0.6]), 0.0)   # not in the map
        caster = RayCaster2D.from_boxes(map_io.world_boxes(world) + [intruder])
        truth = (-1.0, 0.9, 1.57)
        pts = scan_points(caster, truth, np.random.default_rng(4))
        result = match_points(grid, pts, truth, zones=(world.line,))
        self.assertGreater(result.n_rejected_free, 10)
        self.assertLess(pose_error(result.pose, truth)[0], 0.01)
        kept_map = pts[result.map_mask]
        c, s = math.cos(result.pose[2]), math.sin(result.pose[2])
        kept_map = kept_map @ np.array([[c, s], [-s, c]]) + result.pose[:2]
        near = np.all(np.abs(kept_map - intruder[0]) < 0.35, axis=1)
        self.assertFalse(near.any())


class TestSelfFilter(unittest.TestCase):
    def test_per_beam_intervals_drop_exactly_the_points_inside_the_footprint(self):
        """The cached per-beam self intervals against the polygon test of every point, for
        both mounts (upside down), several margins, NaN and Inf readings."""
        rng = np.random.default_rng(5)
        table = beam_table(*BEAMS)
        for laser in LASERS:
            for margin in (0.0, 0.05, 0.3):
                footprint = _GEOMETRY.footprint_polygon(margin)
                for _ in range(50):
                    ranges = rng.uniform(0.0, 2.0, BEAMS[2])
                    ranges[rng.random(BEAMS[2]) < 0.05] = np.nan
                    ranges[rng.random(BEAMS[2]) < 0.02] = np.inf
                    scan = project_scan(ranges, *BEAMS[:2], 0.05, 29.0, laser, 0.0, footprint)
                    ok = np.flatnonzero((ranges >= 0.05) & (ranges <= 29.0))
                    pts = (table[ok] * ranges[ok, None]) @ laser[:2, :2].T + laser[:2, 3]
                    inside = points_in_convex_polygon(pts, footprint)
                    self.assertGreater(inside.sum(), 0)
                    np.testing.assert_array_equal(scan.beam_index, ok[~inside])
                    self.assertEqual(scan.rejected_self, int(inside.sum()))
                    self.assertEqual(scan.rejected_invalid, BEAMS[2] - len(ok))

    def test_projector_gives_the_points_of_project_scan(self):
        """ScanProjector (what the node projects with: a mount's beams and self intervals
        kept) against project_scan: float32 ranges as rospy's numpy_msg gives them, NaN and
        Inf, a change of beam layout, no footprint."""
        rng = np.random.default_rng(6)
        layouts = (BEAMS, (-math.radians(120), math.radians(1.0), 241))
        for laser in LASERS:
            for footprint in (FOOTPRINT, None):
                projector = ScanProjector(laser, footprint)
                for k in range(12):
                    beams = layouts[k % 2]
                    ranges = rng.uniform(0.0, 6.0, beams[2]).astype(np.float32)
                    ranges[rng.random(beams[2]) < 0.05] = np.nan
                    ranges[rng.random(beams[2]) < 0.02] = np.inf
                    want = project_scan(ranges, *beams[:2], 0.05, 5.5, laser, 1.5, footprint)
                    got = projector.project(ranges, *beams[:2], 0.05, 5.5, 1.5)
                    np.testing.assert_array_equal(got.beam_index, want.beam_index)
                    np.testing.assert_allclose(got.points, want.points, rtol=0, atol=1e-12)
                    np.testing.assert_array_equal(got.origin, want.origin)
                    self.assertEqual((got.stamp, got.rejected_invalid, got.rejected_self),
                                     (want.stamp, want.rejected_invalid, want.rejected_self))


class TestFastPaths(unittest.TestCase):
    def test_a_singular_hessian_on_the_well_posed_path_is_analysed(self):
        """A Gauss-Newton step told the level is well posed, on an H that has become singular
        (the points gone off the map under a lost pose), takes the analysed step instead of
        raising numpy's LinAlgError out of the scan callback."""
        h = np.array([[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]])
        step, strong = scan_matching._constrained_step(h, np.ones(3), MatcherConfig(), 1.0,
                                                       np.zeros((3, 0)), well_posed=True)
        self.assertFalse(strong)
        self.assertTrue(np.all(np.isfinite(step)))
        self.assertAlmostEqual(step[0], step[1])
        self.assertEqual(step[2], 0.0)

    def test_line_test_and_rejection_on_rows_agree_with_the_zone(self):
        """The matcher's line test on (2, N) rows (for a LineGeometry) and its rejection at a
        pose against LineGeometry.contains and reject_points on transformed points."""
        grid, world, _ = room_map()
        rng = np.random.default_rng(7)
        cfg = MatcherConfig()
        for yaw in (0.0, 0.4, -2.0):
            line = LineGeometry(center=np.array([0.3, -0.2]), length=6.0, width=1.2, yaw=yaw)
            pts = rng.uniform(-5.0, 5.0, (600, 2))
            np.testing.assert_array_equal(
                scan_matching._zone_contains_rows(line, np.ascontiguousarray(pts.T), 0.25),
                line.contains(pts, margin=0.25))
            pose = np.array([0.4, -0.3, yaw])
            want = reject_points(transform_points(pose, pts), grid, cfg, (line, world.line))
            got = scan_matching._reject_rows(np.ascontiguousarray(pts.T), pose, grid, cfg,
                                             (line, world.line))
            for a, b in zip(got, want):
                np.testing.assert_array_equal(a, b)

    def test_surely_strong_only_where_the_analysis_finds_every_direction_strong(self):
        """surely_strong (no eigen-decomposition) is never true where analyse_information
        finds a weak direction, and is true for well-conditioned Hessians (the usual match)."""
        rng = np.random.default_rng(11)
        ratio, sure = MatcherConfig().degeneracy_ratio, 0
        for k in range(3000):
            q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            # eigenvalue spreads around the ratio's threshold, some not positive at all
            lam = np.exp(rng.uniform(-6.0, 0.5, 3)) * 10.0 ** rng.uniform(-3, 6)
            if k % 10 == 0:
                lam[0] = -lam[0] if k % 20 else 0.0
            h = (q * lam) @ q.T
            h[0, 1] += 1e-12 * h[0, 0]           # not exactly symmetric, as a sum is not
            length = rng.uniform(0.5, 8.0)
            if scan_matching.surely_strong(h, length, ratio):
                sure += 1
                lam_a, _, strong = scan_matching.analyse_information(h, length, ratio)
                self.assertTrue(strong.all() and lam_a[-1] > 0, (h, length))
        self.assertGreater(sure, 100)
        well = np.diag([4.0e4, 2.5e4, 1.0e5])
        self.assertTrue(scan_matching.surely_strong(well, 2.0, ratio))
        self.assertFalse(scan_matching.surely_strong(np.diag([1.0, 1.0, 1e-9]), 1.0, ratio))
        self.assertFalse(scan_matching.surely_strong(np.full((3, 3), np.nan), 1.0, ratio))

    def test_motion_compensation_on_rows_and_without_motion(self):
        pts = np.random.default_rng(8).uniform(-3.0, 3.0, (50, 2))
        twist = (0.4, -0.1, 0.3)
        got, origin = compensate_motion(pts, (0.2, 0.1), 10.03, 10.0, twist)
        rel = se2_exp(twist, 0.03)
        np.testing.assert_allclose(got, transform_points(rel, pts), rtol=0, atol=1e-14)
        np.testing.assert_allclose(origin, se2_compose(rel, (0.2, 0.1, 0.0))[:2], atol=1e-14)
        same, origin = compensate_motion(pts, (0.2, 0.1), 10.0, 10.0, twist)
        np.testing.assert_array_equal(same, pts)
        np.testing.assert_array_equal(origin, (0.2, 0.1))


class TestPipeline(unittest.TestCase):
    def test_motion_compensation_of_a_late_scan(self):
        twist = (0.5, 0.1, 0.4)
        rel = se2_exp(twist, 0.04)
        pts = np.array([[1.0, 0.0], [0.0, 2.0]])
        moved, origin = compensate_motion(pts, np.zeros(2), 0.04, 0.0, twist)
        c, s = math.cos(rel[2]), math.sin(rel[2])
        np.testing.assert_allclose(moved, pts @ np.array([[c, s], [-s, c]]) + rel[:2])
        np.testing.assert_allclose(origin, rel[:2])

    def _drive(self, mode, grid, steps=40, speed=(0.4, 0.0, 0.15)):
        _, world, caster = room_map()
        rng = np.random.default_rng(11)
        loc = ScanLocalizer(grid, VelocityFilter(), mode=mode, zones=(world.line,))
        pose = np.array([-3.0, 1.6, 0.0])
        loc.set_pose(pose, 0.0)
        errors, vel_errors = [], []
        for k in range(steps + 1):
            t = 0.04 * k
            if k:
                pose = pose + np.array([math.cos(pose[2]) * speed[0],
                                        math.sin(pose[2]) * speed[0], speed[2]]) * 0.04
            scans = []
            for j, tf in enumerate(LASERS):
                dt = -0.02 * j                 # the rear scan is 20 ms older
                p = pose + np.array([math.cos(pose[2]) * speed[0],
                                     math.sin(pose[2]) * speed[0], speed[2]]) * dt
                r = simulate_scan(caster, p, tf, *BEAMS, 29.5, 0.01, rng)
                scans.append(project_scan(r, *BEAMS[:2], 0.05, 29.5, tf, stamp=t + dt,
                                          footprint=FOOTPRINT))
            out = loc.process(scans, t)
            if out.map_job is not None:
                grid.update(out.map_job.origins, out.map_job.endpoints,
                            out.map_job.origin_index)
            errors.append(pose_error(out.result.pose, pose))
            if k > 20:
                vel_errors.append(np.hypot(out.velocity[0] - speed[0], out.velocity[1]))
        return np.array(errors), np.array(vel_errors)

    def test_localization_tracks_pose_and_velocity(self):
        grid, _, _ = room_map()
        version = grid.finest.snapshot.version
        errors, vel = self._drive(MODE_LOCALIZATION, grid)
        self.assertLess(errors[:, 0].max(), 0.01)
        self.assertLess(math.degrees(errors[:, 1].max()), 0.3)
        self.assertLess(float(np.sqrt(np.mean(vel ** 2))), 0.015)
        self.assertEqual(grid.finest.snapshot.version, version)   # never written

    def test_mapping_from_an_empty_map(self):
        grid = MultiResolutionGrid((-7.0, -5.0), (14.0, 10.0), RES, levels=3)
        errors, _ = self._drive(MODE_MAPPING, grid)
        # SLAM drifts: 0.64 m and 0.36 rad driven on a map built as it goes
        self.assertLess(errors[:, 0].max(), 0.03)
        self.assertLess(math.degrees(errors[:, 1].max()), 0.5)

    def test_bad_config_is_refused(self):
        with self.assertRaises(MatcherConfigError):
            MatcherConfig.from_dict({'robust_los': 'cauchy'})
        with self.assertRaises(MatcherConfigError):
            MatcherConfig(robust_loss='l1')
        with self.assertRaises(MatcherConfigError):
            ScanLocalizer(room_map()[0], VelocityFilter(), mode='slam')

    def test_line_zone_is_a_line_geometry(self):
        line = LineGeometry(np.zeros(2), 4.0, 1.0, 0.0)
        self.assertTrue(line.contains(np.array([[0.0, 0.6]]), margin=0.25)[0])


#: Start-up errors of issue 10 item 7: 0.5 m and 15 deg, in several directions.
WRONG_STARTS = [(0.5, 0.0, 15.0), (-0.5, 0.0, -15.0), (0.0, 0.5, -15.0), (0.0, -0.5, 15.0),
                (0.35, 0.35, 15.0), (-0.35, -0.35, -15.0)]


def static_scans(caster, pose, stamp, rng):
    """Both scanners' ProjectedScans of a robot standing at ``pose``."""
    scans = []
    for tf in LASERS:
        r = simulate_scan(caster, pose, tf, *BEAMS, 29.5, 0.01, rng)
        scans.append(project_scan(r, *BEAMS[:2], 0.05, 29.5, tf, stamp=stamp,
                                  footprint=FOOTPRINT))
    return scans


class TestLostLocalization(unittest.TestCase):
    """Issue 10 item 7: a matcher started (or re-seeded) away from the robot finds it."""

    def localizer(self, **recovery):
        grid, world, _ = room_map()
        return ScanLocalizer(grid, VelocityFilter(), MODE_LOCALIZATION, zones=(world.line,),
                             recovery=RecoveryConfig(**recovery))

    def run_scans(self, loc, truth, t0, n, rng):
        caster = room_map()[2]
        return [loc.process(static_scans(caster, truth, t0 + 0.04 * k, rng), t0 + 0.04 * k)
                for k in range(n)]

    def test_wrong_start_converges_to_2_cm_on_the_first_match(self):
        rng = np.random.default_rng(21)
        for truth in ((-2.0, 0.8, 0.3), (3.0, -1.0, 2.8)):
            for dx, dy, dyaw in WRONG_STARTS:
                with self.subTest(truth=truth, error=(dx, dy, dyaw)):
                    loc = self.localizer()
                    loc.set_pose(np.array(truth) + [dx, dy, math.radians(dyaw)], 0.0)
                    outs = self.run_scans(loc, truth, 0.0, 3, rng)
                    for out in outs:
                        ep, eh = pose_error(out.result.pose, truth)
                        self.assertLess(ep, 0.02)
                        self.assertLess(math.degrees(eh), 0.5)
                        self.assertFalse(out.result.poor)
                    self.assertTrue(outs[0].result.recovered)
                    self.assertLess(math.sqrt(outs[-1].result.covariance[0, 0]), 0.02)

    def test_without_recovery_the_wrong_start_stays_lost(self):
        """What the matcher did before (issue 10 item 7: 28.8 cm RMS in localization_carried)."""
        loc = self.localizer(enabled=False)
        truth = (-2.0, 0.8, 0.3)
        loc.set_pose(np.array(truth) + [0.5, 0.0, math.radians(15)], 0.0)
        out = self.run_scans(loc, truth, 0.0, 3, np.random.default_rng(2))[-1]
        self.assertGreater(pose_error(out.result.pose, truth)[0], 0.2)
        self.assertEqual(loc.searches, 0)

    def test_a_good_match_never_searches(self):
        loc = self.localizer()
        truth = (1.0, 1.5, -2.0)
        loc.set_pose(truth, 0.0)
        outs = self.run_scans(loc, truth, 0.0, 30, np.random.default_rng(5))
        self.assertEqual(loc.searches, 1)          # the start-up search only
        self.assertEqual(loc.recoveries, 0)        # which kept the match
        self.assertTrue(all(not o.result.poor and not o.result.recovered for o in outs))
        self.assertLess(max(pose_error(o.result.pose, truth)[0] for o in outs), 0.01)

    def test_a_poor_match_while_tracking_searches_and_recovers(self):
        loc = self.localizer()
        truth = np.array([1.0, 1.5, -2.0])
        loc.set_pose(truth, 0.0)
        rng = np.random.default_rng(6)
        self.run_scans(loc, truth, 0.0, 10, rng)
        kidnapped = truth + [0.4, -0.3, math.radians(12)]    # the robot moved unseen
        outs = self.run_scans(loc, kidnapped, 0.4, 10, rng)
        self.assertEqual(loc.searches, 2)
        self.assertEqual(loc.recoveries, 1)
        self.assertTrue(outs[0].result.recovered, outs[0].result.message)
        for out in outs:
            self.assertLess(pose_error(out.result.pose, kidnapped)[0], 0.02)
        self.assertIn('recovered by a search', outs[0].result.message)

    def test_nothing_found_keeps_flagging_and_retries_after_the_interval(self):
        loc = self.localizer(min_interval_s=0.2)
        truth = np.array([-2.0, 0.8, 0.3])
        loc.set_pose(truth + [1.5, -1.2, 1.0], 0.0)          # far outside the window
        outs = self.run_scans(loc, truth, 0.0, 8, np.random.default_rng(8))
        for out in outs:
            self.assertTrue(out.result.poor or not out.result.ok)
            self.assertFalse(out.result.recovered)
        self.assertIn('no pose within 0.60 m / 0.30 rad', outs[0].result.message)
        # searches at 0 (start-up), 0.2 and later: not on every scan
        self.assertEqual(loc.searches, 2)

    def test_initialpose_within_1_m_reconverges(self):
        rng = np.random.default_rng(9)
        truth = np.array([1.0, 1.5, -2.0])
        for error in ((0.7, 0.7, 10.0), (-0.95, 0.2, -15.0), (0.1, -0.9, 5.0)):
            with self.subTest(error=error):
                loc = self.localizer()
                loc.set_pose(truth, 0.0)
                self.run_scans(loc, truth, 0.0, 5, rng)
                loc.set_pose(truth + [error[0], error[1], math.radians(error[2])], 0.2,
                             initialpose=True)
                outs = self.run_scans(loc, truth, 0.2, 3, rng)
                self.assertTrue(outs[0].result.recovered)
                for out in outs:
                    self.assertLess(pose_error(out.result.pose, truth)[0], 0.02)

    def test_search_cost(self):
        """The search runs only when needed, and then costs a few tens of ms."""
        grid, world, caster = room_map()
        truth = np.array([0.5, -2.0, -0.6])
        pts = scan_points(caster, truth, np.random.default_rng(12))
        cache = ScoreField()
        times = []
        for dx, dy, dyaw in WRONG_STARTS:
            start = time.process_time()
            out = correlative_search(grid, pts, truth + [dx, dy, math.radians(dyaw)],
                                     (0.6, 0.3), RecoveryConfig(),
                                     lambda p: match_points(grid, pts, p), cache=cache)
            times.append(time.process_time() - start)
            self.assertLess(pose_error(out.best.pose, truth)[0], 0.02)
        self.assertLess(float(np.median(times)), 0.1)     # ~25 ms on a loaded 2-core machine

    def test_bad_recovery_config_is_refused(self):
        for bad in (dict(window_m=0.0), dict(window_rad=4.0), dict(max_points=5),
                    dict(candidates=0), dict(sure_inlier_ratio=0.0),
                    dict(min_interval_s=-1.0), dict(yaw_step_rad=float('nan'))):
            with self.subTest(bad=bad), self.assertRaises(RecoveryConfigError):
                RecoveryConfig(**bad)


if __name__ == '__main__':
    unittest.main()
