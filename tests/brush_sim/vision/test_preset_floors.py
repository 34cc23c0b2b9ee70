"""Detection floors per preset and filament diameter: fails if the default detector regresses.

One half scan per case (an 8 mm line over a 12 mm strip, 30 mm x d_f / 1.1 mm of arc, the
sensor's pitch, seed 31), the default method (`relief`), P and R counted 1 d_f inside the
patch's ends and the line's ends, tolerance 0.25 d_f. Measured when the floors were set
(vm, 2 cores, shared, 2026-12-15): see FLOORS; each floor lies 2-4 points below the measured
value (a patch has 110-230 clamps, one clamp is 0.4-0.9 points). The same patches with seed 32
gave P / R within 3 points of these, except `lowrelief` (R 0.894 at 1.1 mm, 0.810 at 0.6 mm)
and `real` 0.6 mm (P 0.948): the low clamps' share varies from body to body.
"""

from __future__ import annotations

import warnings

import pytest

from brush_sim.vision.evaluate import match_clamps
from brush_sim.vision.pipeline import DetectConfig, detect_scan

from .conftest import make_patch

#: (preset, d_f [m]) -> (P floor, R floor, measured P, measured R)
FLOORS = {
    ("paper", 1.1e-3): (0.98, 0.98, 1.000, 1.000),
    ("paper", 0.6e-3): (0.98, 0.97, 1.000, 0.996),
    ("lowrelief", 1.1e-3): (0.97, 0.73, 1.000, 0.775),
    ("lowrelief", 0.6e-3): (0.97, 0.70, 1.000, 0.737),
    ("trend", 1.1e-3): (0.97, 0.95, 1.000, 0.983),
    ("trend", 0.6e-3): (0.97, 0.96, 1.000, 0.991),
    ("touching", 1.1e-3): (0.97, 0.92, 1.000, 0.950),
    ("touching", 0.6e-3): (0.97, 0.96, 0.995, 0.987),
    ("damaged", 1.1e-3): (0.98, 0.96, 1.000, 0.992),
    ("damaged", 0.6e-3): (0.97, 0.96, 0.995, 0.987),
    ("real", 1.1e-3): (0.92, 0.80, 0.952, 0.832),
    ("real", 0.6e-3): (0.95, 0.75, 0.983, 0.784),
}


@pytest.mark.parametrize("preset,d_f", sorted(FLOORS), ids=lambda v: str(v))
def test_default_detector_holds_its_floor(preset, d_f):
    p_min, r_min, _, _ = FLOORS[(preset, d_f)]
    scans, truth, geom = make_patch(preset, d_f=d_f, seed=31, arc=0.03 * d_f / 1.1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = detect_scan(scans[0], DetectConfig(filament_diameter=d_f, expect_full_revolution=False))
    roi_u = (geom.u_start_left + d_f, geom.u_start_left + geom.arc_length - d_f)
    m = match_clamps(res.clamps, truth, tolerance=0.25 * d_f, roi_u=roi_u,
                     roi_v=(d_f, geom.line_length - d_f))
    assert m.true_positives + m.false_negatives > 100
    assert m.precision >= p_min and m.recall >= r_min, m.summary()
