"""Heightmap(s) -> clamp pattern: the whole docs/vision.md pipeline behind one call.

:func:`detect_scan` runs steps 1-7 on one half scan; :func:`detect_clamps`
does both halves and stitches them (step 8). Results are in the left scan's
frame: u arc length from its first profile, v from its column 0 [m].
"""

from __future__ import annotations

import math
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np

from brush_sim.errors import UserError
from brush_sim.vision.chaccum import find_circles_phase
from brush_sim.vision.hough_cv import find_circles_opencv
from brush_sim.vision.io import Clamps, Scan
from brush_sim.vision.preprocess import PreprocessConfig, WorkingImage, prepare
from brush_sim.vision.refine import refine_centers
from brush_sim.vision.relief import ReliefConfig, detect_relief, prepare_relief
from brush_sim.vision.relief import disc_fraction as _disc_fraction
from brush_sim.vision.stitch import StitchResult, stitch_halves, suppress_close

__all__ = ["DetectConfig", "HalfResult", "DetectionReport", "detect_scan", "detect_clamps",
           "METHODS", "DEFAULT_SENSITIVITY", "check_filament_diameter"]

METHODS = ("relief", "phase", "seed", "opencv", "opencv-gradient")
DEFAULT_SENSITIVITY = {"relief": 0.995, "phase": 0.995, "seed": 0.995, "opencv": 0.2,
                       "opencv-gradient": 0.85}
# the seed's pipeline as published: plain adaptive threshold, phase-coded Hough, 0.8 d_f suppression
SEED_PREPROCESS = PreprocessConfig(min_contrast=0.0)


@dataclass(frozen=True, kw_only=True)
class DetectConfig:
    """Clamp detection options.

    filament_diameter: d_f [m]; None takes the scan file's value.
    method: 'relief' (default: epoxy surface fit, gate relative to the local relief,
        rim fit, height + edge evidence per candidate, a pass for low clamps:
        brush_sim.vision.relief, docs/vision.md), 'phase' (phase-coded accumulator on the
        binary image gated by the whole image's relief; ~3x faster, for bodies whose clamps
        all stand > 30 um proud),
        'seed' (seed 1's pipeline as published: garble, blur, subtract, normalize, resize,
        plain adaptive threshold, phase-coded Hough at 0.995, 0.8 d_f suppression; no
        relief gate, no disc tests, no edge fit; the baseline of the bench),
        'opencv' (cv2 HOUGH_GRADIENT_ALT) or 'opencv-gradient' (cv2 HOUGH_GRADIENT).
    sensitivity: None = the method's default (phase 0.995 as in the seed).
    radius_range_rel: searched radius range, fractions of d_f (seed: 0.4-0.6).
    suppression_rel: of centers closer than this x d_f keep the higher metric (seed: 0.8;
        None = 0.8, or the relief config's 0.7 for 'relief', which finds touching clamps).
    circumference: mantle circumference [m]; None = 2 pi body_radius from the file.
    expect_full_revolution: warn if a scan is shorter than one revolution.
    refine: fit each detection's own edge for a sub-pixel center (see refine.py).
    min_data_coverage: drop circles whose disc has measured data on less than this
        fraction (the fill of NaN areas beyond the brush faces makes ghost edges).
    min_fill: a clamp is a filled disc: drop circles whose inner 70 % (radius) is
        white in the binary image on less than this fraction (rings of epoxy speckle).
    preprocess: pre-processing options (working resolution; the gate of the other methods).
    relief: options of the relief detector.
    """

    filament_diameter: float | None = None
    method: str = "relief"
    sensitivity: float | None = None
    radius_range_rel: tuple[float, float] = (0.4, 0.6)
    suppression_rel: float | None = None
    circumference: float | None = None
    expect_full_revolution: bool = True
    refine: bool = True
    min_data_coverage: float = 0.75
    min_fill: float = 0.6
    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    relief: ReliefConfig = field(default_factory=ReliefConfig)

    @property
    def suppression(self) -> float:
        """Suppression distance in d_f for this method."""
        if self.suppression_rel is not None:
            return self.suppression_rel
        return self.relief.suppression_rel if self.method == "relief" else 0.8

    @property
    def duplicate_distance(self) -> float:
        """Distance in d_f below which two clamps of the halves or of the wrapped seam are one:
        the suppression distance, but for 'relief' (whose own suppression keeps pressed clamps
        closer than it, each with its own rim) its duplicate distance."""
        if self.method == "relief" and self.suppression_rel is None:
            return self.relief.duplicate_rel
        return self.suppression

    def __post_init__(self) -> None:
        if self.filament_diameter is not None:
            check_filament_diameter(self.filament_diameter, "filament diameter")
        if self.method not in METHODS:
            raise UserError(f"detection method must be one of {METHODS}, got '{self.method}'")
        if self.sensitivity is not None and not 0 < self.sensitivity < 1:
            raise UserError(f"sensitivity must be in (0, 1), got {self.sensitivity}")
        lo, hi = self.radius_range_rel
        if not 0 < lo < hi:
            raise UserError(f"radius_range_rel must be 0 < low < high, got {self.radius_range_rel}")


