"""2D clamp positions on the unrolled mantle -> 3D points on the body cylinder (step 9).

Frame ``brush_tool``: origin on the spindle axis in the brush mid-plane, z
along the axis. The scan's u grows with the body angle ``theta = u / R``
(plus ``angle_offset``), measured from +x towards +y; the axial position is
``z = v + axial_offset - width / 2`` (v from the scan's left edge, the left
face of the brush at axial 0).
"""

from __future__ import annotations

import numpy as np

from brush_sim.errors import UserError
from brush_sim.vision.io import Clamps

__all__ = ["clamps_to_body", "body_to_clamps"]


def clamps_to_body(clamps: Clamps, *, body_radius: float, width: float,
                   axial_offset: float = 0.0, angle_offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Clamp centers on the body and filament directions.

    Returns (points (N, 3) [m], directions (N, 3) unit vectors, radial:
    the measured stubs give no tilt at this resolution).
    """
    if not body_radius > 0:
        raise UserError(f"body_radius must be > 0 m to place clamps on the body, got {body_radius}")
    theta = clamps.u / body_radius + angle_offset
    z = clamps.v + axial_offset - width / 2
    c, s = np.cos(theta), np.sin(theta)
    points = np.column_stack([body_radius * c, body_radius * s, z])
    directions = np.column_stack([c, s, np.zeros_like(c)])
    return points, directions


def body_to_clamps(points: np.ndarray, *, width: float, axial_offset: float = 0.0,
                   angle_offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`clamps_to_body` for points on the cylinder -> (u, v) [m], u in [0, 2 pi R)."""
    points = np.asarray(points, dtype=float)
    r = np.hypot(points[:, 0], points[:, 1])
    theta = (np.arctan2(points[:, 1], points[:, 0]) - angle_offset) % (2 * np.pi)
    return r * theta, points[:, 2] + width / 2 - axial_offset
