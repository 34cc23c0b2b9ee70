"""The tool of a scene as clamp points and filament directions: what the DEM builder consumes.

``scene_clamps(scene.tool)`` gives ``positions`` (N, 3) [m] and ``directions``
(N, 3) (unit, root to tip) in the ``brush_tool`` frame for a round brush
(pattern on the hub mantle, see :mod:`brush_sim.tool.layout`) or a cup brush
(circles with tilt). ``scene_pattern(tool)`` gives the round brush's mantle
pattern (N, 2) = (u, v) [m] itself.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from brush_sim.errors import UserError
from brush_sim.tool.layout import cup_brush_clamps, round_brush_clamps
from brush_sim.tool.patterns import generate

__all__ = ["mantle_size", "scene_pattern", "scene_clamps", "resolve_file"]


def mantle_size(tool) -> tuple[float, float]:
    """(circumference, width) [m] of a round brush's body mantle: (2 pi R_h, b_b)."""
    return 2.0 * math.pi * tool.hub_radius, float(tool.width)


def resolve_file(file: str, base_dir: str | Path | None) -> str:
    """``file`` looked up in ``base_dir`` first when relative (a scene's directory), else as given."""
    path = Path(file)
    if not path.is_absolute() and base_dir is not None and (Path(base_dir) / path).exists():
        return str(Path(base_dir) / path)
    return str(path)


def scene_pattern(tool, *, model: str | None = None, params: dict | None = None,
                  seed: int | None = None, base_dir: str | Path | None = None) -> np.ndarray:
    """Mantle pattern (N, 2) [m] of a round-brush tool config (``scene.tool``).

    ``model``, ``params`` and ``seed`` replace the scene's ``tool.pattern``
    values (params are merged over the scene's). The count is
    ``tool.filament_count`` (a measured pattern brings its own count). The
    filament diameter is passed to models whose defaults depend on it.
    A relative measured ``file`` is looked up in ``base_dir`` first.
    """
    if getattr(tool, "kind", None) != "round":
        raise UserError(f"tool.kind = {getattr(tool, 'kind', None)!r}: mantle patterns exist for round "
                        f"brushes only (a cup brush has circles)")
    pat = tool.pattern
    model = model or pat.model
    merged = dict(pat.params)
    merged.update(params or {})
    if model == "measured":
        file = merged.pop("file", None) or pat.file
        if not file:
            raise UserError("tool.pattern.file: the measured pattern needs a clamp CSV "
                            "(scene key tool.pattern.file or --param file=PATH)")
        merged["file"] = resolve_file(str(file), base_dir)
        count = None
    else:
        count = tool.filament_count
    if model in ("random", "poisson", "measured"):
        merged.setdefault("filament_diameter", tool.filament_diameter)
    c, w = mantle_size(tool)
    return generate(model, count=count, circumference=c, width=w,
                    seed=pat.seed if seed is None else int(seed), **merged)


def scene_clamps(tool, *, uv: np.ndarray | None = None, angles: np.ndarray | None = None,
                 **pattern_options) -> tuple[np.ndarray, np.ndarray]:
    """Clamp points (N, 3) [m] and unit directions (N, 3) of ``scene.tool`` in ``brush_tool``.

    Round brush: ``uv`` (N, 2) [m] if given, else :func:`scene_pattern` with
    ``pattern_options``; optional measured ``angles`` (N, 2) [rad]. Cup brush:
    the scene's circles and mount angle (holder face at z = 0, rods towards -z).
    """
    if tool.kind == "cup":
        return cup_brush_clamps(circles=tool.circles, mount_angle=tool.mount_angle)
    if uv is None:
        uv = scene_pattern(tool, **pattern_options)
    return round_brush_clamps(hub_radius=tool.hub_radius, width=tool.width, uv=uv, angles=angles)
