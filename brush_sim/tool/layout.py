"""Clamp positions and filament directions of round and cup brushes in the ``brush_tool`` frame.

Frame ``brush_tool`` (docs/design.md): origin on the spindle axis, ``z`` along the
axis. Round brush: origin in the brush mid-plane; the mantle pattern's ``u``
(arc length [m]) maps to the angle ``theta = u / hub_radius`` measured from
``+x`` towards ``+y`` (counter-clockwise about ``+z``), ``v`` (axial [m] from
one face) to ``z = v - width / 2``. Cup brush: roots on the holder face
``z = 0``, filaments pointing along ``-z`` (towards the workpiece, which lies
below the tool, the tool axis being normal to it) and tilted outward by the
mount angle.

Every function returns ``positions`` (N, 3) [m] (the clamp point, where the
filament leaves the body) and ``directions`` (N, 3), unit vectors from the
root towards the tip.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

from brush_sim.errors import UserError

__all__ = ["round_brush_clamps", "cup_brush_clamps", "root_overlaps", "RootOverlap"]


def round_brush_clamps(*, hub_radius: float, width: float, uv: np.ndarray,
                       angles: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Clamp points on the hub cylinder and filament directions for a mantle pattern.

    ``uv`` (N, 2) [m]: arc length on the hub mantle and axial position in
    ``[0, width]``. ``angles`` (N, 2) [rad], optional, measured filament tilts
    from the radial direction: column 0 towards ``+theta`` (tangential),
    column 1 towards ``+z`` (axial); the direction is
    ``normalize(e_r + tan(a_t) e_theta + tan(a_z) e_z)``. Without angles the
    filaments are radial.
    """
    if not (hub_radius > 0 and math.isfinite(hub_radius)):
        raise UserError(f"round brush hub_radius must be > 0 [m], got {hub_radius!r}")
    uv = np.asarray(uv, dtype=float)
    if uv.ndim != 2 or uv.shape[1] != 2:
        raise UserError(f"round brush pattern must have shape (N, 2) = (u, v) [m], got {uv.shape}")
    theta = uv[:, 0] / hub_radius
    er = np.column_stack([np.cos(theta), np.sin(theta), np.zeros_like(theta)])
    et = np.column_stack([-np.sin(theta), np.cos(theta), np.zeros_like(theta)])
    ez = np.broadcast_to([0.0, 0.0, 1.0], er.shape)
    positions = hub_radius * er + (uv[:, 1] - 0.5 * width)[:, None] * ez
    if angles is None:
        return positions, er.copy()
    angles = np.asarray(angles, dtype=float)
    if angles.shape != (len(uv), 2):
        raise UserError(f"round brush angles must have shape ({len(uv)}, 2) = (tangential, axial) "
                        f"tilt [rad], got {angles.shape}")
    if (np.abs(angles) >= 0.5 * np.pi).any():
        raise UserError("round brush angles must be tilts from radial in (-pi/2, pi/2) [rad]")
    d = er + np.tan(angles[:, :1]) * et + np.tan(angles[:, 1:]) * ez
    return positions, d / np.linalg.norm(d, axis=1, keepdims=True)


def _circle_fields(circle) -> tuple[float, int, float]:
    get = circle.get if isinstance(circle, Mapping) else (lambda k, default=None: getattr(circle, k, default))
    diameter, count, phase = get("diameter"), get("count"), get("phase", 0.0)
    if diameter is None or count is None:
        raise UserError(f"cup brush circle needs diameter [m] and count, got {circle!r}")
    if not (float(diameter) > 0) or int(count) != count or int(count) < 1:
        raise UserError(f"cup brush circle needs diameter > 0 [m] and count >= 1, got {circle!r}")
    return float(diameter), int(count), float(phase or 0.0)


def cup_brush_clamps(*, circles: Iterable, mount_angle: float,
                     axial_offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Root points and directions of a cup brush: rods on concentric circles, tilted outward.

    ``circles``: items with ``diameter`` [m] (of the circle through the rod
    centres), ``count`` and ``phase`` [rad] (angle of the first rod from
    ``+x``), as mappings or objects (the scene's circle models). Rod ``k`` of a
    circle sits at angle ``phase + 2 pi k / count``. ``mount_angle`` [rad]
    tilts each rod from ``-z`` towards its outward radial direction
    (seed 2: 10 deg). ``axial_offset`` [m] is the ``z`` of the holder face.
    Rods are ordered circle by circle, then by angle.
    """
    if not (0.0 <= mount_angle < 0.5 * math.pi):
        raise UserError(f"cup brush mount_angle must be in [0, pi/2) [rad], got {mount_angle!r}")
    pos, dirs = [], []
    for circle in circles:
        diameter, count, phase = _circle_fields(circle)
        phi = phase + 2.0 * np.pi * np.arange(count) / count
        er = np.column_stack([np.cos(phi), np.sin(phi), np.zeros(count)])
        pos.append(0.5 * diameter * er + np.array([0.0, 0.0, axial_offset]))
        dirs.append(math.sin(mount_angle) * er + math.cos(mount_angle) * np.array([0.0, 0.0, -1.0]))
    if not pos:
        raise UserError("cup brush needs at least one circle of rods")
    return np.vstack(pos), np.vstack(dirs)


@dataclass(frozen=True, kw_only=True)
class RootOverlap:
    """Pairs of filaments whose roots overlap: indices (K, 2), distance (K,) [m], depth (K,) [m]."""

    pairs: np.ndarray
    distance: np.ndarray
    depth: np.ndarray

    @property
    def count(self) -> int:
        return len(self.pairs)

    @property
    def max_depth(self) -> float:
        return float(self.depth.max()) if len(self.depth) else 0.0


def root_overlaps(positions: np.ndarray, diameter: float) -> RootOverlap:
    """Filament pairs whose root centres (N, 3) [m] are closer than the diameter [m].

    The seed-2 cup brush has such pairs by construction (24 rods of 0.89 mm on
    a 6.23 mm circle are 0.81 mm apart); the DEM builder reports them as
    initial overlaps.
    """
    from scipy.spatial import cKDTree

    positions = np.asarray(positions, dtype=float)
    pairs = cKDTree(positions).query_pairs(diameter * (1 - 1e-12), output_type="ndarray")
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))] if len(pairs) else pairs.reshape(0, 2)
    dist = np.linalg.norm(positions[pairs[:, 0]] - positions[pairs[:, 1]], axis=1)
    return RootOverlap(pairs=pairs, distance=dist, depth=diameter - dist)