@dataclass(frozen=True, kw_only=True)
class HalfResult:
    """One scan's detections (its own frame), its working image, timings [s] and the
    candidates rejected by reason (counts)."""

    clamps: Clamps
    working: WorkingImage
    full_revolution: bool
    seconds: dict[str, float]
    rejected: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True)
class DetectionReport:
    """Final clamps (left frame), per-half results, stitch outcome (None for one scan)."""

    clamps: Clamps
    halves: list[HalfResult]
    stitch: StitchResult | None
    circumference: float | None
    filament_diameter: float
    axial_offset: float | None


def check_filament_diameter(d_f: float, what: str = "filament diameter") -> float:
    """``d_f`` [m] if it lies in 0.05-10 mm, else UserError (0, negative, NaN and mm values included)."""
    if not (isinstance(d_f, (int, float)) and math.isfinite(d_f) and 50e-6 < d_f < 10e-3):
        raise UserError(f"{what} {d_f!r} m is not allowed: it must be a length in metres between "
                        "5e-05 and 0.01 (e.g. 0.0011 for 1.1 mm)")
    return float(d_f)


def _filament_diameter(scan: Scan, cfg: DetectConfig) -> float:
    if cfg.filament_diameter is not None:  # an explicit value, even 0, is never replaced by the file's
        return check_filament_diameter(cfg.filament_diameter)
    if scan.filament_diameter is None:
        raise UserError(f"{scan.source}: filament diameter unknown; pass --filament-diameter [m] "
                        "(e.g. 0.0011) or store 'filament_diameter' in the .npz")
    return check_filament_diameter(scan.filament_diameter, f"{scan.source}: 'filament_diameter'")


def _circles(work: WorkingImage, d_f: float, cfg: DetectConfig) -> tuple[np.ndarray, dict[str, int]]:
    """Circles (N, 4) (x, y, r, metric) [px] and the candidates rejected, counted by reason."""
    pix = 0.5 * (work.pixel[0] + work.pixel[1])
    r_min, r_max = (f * d_f / pix for f in cfg.radius_range_rel)
    sens = cfg.sensitivity if cfg.sensitivity is not None else DEFAULT_SENSITIVITY[cfg.method]
    sup_px = cfg.suppression * d_f / pix
    rejected: dict[str, int] = {}
    if cfg.method == "seed":
        c = find_circles_phase(work.binary, r_min, r_max, sensitivity=sens)
        px_set = Clamps(u=c[:, 1], v=c[:, 0], radius=c[:, 2], metric=c[:, 3])
        keep = suppress_close(px_set, sup_px, circumference=None)
        rejected["suppressed"] = len(c) - len(keep)
        return np.column_stack([keep.v, keep.u, keep.radius, keep.metric]), rejected
    if cfg.method == "relief":
        c, rejected, _ = detect_relief(work, d_f / pix, (r_min, r_max), cfg, sens)
        return c, rejected
    if cfg.method == "phase":
        c = find_circles_phase(work.binary, r_min, r_max, sensitivity=sens)
    else:
        variant = "alt" if cfg.method == "opencv" else "gradient"
        c = find_circles_opencv(work.binary, r_min, r_max, min_dist=sup_px,
                                sensitivity=sens, variant=variant)
    n0 = len(c)
    # the disc must lie on data: points outside the image count as no data (border discs)
    c = c[_disc_fraction(work.valid >= 0.5, c) >= cfg.min_data_coverage]
    rejected["off data or border"] = n0 - len(c)
    n0 = len(c)
    c = c[_disc_fraction(work.binary > 0, c, inner=0.7) >= cfg.min_fill]
    rejected["not a filled disc"] = n0 - len(c)
    n0 = len(c)
    # suppress in pixels first so only survivors pay for the edge fit (again in m afterwards)
    px_set = Clamps(u=c[:, 1], v=c[:, 0], radius=c[:, 2], metric=c[:, 3])
    keep = suppress_close(px_set, sup_px, circumference=None)
    c = np.column_stack([keep.v, keep.u, keep.radius, keep.metric])
    rejected["suppressed"] = n0 - len(c)
    if cfg.refine:
        c = refine_centers(work.binary, c)
    return c, rejected


