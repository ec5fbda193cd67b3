"""Evaluation point sets: offsets (dx, dy, dz) in S units from (0, 0, z0)."""

from __future__ import annotations

import numpy as np

__all__ = ["paper_points", "full_points", "arc_angles"]


def arc_angles(step_deg: float) -> np.ndarray:
    """0, step, ..., 120 degrees inclusive (the last angle is 120 only if step divides it)."""
    n = int(np.floor(120.0 / step_deg + 1e-9))
    return np.deg2rad(step_deg * np.arange(n + 1))


def paper_points(step_deg: float = 10.0) -> np.ndarray:
    """The paper's bottom arc: radius 1/2 at z0 - 1/3. Shape (P, 3)."""
    th = arc_angles(step_deg)
    return np.column_stack([0.5 * np.cos(th), 0.5 * np.sin(th), np.full(len(th), -1.0 / 3.0)])


def full_points(step_deg: float = 10.0) -> np.ndarray:
    """The usable cylinder: heights z0 + k/6 (k = -2..2), radii 0, 1/4, 1/2. Shape (P, 3)."""
    th = arc_angles(step_deg)
    pts = []
    for k in range(-2, 3):
        dz = k / 6.0
        pts.append([0.0, 0.0, dz])
        for r in (0.25, 0.5):
            pts.extend([r * np.cos(t), r * np.sin(t), dz] for t in th)
    return np.array(pts)
