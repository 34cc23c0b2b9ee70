"""LLTS heightmaps -> filament clamp patterns (docs/vision.md), synthetic scans and evaluation.

Public entry points:
- :func:`load_scan` / :func:`save_scan`, :func:`load_clamps` / :func:`save_clamps` (file formats);
- :class:`DetectConfig`, :func:`detect_clamps` (one or two half scans -> stitched clamps);
- :func:`match_clamps` (precision, recall, center RMS against truth);
- :func:`clamps_to_body` (2D -> 3D on the body cylinder, ``brush_tool`` frame);
- :mod:`brush_sim.vision.synth` and :mod:`brush_sim.vision.synth_presets` (synthetic scans).

Heavy modules (cv2, scipy) load on first use of these names.
"""

from __future__ import annotations

import importlib

__all__ = ["Scan", "Clamps", "load_scan", "save_scan", "load_clamps", "save_clamps",
           "DetectConfig", "detect_clamps", "detect_scan", "match_clamps", "clamps_to_body",
           "PreprocessConfig"]

_WHERE = {"Scan": "io", "Clamps": "io", "load_scan": "io", "save_scan": "io", "load_clamps": "io",
          "save_clamps": "io", "DetectConfig": "pipeline", "detect_clamps": "pipeline",
          "detect_scan": "pipeline", "match_clamps": "evaluate", "clamps_to_body": "geometry",
          "PreprocessConfig": "preprocess"}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