def _detect_one(scan: Scan, cfg: DetectConfig) -> tuple[HalfResult, list[str]]:
    """Steps 1-7 on one scan, warnings returned as messages (safe in a worker thread)."""
    d_f = _filament_diameter(scan, cfg)
    circ = cfg.circumference or scan.circumference
    notes: list[str] = []
    t0 = time.perf_counter()
    try:
        if cfg.method == "relief":
            work = prepare_relief(scan.height, scan.pitch, d_f, cfg.relief, cfg.preprocess,
                                  circumference=circ, expect_full=cfg.expect_full_revolution,
                                  notes=notes)
        else:
            pre = SEED_PREPROCESS if cfg.method == "seed" else cfg.preprocess
            work = prepare(scan.height, scan.pitch, d_f, pre, circumference=circ,
                           expect_full=cfg.expect_full_revolution, notes=notes)
    except UserError as exc:
        raise UserError(f"{scan.source}: {exc}") from None
    t1 = time.perf_counter()
    if cfg.method == "relief":
        pix = 0.5 * (work.pixel[0] + work.pixel[1])
        sens = cfg.sensitivity if cfg.sensitivity is not None else DEFAULT_SENSITIVITY[cfg.method]
        c, rejected, work = detect_relief(work, d_f / pix, tuple(f * d_f / pix for f in cfg.radius_range_rel),
                                          cfg, sens)
    else:
        c, rejected = _circles(work, d_f, cfg)
    t2 = time.perf_counter()
    py, px = work.pixel
    u = work.origin[0] + c[:, 1] * py
    v = work.origin[1] + c[:, 0] * px
    full = work.rows_per_revolution is not None
    keep = np.ones(len(c), bool)
    if full:
        keep &= (u >= 0) & (u < circ)
    clamps = Clamps(u=u[keep], v=v[keep], radius=c[keep, 2] * 0.5 * (py + px), metric=c[keep, 3])
    clamps = suppress_close(clamps, cfg.duplicate_distance * d_f, circumference=circ if full else None)
    t3 = time.perf_counter()
    if len(clamps) == 0:
        notes.append(f"no clamps found (d_f {d_f*1e3:.3g} mm, method {cfg.method}); "
                     "check --filament-diameter and the scan's pitch")
    return (HalfResult(clamps=clamps, working=work, full_revolution=full, rejected=rejected,
                       seconds={"preprocess": t1 - t0, "detect": t2 - t1, "suppress": t3 - t2}),
            [f"{scan.source}: {n}" for n in notes])


def detect_scan(scan: Scan, cfg: DetectConfig) -> HalfResult:
    """Steps 1-7 on one scan -> clamps in that scan's frame (warnings for reduced results)."""
    result, notes = _detect_one(scan, cfg)
    for n in notes:
        warnings.warn(n, UserWarning, stacklevel=2)
    return result


def detect_clamps(scans: list[Scan], cfg: DetectConfig, *, threads: bool = True) -> DetectionReport:
    """One or two half scans -> clamps; two are ordered by axial_offset (else as given) and stitched.

    threads: process two halves in two threads (same result, ~2x faster on two free cores).
    """
    if not 1 <= len(scans) <= 2:
        raise UserError(f"need one or two half scans, got {len(scans)}")
    if len(scans) == 2 and all(s.axial_offset is not None for s in scans):
        scans = sorted(scans, key=lambda s: s.axial_offset)
    d_f = _filament_diameter(scans[0], cfg)
    cfg_d = DetectConfig(**{**cfg.__dict__, "filament_diameter": d_f})
    if len(scans) == 2 and threads:  # numpy and OpenCV release the GIL: one half per core
        with ThreadPoolExecutor(max_workers=2) as pool:
            outs = list(pool.map(lambda s: _detect_one(s, cfg_d), scans))
    else:
        outs = [_detect_one(s, cfg_d) for s in scans]
    halves = [o[0] for o in outs]
    for n in (n for o in outs for n in o[1]):
        warnings.warn(n, UserWarning, stacklevel=2)
    circ = cfg.circumference or scans[0].circumference
    if len(scans) == 1:
        return DetectionReport(clamps=halves[0].clamps, halves=halves, stitch=None,
                               circumference=circ if halves[0].full_revolution else None,
                               filament_diameter=d_f, axial_offset=scans[0].axial_offset)
    left, right = scans
    if any(abs(a - b) > 1e-3 * max(a, b) for a, b in zip(left.pitch, right.pitch)):
        warnings.warn(f"halves have different pitches {left.pitch} / {right.pitch}", stacklevel=2)
    full = halves[0].full_revolution and halves[1].full_revolution
    expected_v = None
    if left.axial_offset is not None and right.axial_offset is not None:
        expected_v = right.axial_offset - left.axial_offset
    st = stitch_halves(halves[0].clamps, halves[1].clamps, filament_diameter=d_f,
                       left_width=left.shape[1] * left.pitch[1],
                       circumference=circ if full else None, expected_v=expected_v,
                       suppression_rel=cfg.duplicate_distance)
    return DetectionReport(clamps=st.clamps, halves=halves, stitch=st,
                           circumference=circ if full else None, filament_diameter=d_f,
                           axial_offset=left.axial_offset)

