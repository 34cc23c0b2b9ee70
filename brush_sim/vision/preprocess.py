"""Heightmap pre-processing (docs/vision.md steps 1-5), each a pure function.

Arrays are (rows, cols) = (tangential u, axial v). Heights in m, NaN = no
data. Order as in the seed: trim, trend removal ("garble" median cells,
Gaussian blur, subtract), normalize, resize to equal axes, adaptive
threshold. :func:`prepare` runs them in a cheaper but equivalent order: the
resize is a NaN-aware area average (linear), and the trend it would subtract
varies over many clamp diameters, so resizing first and removing the trend at
the working resolution changes the differential image only at the scale of a
working pixel, while the trend step then costs ~1/100 of the full-size one.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

from brush_sim.errors import UserError

__all__ = ["PreprocessConfig", "WorkingImage", "working_pixel", "trim_revolution",
           "resize_equal_axes", "garble", "background", "fill_missing", "normalize",
           "adaptive_binarize", "prepare"]


@dataclass(frozen=True, kw_only=True)
class PreprocessConfig:
    """Pre-processing options (lengths relative to the filament diameter d_f).

    pixels_per_diameter: working resolution, d_f / pixel (20: clamp radius 10 px).
    min_samples_per_diameter: fewest raw samples across d_f on the coarser axis
        before the scan is rejected (below this no detector can find a circle).
    garble_cell_rel: side of the median cells, in d_f.
    blur_sigma_cells: Gaussian blur of the garbled image, in cells.
    norm_low / norm_high: differential heights mapped to 0 and 1 [m] (seed: +-0.2 mm).
    threshold_block_rel: adaptive-threshold window side, in d_f.
    threshold_offset: subtracted from the local mean, normalized units
        (positive lowers the threshold so rough clamp tops stay whole).
    min_contrast: a clamp pixel must stand above the local minimum by this
        fraction of the typical local relief (0 disables the test).
    """

    pixels_per_diameter: float = 20.0
    min_samples_per_diameter: float = 5.0
    garble_cell_rel: float = 2.0
    blur_sigma_cells: float = 0.5
    norm_low: float = -0.2e-3
    norm_high: float = 0.2e-3
    threshold_block_rel: float = 2.5
    threshold_offset: float | None = 0.04
    min_contrast: float = 0.375


@dataclass(frozen=True, kw_only=True)
class WorkingImage:
    """Pre-processed scan at the working resolution.

    normalized: float32 (rows, cols) in [0, 1]; binary: uint8 (rows, cols), 255 = clamp.
    valid: float32 fraction of raw samples that were finite per pixel.
    pixel: (py, px) [m] working pixel size along u and v (equal within one pixel count).
    origin: (u0, v0) [m] position of pixel (0, 0)'s center in scan coordinates.
    nodata: bool (rows, cols), True where no sample lies within ~1 d_f (binary forced to 0).
    rows_per_revolution: rows covering the circumference, or None for a partial scan.
    pad_rows: rows wrapped around at top and bottom (full revolutions only).
    relief / sigma / epoxy: relief detector only (brush_sim.vision.relief): height above
        the epoxy surface [m] (smoothed), the epoxy's noise sigma in it [m], epoxy pixels (bool);
        disc_mean / sigma_disc: relief averaged over a disc of 0.35 d_f [m] and its noise sigma [m];
        height: the heights it was made from (NaN filled) [m]; sigma_px: the epoxy's pixel sigma
        of the unsmoothed relief [m]; surface: the epoxy surface [m]; edges: the relief with
        the seams between pressed clamps deepened [m] (gate, vote, rim fit); raw / raw_pitch:
        the scan's own samples (rows trimmed to one revolution) and their pitch (dy, dx) [m],
        for a look at full resolution.
    """

    normalized: np.ndarray
    binary: np.ndarray
    valid: np.ndarray
    nodata: np.ndarray
    pixel: tuple[float, float]
    origin: tuple[float, float]
    rows_per_revolution: int | None
    pad_rows: int
    relief: np.ndarray | None = None
    sigma: float | None = None
    epoxy: np.ndarray | None = None
    disc_mean: np.ndarray | None = None
    sigma_disc: float | None = None
    height: np.ndarray | None = None
    sigma_px: float | None = None
    surface: np.ndarray | None = None
    edges: np.ndarray | None = None
    raw: np.ndarray | None = None
    raw_pitch: tuple[float, float] | None = None


def _warn(message: str, notes: list[str] | None) -> None:
    """Warn, or collect the message when the caller runs us in a worker thread."""
    if notes is None:
        warnings.warn(message, UserWarning, stacklevel=3)
    else:
        notes.append(message)


def working_pixel(filament_diameter: float, pitch: tuple[float, float],
                  cfg: PreprocessConfig, *, notes: list[str] | None = None) -> float:
    """Working pixel size [m]: d_f / pixels_per_diameter, never finer than the coarser pitch."""
    coarse = max(pitch)
    samples = filament_diameter / coarse
    if samples < cfg.min_samples_per_diameter:
        raise UserError(f"pitch {pitch[0]*1e6:.3g} x {pitch[1]*1e6:.3g} um makes a clamp of "
                        f"d_f = {filament_diameter*1e3:.3g} mm only {samples:.1f} samples wide; need "
                        f">= {cfg.min_samples_per_diameter:g} (check 'pitch' [m] and --filament-diameter)")
    pixel = filament_diameter / cfg.pixels_per_diameter
    if pixel < coarse:
        _warn(f"scan pitch {coarse*1e6:.3g} um is coarser than the working pixel "
              f"{pixel*1e6:.3g} um; working at {filament_diameter/coarse:.1f} px per d_f "
              "(reduced accuracy)", notes)
        pixel = coarse
    return pixel


def trim_revolution(height: np.ndarray, dy: float, circumference: float | None, *,
                    expect_full: bool = True, notes: list[str] | None = None) -> tuple[np.ndarray, bool]:
    """Rows covering one revolution (step 1). Returns (view, is_full_revolution).

    A scan shorter than the circumference is kept whole as a partial scan (a
    warning if ``expect_full``); without a circumference the scan is partial.
    """
    if circumference is None:
        return height, False
    n = int(round(circumference / dy))
    if height.shape[0] < n:
        if expect_full:
            _warn(f"scan covers {height.shape[0]*dy*1e3:.1f} mm of the {circumference*1e3:.1f} mm "
                  "circumference (less than one revolution); treating it as a partial scan, "
                  "clamps across the seam are not joined", notes)
        return height, False
    return height[:n], True


def _block_sums(blk: np.ndarray, ky: int, kx: int) -> tuple[np.ndarray, np.ndarray]:
    """Sums of finite values and their counts over ky x kx blocks of a chunk whose shape divides."""
    valid = np.isfinite(blk)
    filled = np.where(valid, blk, np.float32(0)).astype(np.float32, copy=False)
    size = (blk.shape[1] // kx, blk.shape[0] // ky)
    # INTER_AREA with integer factors is the exact block mean; x (ky*kx) makes it a sum
    s = cv2.resize(filled, size, interpolation=cv2.INTER_AREA) * (ky * kx)
    n = cv2.resize(valid.astype(np.float32), size, interpolation=cv2.INTER_AREA) * (ky * kx)
    return s, n


def _bin_sums(height: np.ndarray, ky: int, kx: int, chunk_rows: int = 4096) -> tuple[np.ndarray, np.ndarray]:
    """Sum of finite samples and their count over ky x kx blocks, in row chunks (cache-sized).

    The last partial block row/column is summed over the samples it has.
    """
    rows, cols = height.shape
    nb_r, nb_c = -(-rows // ky), -(-cols // kx)
    sums = np.zeros((nb_r, nb_c), np.float32)
    counts = np.zeros((nb_r, nb_c), np.float32)
    step = max(chunk_rows // ky, 1) * ky
    full_r, full_c = (rows // ky) * ky, (cols // kx) * kx
    for r0 in range(0, full_r, step):
        r1 = min(r0 + step, full_r)
        b0, b1 = r0 // ky, r1 // ky
        if full_c:
            sums[b0:b1, : full_c // kx], counts[b0:b1, : full_c // kx] = _block_sums(
                height[r0:r1, :full_c], ky, kx)
        if full_c < cols:  # remaining columns: one partial block per block row
            tail = height[r0:r1, full_c:].reshape(b1 - b0, ky, cols - full_c)
            ok = np.isfinite(tail)
            sums[b0:b1, -1] = np.where(ok, tail, 0).sum((1, 2))
            counts[b0:b1, -1] = ok.sum((1, 2))
    if full_r < rows:  # remaining rows: one partial block row
        tail = height[full_r:]
        ok = np.isfinite(tail)
        vals = np.where(ok, tail, 0)
        idx = np.arange(cols) // kx
        sums[-1] = np.bincount(idx, vals.sum(0), nb_c)
        counts[-1] = np.bincount(idx, ok.sum(0), nb_c)
    return sums, counts


def resize_equal_axes(height: np.ndarray, pitch: tuple[float, float],
                      pixel: float) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """NaN-aware area average onto square pixels of side ~``pixel`` (step 4).

    Exact integer block sums first (chunked, no full-size temporaries), then an
    area resize of the sums and counts to the final size. The last partial
    blocks are padded with no-data, so the image spans up to one block more
    than the scan. Returns (image
    float32 [m], NaN where < 20 % of samples were valid; valid fraction
    float32; (py, px) actual pixel sizes [m]).
    """
    dy, dx = pitch
    rows = max(int(round(height.shape[0] * dy / pixel)), 1)
    cols = max(int(round(height.shape[1] * dx / pixel)), 1)
    ky = max(int(pixel // dy), 1)
    kx = max(int(pixel // dx), 1)
    sums, counts = _bin_sums(height, ky, kx)
    size = (cols, rows)
    total = cv2.resize(sums, size, interpolation=cv2.INTER_AREA)
    n = cv2.resize(counts, size, interpolation=cv2.INTER_AREA)
    frac = np.clip(n / (ky * kx), 0.0, 1.0).astype(np.float32)
    with np.errstate(invalid="ignore", divide="ignore"):
        img = np.where(frac >= 0.2, total / np.maximum(n, 1e-6), np.nan).astype(np.float32)
    # the padded last blocks widen the span by < 1 block; the pixel size follows it exactly
    return img, frac, (sums.shape[0] * ky * dy / rows, sums.shape[1] * kx * dx / cols)


def garble(image: np.ndarray, cell: int) -> np.ndarray:
    """Median over square cells of ``cell`` px (NaN-aware) -> (ceil(rows/cell), ceil(cols/cell))."""
    r, c = image.shape
    R, C = -(-r // cell), -(-c // cell)
    padded = np.full((R * cell, C * cell), np.nan, dtype=np.float32)
    padded[:r, :c] = image
    blocks = padded.reshape(R, cell, C, cell).transpose(0, 2, 1, 3).reshape(R * C, cell * cell)
    out = np.full(R * C, np.nan, dtype=np.float32)
    has = np.isfinite(blocks).any(axis=1)  # all-NaN cells stay NaN (no warning: threads share filters)
    out[has] = np.nanmedian(blocks[has], axis=1)
    return out.reshape(R, C)


def _nan_gaussian(image: np.ndarray, sigma: float, mode: str = "nearest") -> np.ndarray:
    """Gaussian blur that ignores NaN (normalized convolution); NaN only where no data nearby."""
    valid = np.isfinite(image).astype(np.float32)
    num = ndimage.gaussian_filter(np.where(valid > 0, image, 0).astype(np.float32), sigma, mode=mode)
    den = ndimage.gaussian_filter(valid, sigma, mode=mode)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 1e-3, num / den, np.nan).astype(np.float32)


def background(image: np.ndarray, cell: int, blur_sigma_cells: float, *, wrap: bool = False) -> np.ndarray:
    """Trend image (step 2): garble, blur, upsample to the image shape [m]."""
    g = garble(image, cell)
    mode = "wrap" if wrap else "nearest"
    for _ in range(4):  # fill cells without data from their neighbours
        if not np.isnan(g).any():
            break
        g = np.where(np.isnan(g), _nan_gaussian(g, max(blur_sigma_cells, 1.0), mode), g)
    g = np.where(np.isnan(g), np.nanmedian(g) if np.isfinite(g).any() else 0.0, g)
    g = ndimage.gaussian_filter(g, blur_sigma_cells, mode=mode) if blur_sigma_cells > 0 else g
    R, C = g.shape
    up = cv2.resize(g.astype(np.float32), (C * cell, R * cell), interpolation=cv2.INTER_LINEAR)
    return up[: image.shape[0], : image.shape[1]]


def fill_missing(diff: np.ndarray, sigma_px: float, max_gap_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Fill NaN in a differential image from nearby data (normalized Gaussian, ``sigma_px``).

    Returns (filled image [m], nodata mask). Pixels farther than ``max_gap_px``
    from any sample (e.g. beyond the brush faces) are nodata and set to 0.
    """
    missing = np.isnan(diff)
    if not missing.any():
        return diff, np.zeros(diff.shape, dtype=bool)
    dist = cv2.distanceTransform(missing.astype(np.uint8), cv2.DIST_L2, 5)
    nodata = dist > max_gap_px
    filled = np.where(missing, _nan_gaussian(diff, sigma_px), diff)
    nodata |= np.isnan(filled)
    filled[nodata] = 0.0
    return filled.astype(np.float32), nodata


