"""Matching detections to truth: hand-made cases whose counts are known."""

from __future__ import annotations

import numpy as np

from brush_sim.vision.evaluate import match_clamps
from brush_sim.vision.io import Clamps


def _c(uv):
    uv = np.asarray(uv, float).reshape(-1, 2)
    return Clamps(u=uv[:, 0], v=uv[:, 1], radius=np.full(len(uv), 5e-4), metric=np.ones(len(uv)))


def test_one_to_one_counts_and_rms():
    truth = _c([[0, 0], [2e-3, 0], [4e-3, 0]])
    # two detections near the first truth, one 30 um off the second, none near the third
    det = _c([[10e-6, 0], [-20e-6, 0], [2e-3, 30e-6], [9e-3, 0]])
    m = match_clamps(det, truth, tolerance=2.75e-4)
    assert (m.true_positives, m.false_positives, m.false_negatives) == (2, 2, 1)
    assert np.isclose(m.precision, 0.5) and np.isclose(m.recall, 2 / 3)
    assert np.isclose(m.center_rms, np.sqrt((10e-6 ** 2 + 30e-6 ** 2) / 2))  # the closer duplicate wins
    np.testing.assert_allclose(np.sort(m.center_errors), [10e-6, 30e-6])


def test_assignment_prefers_full_matching_over_greedy():
    # greedy nearest would pair d0-t1 (dist 0.1) and leave t0 unmatched; optimal pairs both
    truth = _c([[0, 0], [0.25e-3, 0]])
    det = _c([[0.15e-3, 0], [0.40e-3, 0]])
    m = match_clamps(det, truth, tolerance=0.2e-3)
    assert m.true_positives == 2 and m.false_positives == 0


def test_periodic_u_and_region_of_interest():
    c = 0.314
    truth = _c([[1e-5, 0.005], [0.1, 0.005]])
    det = _c([[c - 2e-5, 0.005], [0.1, 0.005]])
    assert match_clamps(det, truth, tolerance=1e-4).true_positives == 1
    m = match_clamps(det, truth, tolerance=1e-4, circumference=c)
    assert m.true_positives == 2 and np.isclose(m.center_rms, np.sqrt(3e-5 ** 2 / 2))
    # only the second pair lies in the ROI: the first counts neither as FP nor FN
    m = match_clamps(det, truth, tolerance=1e-4, roi_u=(0.05, 0.2))
    assert (m.true_positives, m.false_positives, m.false_negatives) == (1, 0, 0)


def test_empty_inputs():
    m = match_clamps(Clamps.empty(), _c([[0, 0]]), tolerance=1e-4)
    assert m.recall == 0 and np.isnan(m.precision)
