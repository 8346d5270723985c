"""Geometry for rviz markers: the line's outline and an arrow per wheel for its surface velocity.

Pure functions returning numpy arrays; the ``rviz_markers`` node turns them into
visualization_msgs/Marker messages.
"""
import numpy as np


def line_outline(line):
    """Closed outline (5, 2) of the line polygon in map, for a LINE_STRIP marker."""
    poly = line.polygon()
    return np.vstack([poly, poly[:1]])


def line_direction_arrows(line, spacing=2.0):
    """Arrow start and end points (K, 2, 2) along the line's centre, pointing along its motion."""
    half = line.length / 2
    count = max(1, int(line.length // spacing))
    offsets = np.linspace(-half + spacing / 2, half - spacing / 2, count)
    starts = line.center + offsets[:, None] * line.direction
    ends = starts + 0.6 * line.direction
    return np.stack([starts, ends], axis=1)


def surface_arrows(contact_xy, velocity_xy, scale=2.0):
    """Arrow start and end points (N, 2, 2) at each wheel: the velocity times ``scale`` (s)."""
    contact_xy = np.asarray(contact_xy, dtype=float)
    ends = contact_xy + scale * np.asarray(velocity_xy, dtype=float)
    return np.stack([contact_xy, ends], axis=1)