def normalize(diff: np.ndarray, low: float, high: float) -> np.ndarray:
    """Map differential heights [m] linearly so low -> 0 and high -> 1, clipped (step 3)."""
    if not high > low:
        raise UserError(f"normalization range must have high > low, got [{low}, {high}] m")
    return np.clip((diff - low) / (high - low), 0.0, 1.0).astype(np.float32)


def adaptive_binarize(norm: np.ndarray, block_px: int, offset: float | None, *,
                      min_contrast: float = 0.375, nodata: np.ndarray | None = None) -> np.ndarray:
    """Adaptive threshold (step 5): 255 = clamp, uint8 (rows, cols).

    A pixel is a clamp where it is brighter than its Gaussian local mean minus
    ``offset`` (normalized units) and, Bernsen-style, stands above the local
    minimum (window ``block_px``) by ``min_contrast`` x the typical local
    relief; the second test keeps clamp-free epoxy from thresholding its own
    noise.
    """
    block = max(3, int(block_px) | 1)
    if offset is None:
        binary = np.full(norm.shape, 255, np.uint8)
    else:
        u8 = np.round(norm * 255).astype(np.uint8)
        binary = cv2.adaptiveThreshold(u8, 255, cv2.ADAPTIVE_THRESH_GAUSSIAN_C, cv2.THRESH_BINARY,
                                       block, offset * 255.0)
    if min_contrast > 0:
        smooth = cv2.GaussianBlur(norm, (5, 5), 1.0)
        kernel = np.ones((block, block), np.uint8)
        lo = cv2.erode(smooth, kernel)
        span = cv2.dilate(smooth, kernel) - lo
        ok = ~nodata if nodata is not None else np.ones(norm.shape, bool)
        relief = float(np.median(span[ok])) if ok.any() else 0.0
        binary[(smooth - lo) < min_contrast * relief] = 0
    if nodata is not None:
        binary[nodata] = 0
    return binary


