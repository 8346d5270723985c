"""The log-odds grid: bilinear interpolation, its gradient, ray updates, free-space queries."""
import unittest

import numpy as np

from assembly_line_nav.localization.occupancy_grid import (
    GridConfigError,
    GridUpdateModel,
    MultiResolutionGrid,
)


def random_grid(seed=0, smoothing=0.0):
    grid = MultiResolutionGrid((-1.0, -2.0), (4.0, 3.0), 0.1, levels=2,
                               smoothing_sigma_cells=smoothing)
    rng = np.random.default_rng(seed)
    lvl = grid.finest
    lvl.log_odds[:] = rng.uniform(-4, 4, lvl.shape)
    lvl.refresh()
    return grid


class TestInterpolation(unittest.TestCase):
    def test_cell_centres_reproduce_cell_values(self):
        lvl = random_grid().finest
        rows = np.array([3, 7, 12, 20])
        cols = np.array([5, 9, 30, 2])
        centres = lvl.cell_centers(rows, cols)
        m, _, valid = lvl.interpolate(centres)
        self.assertTrue(valid.all())
        # the interpolation table is float32: M to ~1e-7
        np.testing.assert_allclose(m, lvl.snapshot.prob[rows, cols], atol=1e-6)

    def test_gradient_matches_finite_differences(self):
        for smoothing in (0.0, 1.0):
            lvl = random_grid(seed=3, smoothing=smoothing).finest
            rng = np.random.default_rng(1)
            pts = rng.uniform([-0.7, -1.7], [2.7, 0.7], (500, 2))
            # keep away from cell-centre lines, where the bilinear patch has kinks
            frac = (lvl.world_to_cell(pts)) % 1.0
            pts = pts[np.all((frac > 0.05) & (frac < 0.95), axis=1)]
            _, grad, valid = lvl.interpolate(pts)
            self.assertTrue(valid.all())
            h = 1e-6
            for axis in (0, 1):
                d = np.zeros(2)
                d[axis] = h
                fd = (lvl.interpolate(pts + d)[0] - lvl.interpolate(pts - d)[0]) / (2 * h)
                np.testing.assert_allclose(grad[:, axis], fd, rtol=1e-5, atol=1e-6)

    def test_gradient_uses_the_other_axis_weights(self):
        """hector_mapping issue #16: dM/dx must be weighted by the y factors."""
        grid = MultiResolutionGrid((0.0, 0.0), (2.0, 2.0), 0.1, levels=1)
        lvl = grid.finest
        lvl.log_odds[:] = -5.0
        lvl.log_odds[10, 11] = 5.0      # one occupied cell right of and above (10, 10)
        lvl.refresh()
        # a point a quarter cell right of centre (10, 10) and right on its row
        p = lvl.cell_centers(np.array([10]), np.array([10])) + np.array([[0.025, 0.0]])
        _, grad, _ = lvl.interpolate(p)
        prob = lvl.snapshot.prob
        expected_dx = (prob[10, 11] - prob[10, 10]) / 0.1   # y factor 1 on row 10
        self.assertAlmostEqual(grad[0, 0], expected_dx, places=5)   # float32 table

    def test_outside_is_invalid(self):
        lvl = random_grid().finest
        m, g, valid = lvl.interpolate(np.array([[-5.0, 0.0], [-0.98, -1.98], [0.5, -0.5]]))
        np.testing.assert_array_equal(valid, [False, False, True])
        self.assertEqual(m[0], 0.5)
        np.testing.assert_array_equal(g[0], [0.0, 0.0])


class TestUpdate(unittest.TestCase):
    def test_ray_frees_path_and_occupies_end(self):
        grid = MultiResolutionGrid((0.0, 0.0), (5.0, 2.0), 0.05, levels=2)
        grid.update(np.array([[0.5, 1.0]]), np.array([[4.0, 1.02]]), np.array([0]))
        for lvl in grid.levels:
            r, c, _ = lvl.cell_indices(np.array([[4.0, 1.02], [2.0, 1.01], [0.6, 1.0],
                                                 [2.0, 1.6]]))
            lo = lvl.log_odds[r, c]
            self.assertAlmostEqual(lo[0], grid.model.l_occupied, places=5)
            self.assertAlmostEqual(lo[1], grid.model.l_free, places=5)
            self.assertAlmostEqual(lo[2], grid.model.l_free, places=5)
            self.assertEqual(lo[3], 0.0)

    def test_each_cell_updated_once_per_scan_and_hit_wins(self):
        grid = MultiResolutionGrid((0.0, 0.0), (4.0, 4.0), 0.1, levels=1)
        origin = np.array([[0.5, 0.5]])
        # many rays through the same cells; one ray ends in a cell another one traverses
        ends = np.array([[3.5, 0.52], [3.5, 0.5], [3.5, 0.48], [2.05, 0.5]])
        grid.update(origin, ends, np.zeros(4, dtype=int))
        lvl = grid.finest
        r, c, _ = lvl.cell_indices(np.array([[1.5, 0.5], [2.05, 0.5]]))
        self.assertAlmostEqual(lvl.log_odds[r[0], c[0]], grid.model.l_free, places=5)
        self.assertAlmostEqual(lvl.log_odds[r[1], c[1]], grid.model.l_occupied, places=5)

    def test_clamped(self):
        model = GridUpdateModel(log_odds_max=3.0, log_odds_min=-1.0)
        grid = MultiResolutionGrid((0.0, 0.0), (4.0, 4.0), 0.1, levels=1, model=model)
        for _ in range(10):
            grid.update(np.array([[0.5, 0.5]]), np.array([[3.5, 0.5]]), np.array([0]))
        self.assertAlmostEqual(float(grid.finest.log_odds.max()), 3.0, places=5)
        self.assertAlmostEqual(float(grid.finest.log_odds.min()), -1.0, places=5)

    def test_known_free_keeps_clear_of_obstacles(self):
        model = GridUpdateModel(free_clearance_m=0.3)
        grid = MultiResolutionGrid((0.0, 0.0), (5.0, 2.0), 0.05, levels=1, model=model)
        for _ in range(4):
            grid.update(np.array([[0.5, 1.0]]), np.array([[4.0, 1.0]]), np.array([0]))
        free = grid.finest.is_known_free(np.array([[1.0, 1.0], [3.8, 1.0], [2.0, 1.5],
                                                   [99.0, 1.0]]))
        np.testing.assert_array_equal(free, [True, False, False, False])

    def test_loaded_probabilities_reach_coarse_levels(self):
        grid = MultiResolutionGrid((0.0, 0.0), (3.2, 3.2), 0.1, levels=3)
        prob = np.full(grid.finest.shape, 0.1)
        prob[5, 7] = 0.95
        unknown = np.zeros(prob.shape, dtype=bool)
        unknown[20:, :] = True
        grid.set_finest_probabilities(prob, unknown)
        coarse = grid.levels[2]
        self.assertGreater(1 / (1 + np.exp(-coarse.log_odds[1, 1])), 0.9)
        self.assertEqual(coarse.log_odds[7, 0], 0.0)     # all covered cells unknown
        self.assertLess(coarse.log_odds[0, 0], 0.0)

    def test_bad_config_is_refused(self):
        with self.assertRaises(GridConfigError):
            MultiResolutionGrid((0, 0), (1.0, 1.0), 0.1, levels=3)
        with self.assertRaises(GridConfigError):
            GridUpdateModel(p_free=0.6)


if __name__ == '__main__':
    unittest.main()
