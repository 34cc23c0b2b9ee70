"""Debug overlay: the binarized working image(s) with detected and true clamps drawn on.

Colours (RGB): detections blue (green when matched to truth), false
positives yellow, missed true clamps red crosses. The two halves are pasted
into the left frame at the stitch offset (right half beyond the seam).
"""

from __future__ import annotations

import numpy as np

from brush_sim.vision.evaluate import MatchResult
from brush_sim.vision.io import Clamps
from brush_sim.vision.pipeline import DetectionReport

__all__ = ["overlay_image", "write_png"]


def _canvas(report: DetectionReport) -> tuple[np.ndarray, tuple[float, float], tuple[float, float]]:
    left = report.halves[0].working
    pad = left.pad_rows
    base = left.binary[pad: left.binary.shape[0] - pad] if pad else left.binary
    py, px = left.pixel
    origin = (left.origin[0] + pad * py, left.origin[1])
    if report.stitch is None or len(report.halves) < 2:
        return np.repeat(base[:, :, None], 3, axis=2), (py, px), origin
    right = report.halves[1].working
    rpad = right.pad_rows
    rb = right.binary[rpad: right.binary.shape[0] - rpad] if rpad else right.binary
    st = report.stitch
    col0 = int(round((st.offset_v + right.origin[1] - origin[1]) / px))
    row0 = int(round((st.offset_u + right.origin[0] + rpad * right.pixel[0] - origin[0]) / py))
    seam_col = int(round((0.5 * (st.offset_v + base.shape[1] * px)) / px))
    width = max(base.shape[1], col0 + rb.shape[1])
    canvas = np.zeros((base.shape[0], width), np.uint8)
    canvas[:, : base.shape[1]] = base
    rows = np.arange(base.shape[0]) - row0
    if report.circumference:
        rows %= rb.shape[0]
    ok = (rows >= 0) & (rows < rb.shape[0])
    c_lo = max(seam_col, col0)
    src = rb[rows[ok]][:, c_lo - col0:]
    canvas[np.flatnonzero(ok), c_lo: c_lo + src.shape[1]] = src
    return np.repeat(canvas[:, :, None], 3, axis=2), (py, px), origin


def overlay_image(report: DetectionReport, *, truth: Clamps | None = None,
                  match: MatchResult | None = None, max_size: int = 20000) -> np.ndarray:
    """RGB uint8 (rows, cols, 3) overlay in the left scan's working pixels (downscaled to max_size)."""
    import cv2

    img, (py, px), (u0, v0) = _canvas(report)
    det = report.clamps
    matched_det = np.zeros(len(det), bool)
    matched_tru = np.zeros(0 if truth is None else len(truth), bool)
    if match is not None and len(match.pairs):
        matched_det[match.pairs[:, 0]] = True
        matched_tru[match.pairs[:, 1]] = True
    for k in range(len(det)):
        colour = (0, 200, 0) if matched_det[k] else ((255, 220, 0) if truth is not None else (40, 120, 255))
        cv2.circle(img, (int(round((det.v[k] - v0) / px)), int(round((det.u[k] - u0) / py))),
                   max(int(round(det.radius[k] / px)), 1), colour, 1)
    if truth is not None:
        for k in np.flatnonzero(~matched_tru):
            cv2.drawMarker(img, (int(round((truth.v[k] - v0) / px)), int(round((truth.u[k] - u0) / py))),
                           (255, 0, 0), cv2.MARKER_CROSS, 7, 1)
    scale = max_size / max(img.shape[:2])
    if scale < 1:
        img = cv2.resize(img, (max(int(img.shape[1] * scale), 1), max(int(img.shape[0] * scale), 1)),
                         interpolation=cv2.INTER_AREA)
    return img


def write_png(path, rgb: np.ndarray) -> None:
    """Write an RGB uint8 image as PNG."""
    import cv2

    if not cv2.imwrite(str(path), rgb[:, :, ::-1]):
        from brush_sim.errors import UserError

        raise UserError(f"could not write PNG {path}")
