"""Evaluation of the line-edge scenario: the belt's edges learnt online against the truth, and
the crossing made with a wrong map (issue 12 part 2).

The run's main log is scored as a crossing (evaluation/crossing.py: ``max_deviation_m`` and the
rest). line_edge_recorder's log beside it (``<log>_line_edges.npz``, nodes/line_edge_recorder)
holds each /line_edges message: per edge its offset across the MAP's line (the stack's world
file) and sigma. The truth is the simulator's world (``line_sim.world``), expressed in the same
frame: the true edge's lateral offset from the map line's centre along its normal.

Metrics, per edge (``left``: the map has it at +width/2; ``right``):

- ``edge_error_<edge>_m``: |estimate - truth| after the first crossing (the last message of
  the run, which crosses once); ``edge_error_m`` the larger of the two;
- ``edge_error_first_<edge>_m``: the same 0.5 s after the edge's first observation (the front
  sensors' crossing, before the wheels reach it);
- ``map_error_<edge>_m``: |map - truth|, the error the stack started from;
- ``edge_sigma_<edge>_m``, ``edge_observations_<edge>``, ``edge_gated_<edge>``,
  ``edge_first_observation_s``.

Scenario keys: those of crossing, ``line_sim.world`` (the truth).
"""
import math
import os

import numpy as np

from assembly_line_nav.common.line_world import World
from assembly_line_nav.common.package_paths import SOURCE_DIR
from assembly_line_nav.evaluation import crossing, plotting

EDGES = ('left', 'right')
TARGET_KEYS = ('edge_error_m', 'max_deviation_m')
SUMMARY_KEYS = ('edge_error_left_m', 'edge_error_right_m', 'max_deviation_m',
                'rms_deviation_m')
FIRST_DELAY_S = 0.5


def edges_path(log_path):
    """Where line_edge_recorder wrote its log beside the main log."""
    base = log_path[:-4] if log_path.endswith('.npz') else log_path
    return base + '_line_edges.npz'


def load_edges(log_path):
    """{column: (N,) array} of the edge log, or None when there is none."""
    path = edges_path(log_path)
    if not os.path.exists(path):
        return None
    with np.load(path, allow_pickle=False) as d:
        edges, columns = d['edges'], [str(c) for c in d['columns']]
    return {c: edges[:, i] for i, c in enumerate(columns)}


def true_world(scenario):
    path = scenario.get('line_sim', {}).get('world', 'config/worlds/assembly_hall.yaml')
    return World.load(path if os.path.isabs(path) else os.path.join(SOURCE_DIR, path))


def true_offsets(edges, line):
    """{edge: lateral offset of the true edge} in the frame of the map line the log refers to
    (its centre and yaw from the log's first row)."""
    cx, cy, yaw = edges['line_center_x'][0], edges['line_center_y'][0], edges['line_yaw'][0]
    normal = np.array([-math.sin(yaw), math.cos(yaw)])
    mid = float(normal @ (np.asarray(line.center, dtype=float) - [cx, cy]))
    return {'left': mid + 0.5 * line.width, 'right': mid - 0.5 * line.width}


def edge_metrics(edges, truth):
    out = {}
    first_t = []
    for e in EDGES:
        est, obs = edges[f'{e}_offset_m'], edges[f'{e}_observations']
        out[f'edge_error_{e}_m'] = float(abs(est[-1] - truth[e]))
        out[f'map_error_{e}_m'] = float(abs(edges[f'{e}_map_m'][0] - truth[e]))
        out[f'edge_sigma_{e}_m'] = float(edges[f'{e}_sigma_m'][-1])
        out[f'edge_observations_{e}'] = int(obs[-1])
        out[f'edge_gated_{e}'] = int(edges[f'{e}_rejected'][-1])
        seen = np.nonzero(obs > 0)[0]
        if len(seen):
            t1 = float(edges['t'][seen[0]])
            first_t.append(t1)
            k = min(int(np.searchsorted(edges['t'], t1 + FIRST_DELAY_S)), len(est) - 1)
            out[f'edge_error_first_{e}_m'] = float(abs(est[k] - truth[e]))
        else:
            out[f'edge_error_first_{e}_m'] = out[f'edge_error_{e}_m']
    out['edge_error_m'] = max(out['edge_error_left_m'], out['edge_error_right_m'])
    out['edge_first_observation_s'] = min(first_t) if first_t else None
    return out


def evaluate(log, scenario):
    metrics = crossing.evaluate(log, scenario)
    edges = load_edges(log.path) if log.path else None
    if edges is None or not len(edges['t']):
        metrics['edge_error_m'] = math.inf      # no estimate: the target is missed
        return metrics
    metrics.update(edge_metrics(edges, true_offsets(edges, true_world(scenario).line)))
    return metrics


def plot(logs, scenario, world, out_dir):
    """crossing's plots, and edges.png: each edge's estimate with its 1-sigma band over time
    against the truth and the map."""
    pngs = crossing.plot(logs, scenario, world, out_dir)
    runs = {name: load_edges(log.path) for name, log in logs.items() if log.path}
    runs = {name: e for name, e in runs.items() if e is not None and len(e['t'])}
    if runs:
        pngs.append(plot_edges(runs, world.line, os.path.join(out_dir, 'edges.png')))
    return pngs


def plot_edges(runs, line, png):
    fig, axes = plotting.plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for ax, e in zip(axes, EDGES):
        for name, edges in runs.items():
            truth = true_offsets(edges, line)[e]
            t = edges['t']
            err = 100.0 * (edges[f'{e}_offset_m'] - truth)
            sig = 100.0 * edges[f'{e}_sigma_m']
            colour = plotting.COLORS.get(name, 'tab:blue')
            ax.plot(t, err, color=colour, label=f'estimate - truth ({name})')
            ax.fill_between(t, err - sig, err + sig, color=colour, alpha=0.2,
                            label='1 sigma')
            ax.axhline(100.0 * (edges[f'{e}_map_m'][0] - truth), color='grey', ls='--',
                       label='map - truth')
        ax.axhline(0.0, color='k', lw=0.8, label='truth')
        ax.axhspan(-1.0, 1.0, color='tab:green', alpha=0.07, label='+-1 cm target')
        ax.set_ylabel(f'{e} edge (cm)')
        ax.set_ylim(-8, 8)
        ax.grid(alpha=0.3)
    axes[0].legend(loc='upper right', fontsize=7, ncol=2)
    axes[-1].set_xlabel("sim time (s)")
    axes[0].set_title('belt edges learnt online (map 5 cm off)')
    plotting.save(fig, png)
    return png