def prepare(height: np.ndarray, pitch: tuple[float, float], filament_diameter: float,
            cfg: PreprocessConfig, *, circumference: float | None = None,
            expect_full: bool = True, notes: list[str] | None = None) -> WorkingImage:
    """Steps 1-5 for one scan: raw heights [m] -> normalized and binary working images.

    notes: if a list, warnings are appended to it instead of raised (worker threads).
    """
    pixel = working_pixel(filament_diameter, pitch, cfg, notes=notes)
    trimmed, full = trim_revolution(height, pitch[0], circumference, expect_full=expect_full,
                                    notes=notes)
    img, frac, (py, px) = resize_equal_axes(trimmed, pitch, pixel)
    if not np.isfinite(img).any():
        raise UserError("scan has no valid height samples (all NaN); nothing to detect")
    missing = float(np.isnan(img).mean())
    if missing > 0.5:
        _warn(f"{missing:.0%} of the scan has no data; detections cover the rest only", notes)
    d_px = filament_diameter / max(py, px)
    cell = max(int(round(cfg.garble_cell_rel * d_px)), 2)
    diff = img - background(img, cell, cfg.blur_sigma_cells, wrap=full)
    relief = np.nanpercentile(diff, 99) - np.nanpercentile(diff, 1)
    if not relief > 2e-6:
        raise UserError(f"scan is flat after trend removal (1-99 % height range {relief*1e6:.3g} um); "
                        "clamps must stand proud of the body by at least a few um")
    diff, nodata = fill_missing(diff, 0.3 * d_px, 0.25 * d_px)
    norm = normalize(diff, cfg.norm_low, cfg.norm_high)
    pad = int(math.ceil(1.0 * d_px)) if full else 0
    if pad:
        norm = np.pad(norm, ((pad, pad), (0, 0)), mode="wrap")
        nodata = np.pad(nodata, ((pad, pad), (0, 0)), mode="wrap")
        frac = np.pad(frac, ((pad, pad), (0, 0)), mode="wrap")
    binary = adaptive_binarize(norm, int(round(cfg.threshold_block_rel * d_px)), cfg.threshold_offset,
                               min_contrast=cfg.min_contrast, nodata=nodata)
    # origin: area pixel i averages raw rows [i s, (i+1) s); raw row j sits at u = j dy
    origin = (0.5 * py - 0.5 * pitch[0] - pad * py, 0.5 * px - 0.5 * pitch[1])
    return WorkingImage(normalized=norm, binary=binary, valid=frac, nodata=nodata,
                        pixel=(py, px), origin=origin,
                        rows_per_revolution=img.shape[0] if full else None, pad_rows=pad)
