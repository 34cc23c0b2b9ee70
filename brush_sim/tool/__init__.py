"""Brush geometry: filament clamp patterns, their statistics, round- and cup-brush layouts.

- :mod:`brush_sim.tool.patterns`: ``generate(model, count=..., circumference=..., width=..., seed=...)``
  -> clamp positions (N, 2) = (u arc length, v axial) [m] on the unrolled mantle;
- :mod:`brush_sim.tool.layout`: patterns -> clamp points and filament directions (N, 3) in
  the ``brush_tool`` frame (round brush on the hub cylinder; cup brush circles with tilt);
- :mod:`brush_sim.tool.stats`: density, nearest-neighbour distances, G-function, g(r),
  comparison of two patterns and fits of the models to a measured pattern.
"""

from brush_sim.tool.layout import cup_brush_clamps, round_brush_clamps, root_overlaps
from brush_sim.tool.patterns import MODELS, generate, read_pattern_csv, write_pattern_csv

__all__ = ["MODELS", "generate", "read_pattern_csv", "write_pattern_csv",
           "round_brush_clamps", "cup_brush_clamps", "root_overlaps"]
