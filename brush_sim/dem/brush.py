"""The tool of a scene as a filament `Model` (round brush on the mantle, or cup brush).

Clamp points and directions come from :mod:`brush_sim.tool` (pattern engine) in the hub frame
(``brush_tool`` at hub angle 0); the filaments are built with :class:`FilamentBuilder`.

A *sector* keeps only the filaments of the full pattern whose clamp angle lies in
``[start, start + angle)`` (density and pattern unchanged): the reduced tool used for CPU studies,
which passes the contact zone once instead of dwelling for a revolution.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brush_sim.errors import UserError

__all__ = ["Sector", "ToolLayout", "tool_layout", "build_model"]


@dataclass(frozen=True, kw_only=True)
class Sector:
    """Angular window of a round brush [rad], counter-clockwise from ``start`` (hub frame, from +x)."""

    start: float
    angle: float

    def contains(self, theta: np.ndarray) -> np.ndarray:
        return np.mod(np.asarray(theta) - self.start, 2 * math.pi) < self.angle


@dataclass(frozen=True, kw_only=True)
class ToolLayout:
    """Clamp points (N, 3) [m] and unit directions (N, 3) in the hub frame, with provenance."""

    positions: np.ndarray
    directions: np.ndarray
    full_count: int  #: filaments of the whole tool before a sector was cut
    sector: Sector | None = None

    @property
    def count(self) -> int:
        return len(self.positions)


def tool_layout(scene, *, clamps=None, sector: Sector | None = None, base_dir=None) -> ToolLayout:
    """Clamps of ``scene.tool`` (or the given ``clamps`` = (positions, directions)), cut to ``sector``."""
    if clamps is not None:
        pos, dirs = (np.asarray(a, dtype=float).reshape(-1, 3) for a in clamps)
        if pos.shape != dirs.shape:
            raise UserError(f"clamps: positions {pos.shape} and directions {dirs.shape} must both be (N, 3)")
    else:
        from brush_sim.tool.clamps import scene_clamps

        pos, dirs = scene_clamps(scene.tool, base_dir=base_dir) if scene.tool.kind == "round" else \
            scene_clamps(scene.tool)
    full = len(pos)
    if sector is not None:
        if scene.tool.kind != "round":
            raise UserError("a sector (reduced tool) exists for round brushes only")
        keep = sector.contains(np.arctan2(pos[:, 1], pos[:, 0]))
        pos, dirs = pos[keep], dirs[keep]
        if not len(pos):
            raise UserError(f"sector of {math.degrees(sector.angle):.1f} deg holds no filament")
    return ToolLayout(positions=pos, directions=dirs, full_count=full, sector=sector)


def build_model(scene, layout: ToolLayout, *, device="cpu"):
    """A `Model` of the layout's filaments with the scene's fidelity (elements, damping)."""
    from brush_sim.dem.builder import FilamentBuilder

    tool, m = scene.tool, scene.model
    b = FilamentBuilder(damping_ratio=m.damping_ratio)
    fixed = getattr(tool, "fixed_root_elements", 0)
    b.add_filaments(roots=layout.positions, directions=layout.directions, length=tool.filament_length,
                    diameter=tool.filament_diameter, element_count=m.elements_per_filament,
                    material=tool.material, fixed_root_elements=fixed)
    return b.finalize(device)
