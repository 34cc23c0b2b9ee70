"""Small synthetic scans shared by the vision tests (sub-regions of the seed-1 mantle)."""

from __future__ import annotations

import pytest

from brush_sim.vision.synth import random_pattern, reference_count, render_scans
from brush_sim.vision.synth_presets import ScanGeometry, get_preset

D_F = 1.1e-3


def small_geometry(*, arc: float = 0.010, width: float = 0.012, line: float = 0.008) -> ScanGeometry:
    """Two 8 mm half lines over a 12 mm wide strip (3 mm overlap), real sensor pitches."""
    return ScanGeometry(width=width, line_length=line, left_offset=-0.0005,
                        right_offset=width - line + 0.0005, u_start_left=0.0005,
                        u_start_right=0.0012, arc_length=arc)


def make_patch(preset: str, *, d_f: float = D_F, seed: int = 0, halves=("left",), arc: float = 0.010):
    geom = small_geometry(arc=arc)
    length = arc + 0.004
    n = reference_count(filament_diameter=d_f, circumference=length, width=geom.width)
    pattern = random_pattern(count=n, circumference=length, width=geom.width,
                             min_distance=get_preset(preset).min_spacing_rel * d_f,
                             seed=seed, margin=0.55 * d_f)
    scans, truth = render_scans(pattern, get_preset(preset), geom, halves=halves, seed=seed,
                                filament_diameter=d_f)
    return scans, truth, geom


@pytest.fixture(scope="session")
def easy_patch():
    return make_patch("easy", seed=11)


@pytest.fixture(scope="session")
def paper_halves():
    return make_patch("paper", seed=5, halves=("left", "right"))
