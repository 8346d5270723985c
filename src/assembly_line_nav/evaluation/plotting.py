"""Shared matplotlib helpers for the experiment plots (Agg backend, no display needed)."""
import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt
from matplotlib.patches import Polygon

COLORS = {'compensated': 'tab:green', 'nominal': 'tab:red'}
LABELS = {'compensated': 'compensated (Algorithm 1)', 'nominal': 'nominal'}
ORDER = ('nominal', 'compensated')


def draw_line(ax, world, label=True):
    """The moving line as a shaded polygon, with an arrow in its direction of motion."""
    poly = world.line.polygon()
    ax.add_patch(Polygon(poly, closed=True, facecolor='tab:orange', alpha=0.25,
                         edgecolor='tab:orange', label='moving line' if label else None))


def draw_footprint(ax, geometry, x, y, yaw, color, alpha=0.6):
    import numpy as np
    c, s = np.cos(yaw), np.sin(yaw)
    pts = geometry.footprint_polygon() @ np.array([[c, s], [-s, c]]) + [x, y]
    ax.add_patch(Polygon(pts, closed=True, fill=False, edgecolor=color, alpha=alpha, lw=0.8))


def save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
