"""evaluation/line_edge on a synthetic edge log: truth in the map line's frame, the metrics."""
import os
import tempfile

import numpy as np
import pytest

from assembly_line_nav.common.line_world import LineGeometry
from assembly_line_nav.evaluation import line_edge


def edge_log(t, left, right, obs_left, obs_right, map_y=0.05):
    n = len(t)
    cols = dict(t=t, left_offset_m=left, right_offset_m=right,
                left_sigma_m=np.full(n, 0.002), right_sigma_m=np.full(n, 0.002),
                left_observations=obs_left, right_observations=obs_right,
                left_rejected=np.zeros(n), right_rejected=np.zeros(n),
                line_center_x=np.zeros(n), line_center_y=np.full(n, map_y),
                line_yaw=np.zeros(n), left_map_m=np.full(n, 0.75),
                right_map_m=np.full(n, -0.75))
    return {k: np.asarray(v, dtype=float) for k, v in cols.items()}


TRUE_LINE = LineGeometry(center=np.array([0.0, 0.0]), length=40.0, width=1.5, yaw=0.0)


def test_truth_in_the_map_lines_frame():
    truth = line_edge.true_offsets(edge_log([0.0], [0.75], [-0.75], [0], [0]), TRUE_LINE)
    assert truth['left'] == pytest.approx(0.70) and truth['right'] == pytest.approx(-0.80)


def test_metrics_after_the_crossing_and_after_the_first_observation():
    t = np.arange(0.0, 10.0, 0.1)
    left = np.where(t < 5.0, 0.75, 0.705)
    left[t >= 5.5] = 0.702
    right = np.where(t < 3.0, -0.75, -0.79)
    obs_l = np.where(t < 5.0, 0, 2)
    obs_r = np.where(t < 3.0, 0, 4)
    edges = edge_log(t, left, right, obs_l, obs_r)
    m = line_edge.edge_metrics(edges, line_edge.true_offsets(edges, TRUE_LINE))
    assert m['edge_error_left_m'] == pytest.approx(0.002)
    assert m['edge_error_right_m'] == pytest.approx(0.010)
    assert m['edge_error_m'] == pytest.approx(0.010)
    assert m['edge_error_first_left_m'] == pytest.approx(0.002)    # 0.5 s after 5.0 s
    assert m['map_error_left_m'] == pytest.approx(0.05)
    assert m['edge_observations_right'] == 4
    assert m['edge_first_observation_s'] == pytest.approx(3.0)


def test_an_edge_never_observed_keeps_the_maps_error():
    t = np.arange(0.0, 2.0, 0.1)
    edges = edge_log(t, np.full(len(t), 0.75), np.full(len(t), -0.75), np.zeros(len(t)),
                     np.zeros(len(t)))
    m = line_edge.edge_metrics(edges, line_edge.true_offsets(edges, TRUE_LINE))
    assert m['edge_error_m'] == pytest.approx(0.05)
    assert m['edge_first_observation_s'] is None


def test_the_log_beside_the_main_log():
    with tempfile.TemporaryDirectory() as d:
        main = os.path.join(d, 'log_compensated.npz')
        assert line_edge.load_edges(main) is None
        edges = edge_log([0.0, 1.0], [0.75, 0.70], [-0.75, -0.80], [0, 1], [0, 1])
        cols = list(edges)
        np.savez(line_edge.edges_path(main), edges=np.stack([edges[c] for c in cols], axis=1),
                 columns=np.array(cols))
        assert line_edge.edges_path(main).endswith('log_compensated_line_edges.npz')
        back = line_edge.load_edges(main)
        assert back['left_offset_m'][-1] == pytest.approx(0.70)
        png = line_edge.plot_edges({'compensated': back}, TRUE_LINE,
                                   os.path.join(d, 'edges.png'))
        assert os.path.getsize(png) > 0
