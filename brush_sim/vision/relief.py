"""The `relief` detector (docs/vision.md, "The relief detector"): epoxy surface, relief and
seam images, candidates, rim fit, height + edge evidence, a pass for low clamps.

Pixel units at the working resolution unless a name says otherwise; images are
(rows, cols) = (u, v). Heights in m.

- :func:`epoxy_surface`: the body surface *between* the clamps, a graduated robust fit
  (local quadratic of the epoxy pixels, the threshold halving down to 2.5 pixel sigmas;
  pixels near the local minimum stay epoxy; low clamps leave it by their disc-vs-annulus
  contrast, :func:`disc_contrast`). Clamp tops that do not follow the body's trend leave
  this surface alone.
- :func:`relief_images`: relief (height above the surface), the seams between pressed
  clamps (black-hat) deepened into the ``edges`` image, the gate relative to the local
  relief (:func:`relative_binarize`) and the relative image the Hough votes on.
- :func:`disc_peaks`, :func:`distance_peaks`: extra candidates, for clamps a few
  sigma proud and for touching clamps merged in the binary image.
- :func:`rim_fit`: every candidate's center and radius from its own rim (the largest
  inward step along 48 rays, a robust circle fit), so seams, chips and the buried side of
  a sunk clamp drop out.
- :func:`candidate_evidence`: per circle, the height contrast (inner disc against
  the epoxy ring around it, in noise sigmas) and the edge support (fraction of
  all 48 directions with an inward slope of at least a quarter of the contrast
  per edge width). Directions outside the image or without data give no
  support, so a disc cut by the border needs the same evidence as a whole one.
- :func:`low_clamp_pass`: clamps too low for their rim, from the matched contrast outside
  the clamps found.
- :func:`residual_pass`: low clamps beside taller ones, on the relief less a model of the
  clamps found (:func:`clamp_model`: tops, footprints and skirts).
- :func:`detect_relief`: the steps in order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
from scipy import ndimage

__all__ = ["ReliefConfig", "clamp_model", "residual_pass", "fill_nearest", "lower_side_sigma", "epoxy_surface", "relative_binarize",
           "Evidence", "candidate_evidence", "disc_contrast", "rim_fit", "RimFit", "prepare_relief",
           "relief_images", "low_clamp_pass", "detect_relief", "disc_fraction"]


@dataclass(frozen=True, kw_only=True)
class ReliefConfig:
    """Options of the relief detector (lengths in d_f unless stated; docs/vision.md).

    Epoxy surface (:func:`epoxy_surface`):
    opening_radius_rel: radius of the disc of the grey opening (lower envelope, first guess).
    fit_sigma_rel / fit_sigma_wide_rel: Gaussian of the epoxy fit, and the wider one used
        where a cluster of clamps leaves little epoxy nearby.
    initial_fraction: first epoxy pixels: below this share of the way from the envelope's
        mode to the 90th percentile of the residual.
    epoxy_k: the threshold halves each fit down to this many pixel sigmas.
    fit_iterations / refit_iterations: fits of the first surface / of the refit with the
        candidates' discs excluded (which starts from the first surface).
    low_clamp_k: contrast maxima (:func:`disc_contrast`) this many contrast sigmas up take a
        disc of exclude_radius_rel out of the epoxy (0 disables); the disc is disc_radius_rel,
        the annulus annulus_rel; contrast_noise_factor: the contrast sigma over white noise.
    local_low_rel / local_low_k: pixels within local_low_k pixel sigmas of the residual's
        minimum over a disc of local_low_rel stay epoxy.
    Images (:func:`relief_images`):
    smooth_px: Gaussian smoothing of the relief image [px] before gating and evidence.
    seam_gain / seam_radius_rel / seam_floor_k: the black-hat (disc of seam_radius_rel) of the
        relief above seam_floor_k pixel sigmas, times seam_gain, is taken off the relief for the
        gate, the vote, the rim fit and the rim support (0 disables).
    top_radius_rel: radius of the grey dilation that gives the local top level.
    top_fraction: a clamp pixel stands above this fraction of the local top.
    floor_k: and above this many noise sigmas.
    Candidates and evidence (:func:`detect_relief`):
    gray_hough: the Hough votes on the relative relief (relief / local top, 0-1), where the
        seams between pressed clamps show, instead of the binary image.
    disc_radius_rel / peak_k: the disc average (matched filter) and the height, in its own noise
        sigmas, of its maxima that become extra candidates (low clamps the binary image loses).
    merge_rel: candidates closer than this x d_f are merged (the strongest vote), before and
        after the rim fit.
    refit / refit_min_rays: refit the epoxy surface with the discs of candidates whose rim fit
        has this many rays out.
    min_contrast_sigma: a candidate's inner disc must stand this many sigmas above its ring.
    min_contrast: and at least this much [m] (sub-micrometre steps are not clamps).
    min_disc_sigma: a candidate's disc average must stand this many disc-noise sigmas above
        its ring (either this or min_contrast_sigma suffices as height evidence).
    epoxy_ring: the ring's level is the epoxy between the neighbours where that is lower.
    ring_surface_floor: the ring's level is at most the epoxy surface's (relief 0): where
        neighbours cover the ring, or a clamp is sunk into a slope whose uphill ring stands
        tall, the height is not measured from the taller neighbours.
    rim_accept_snr / rim_accept_rays: or the median rim step stands this many noise sigmas
        up on this many rays (3x the sigmas on half the rays).
    min_edge_support: fraction of 48 directions with an inward edge (border ones count as none).
    pressed_support / pressed_z: or this fraction for a candidate with a strong rim of its own
        (rim_accept_rays rays at 2 x rim_accept_snr) and a contrast of pressed_z sigmas: a
        pressed clamp whose seams take the other directions (0 disables).
    rim_snr_min: a candidate whose rim steps stand fewer noise sigmas up goes to the low pass.
    suppression_rel: of accepted centers closer than this x d_f keep the one with more rim
        (edge support x log contrast x (rim rays / 48) ** rim_power: of two circles on one
        clamp, the one whose rim agrees with more rays); pressed_rel / pressed_rays: from pressed_rel on, two that
        each have a rim of pressed_rays rays both stay; seam_split / seam_min_sigma /
        seam_beyond_rel: so do two from seam_beyond_rel on whose lower top stands
        seam_min_sigma noise sigmas up and between which the scan at full resolution shows a
        groove of seam_split x that top (:func:`seam_depth`; 0 disables).
    duplicate_rel: the halves and the wrapped seam merge clamps closer than this.
    Low clamps (:func:`low_clamp_pass`):
    low_pass: run it; low_disc_rel / low_annulus_rel: its contrast's disc and annulus;
    low_k: contrast sigmas of a maximum; low_sectors: sectors (of 6) with a rim step;
    low_k_short: the contrast sigmas for one sector fewer; low_locate / low_locate_rel /
    low_search_rel: place it by the least-squares disc of that radius within that distance;
    low_locate_edge: if > 0, place it instead by the contrast of a disc of low_locate_rel - 0.05
        against the ring from low_locate_rel + 0.05 to low_locate_rel + low_locate_edge (the
        rim's step: a neighbour's skirt beside the ring does not pull it);
    low_min_rel: a low clamp lies at least this far from the clamps found (the touching limit:
        pressed clamps are 0.8 d_f apart; nearer, it is a gap between them);
    low_first_share: and its contrast on the relief of the first epoxy surface (before the
        refit) is at least this share of its contrast on the final one (0 disables): a gap
        ringed by tall clamps, into which the refit sank, shows none there;
    low_from_deferred: the candidates whose rim was too weak start there too;
    low_data_coverage: share of the disc that must lie on data.
    Residual pass (:func:`residual_pass`):
    residual_pass: run it after the low pass; residual_k: sigmas (:func:`contrast_sigma` of the
    low pass's disc and annulus) of the residual's matched contrast a maximum needs;
    residual_margin_rel: the found clamps' discs, widened by this, take no part;
    residual_sectors: sectors (of 6) with a rim step on the residual (0: no profile test);
    residual_protrude / residual_lobe_min: pixels whose residual stands above this share of the
        found clamps' level within 0.35 d_f and above residual_lobe_min [m] (a stub's parts
        beyond its fitted circle) take no part (0 disables);
    residual_min_rel: a clamp of this pass lies at least this far from the clamps found;
    residual_annulus_min: share of its annulus that must be left (in a cluster the found
        discs cover most of it);
    residual_first_share: its contrast on the first surface's relief is at least this share
        of that on the final one (0 disables);
    residual_rounds: model, subtract and search this many times (the clamps found join the model).
    """

    opening_radius_rel: float = 0.75
    fit_sigma_rel: float = 0.5
    fit_sigma_wide_rel: float = 1.2
    initial_fraction: float = 0.3
    epoxy_k: float = 2.5
    fit_iterations: int = 3
    refit_iterations: int = 2
    low_clamp_k: float = 8.0
    annulus_rel: tuple[float, float] = (0.55, 0.8)
    contrast_noise_factor: float = 1.5
    exclude_radius_rel: float = 0.62
    local_low_rel: float = 0.5
    local_low_k: float = 3.5
    seam_gain: float = 2.0
    seam_radius_rel: float = 0.1
    seam_floor_k: float = 3.0
    smooth_px: float = 1.5
    top_radius_rel: float = 0.3
    top_fraction: float = 0.5
    floor_k: float = 3.0
    min_contrast_sigma: float = 5.0
    min_contrast: float = 1.5e-6
    min_edge_support: float = 0.4
    disc_radius_rel: float = 0.35
    peak_k: float = 6.0
    min_disc_sigma: float = 8.0
    suppression_rel: float = 0.7
    pressed_rel: float = 0.6
    pressed_rays: int = 20
    pressed_support: float = 0.3
    pressed_z: float = 20.0
    seam_split: float = 0.2
    seam_min_sigma: float = 30.0
    seam_beyond_rel: float = 0.6
    duplicate_rel: float = 0.5
    merge_rel: float = 0.15
    gray_hough: bool = True
    refit: bool = True
    refit_min_rays: int = 12
    rim_snr_min: float = 4.0
    rim_accept_snr: float = 6.0
    rim_accept_rays: int = 16
    low_pass: bool = True
    epoxy_ring: bool = True
    ring_surface_floor: bool = True
    low_disc_rel: float = 0.42
    low_annulus_rel: tuple[float, float] = (0.58, 0.8)
    low_k: float = 6.0
    low_sectors: int = 4
    low_k_short: float = 10.0
    low_locate: bool = True
    low_locate_rel: float = 0.5
    low_locate_edge: float = 0.25
    low_search_rel: float = 0.25
    low_from_deferred: bool = True
    low_data_coverage: float = 0.97
    low_min_rel: float = 0.8
    rim_power: float = 2.0
    low_first_share: float = 0.3
    residual_pass: bool = True
    residual_k: float = 12.0
    residual_margin_rel: float = 0.1
    residual_rounds: int = 2
    residual_sectors: int = 3
    residual_protrude: float = 0.15
    residual_lobe_min: float = 15e-6
    residual_first_share: float = 0.6
    residual_min_rel: float = 0.9
    residual_annulus_min: float = 0.1


def disc_fraction(mask: np.ndarray, circles: np.ndarray, inner: float = 0.95) -> np.ndarray:
    """Fraction of points on each circle's disc (radius x ``inner``) where mask is set (outside: unset)."""
    if len(circles) == 0:
        return np.zeros(0)
    t = np.linspace(0, 2 * math.pi, 16, endpoint=False)
    f = inner * np.array([0.0, 0.3, 0.55, 0.8, 1.0])
    ring_x = (f[:, None] * np.cos(t)[None, :]).ravel()
    ring_y = (f[:, None] * np.sin(t)[None, :]).ravel()
    x = circles[:, 0:1] + circles[:, 2:3] * ring_x[None, :]
    y = circles[:, 1:2] + circles[:, 2:3] * ring_y[None, :]
    ix, iy = np.rint(x).astype(np.int64), np.rint(y).astype(np.int64)
    inside = (ix >= 0) & (ix < mask.shape[1]) & (iy >= 0) & (iy < mask.shape[0])
    ok = np.zeros(ix.shape, bool)
    ok[inside] = mask[iy[inside], ix[inside]]
    return ok.sum(1) / ix.shape[1]  # beyond the image counts as unset: border discs get no credit


def fill_nearest(image: np.ndarray) -> np.ndarray:
    """NaN pixels take the value of the nearest finite one (float32)."""
    missing = ~np.isfinite(image)
    if not missing.any():
        return image.astype(np.float32, copy=False)
    idx = ndimage.distance_transform_edt(missing, return_distances=False, return_indices=True)
    return image[tuple(idx)].astype(np.float32)


def lower_side_sigma(values: np.ndarray, bins: int = 512) -> tuple[float, float]:
    """(mode, sigma) of a sample whose outliers are all on the high side (epoxy + clamps).

    The mode is the peak of a smoothed histogram around the median; sigma is
    1.4826 x the median distance below the mode of the values below it.
    """
    v = values[np.isfinite(values)]
    if v.size < 10:
        return 0.0, 1e-6
    lo, hi = np.percentile(v, [0.5, 99.5])
    if not hi > lo:
        return float(lo), 1e-9
    hist, edges = np.histogram(v, bins=bins, range=(lo, hi))
    hist = ndimage.gaussian_filter1d(hist.astype(np.float64), 2.0)
    k = int(np.argmax(hist))
    mode = 0.5 * (edges[k] + edges[k + 1])
    below = mode - v[v < mode]
    sigma = 1.4826 * float(np.median(below)) if below.size > 10 else float(np.std(v))
    return float(mode), max(sigma, 1e-9)


def _disc(radius_px: float) -> np.ndarray:
    k = max(int(round(radius_px)), 1)
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))


def _quadratic_fit(values: np.ndarray, weight: np.ndarray, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    """Local quadratic fit (normalized convolution of order 2, Gaussian ``sigma`` [px]) of the
    weighted pixels -> (fitted value at every pixel, Gaussian-mean weight there, 0-1).

    A Gaussian-weighted least-squares quadratic in (dx, dy) around each pixel, from 15
    moment images and 6 right-hand sides (separable filters), so a curved epoxy surface
    (the crest of a 4 mm trend) is followed where a plain Gaussian average would cut it.
    """
    half = int(math.ceil(3 * sigma))
    d = np.arange(-half, half + 1, dtype=np.float64) / sigma  # offsets in sigma
    g = np.exp(-0.5 * d * d)
    kern = [(g * d ** a).astype(np.float32) for a in range(5)]

    def filt(img, a, b):  # sum_q img(q) g(q - p) dx^a dy^b, (dx, dy) = (q - p) / sigma
        return cv2.sepFilter2D(img, cv2.CV_32F, kern[a], kern[b], anchor=(-1, -1),
                               borderType=cv2.BORDER_REFLECT)

    basis = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]  # 1, x, y, x^2, xy, y^2
    offset = float(np.median(values))
    scale = float(np.max(np.abs(values - offset))) or 1.0
    w = weight.astype(np.float32)
    wf = ((values - offset) / scale).astype(np.float32) * w
    moments = {}
    for ai, bi in basis:
        for aj, bj in basis:
            key = (ai + aj, bi + bj)
            if key not in moments:
                moments[key] = filt(w, *key)
    keys = list(moments)
    table = np.array([[keys.index((ai + aj, bi + bj)) for aj, bj in basis] for ai, bi in basis])
    stack = np.stack([moments[k] for k in keys], axis=-1).astype(np.float64)
    A = stack[..., table]  # (rows, cols, 6, 6) in one gather
    rhs = np.stack([filt(wf, a, b) for a, b in basis], axis=-1).astype(np.float64)
    den = stack[..., keys.index((0, 0))]
    A[..., np.arange(6), np.arange(6)] += (1e-3 * np.maximum(den, 1e-6))[..., None]
    coef = np.linalg.solve(A, rhs[..., None])[..., 0, 0]
    return (coef * scale + offset).astype(np.float32), (den / float(g.sum() ** 2)).astype(np.float32)


def _pool(image: np.ndarray, k: int, how: str = "mean") -> np.ndarray:
    """k x k block mean (or min) of an image padded at its edges to a multiple of k."""
    r, c = image.shape
    pr, pc = -(-r // k) * k, -(-c // k) * k
    pad = np.pad(image, ((0, pr - r), (0, pc - c)), mode="edge")
    blocks = pad.reshape(pr // k, k, pc // k, k)
    return blocks.min(axis=(1, 3)) if how == "min" else blocks.mean(axis=(1, 3), dtype=np.float32)


def _upsample(small: np.ndarray, k: int, shape: tuple[int, int]) -> np.ndarray:
    """Bilinear upsampling of a k x k pooled image back onto ``shape`` (block centers aligned)."""
    R, C = small.shape
    return cv2.resize(small.astype(np.float32), (C * k, R * k),
                      interpolation=cv2.INTER_LINEAR)[: shape[0], : shape[1]]


def _masked_fit(img: np.ndarray, mask: np.ndarray, sigma_px: float, k: int) -> tuple[np.ndarray, np.ndarray]:
    """Quadratic fit of the masked pixels on a k x k pooled grid (mean of the masked pixels
    per block, weighted by their share) -> (fit, weight share) at full resolution."""
    m = mask.astype(np.float32)
    w = _pool(m, k)
    v = _pool(img * m, k) / np.maximum(w, 1e-6)
    fit, den = _quadratic_fit(v, w, sigma_px / k)
    return _upsample(fit, k, img.shape), _upsample(den, k, img.shape)


def _negative_sigma(values: np.ndarray, mask: np.ndarray) -> float | None:
    """Robust sigma from the values below 0 of the masked pixels (half-normal: median |r| =
    0.6745 sigma); clamps only push values up, so the lower side is the epoxy's own scatter."""
    neg = values[mask & (values < 0)]
    return float(np.median(-neg)) / 0.6745 if neg.size > 100 else None


def _annulus(r_in: float, r_out: float) -> np.ndarray:
    """uint8 annulus kernel of radii r_in..r_out [px], on the grid of :func:`_disc` (r_out)."""
    big = _disc(r_out)
    small = _disc(r_in)
    o = (big.shape[0] - small.shape[0]) // 2
    out = big.copy()
    out[o:o + small.shape[0], o:o + small.shape[1]] -= small
    return out


def disc_contrast(resid: np.ndarray, weight: np.ndarray, d_px: float,
                  cfg: ReliefConfig, *,
                  annulus_weight: np.ndarray | None = None,
                  annulus_min: float = 0.2) -> tuple[np.ndarray, np.ndarray]:
    """Matched disc-vs-annulus contrast of a residual image [m] over the weighted pixels.

    Mean over a disc of ``disc_radius_rel`` d_f minus the mean over the annulus
    ``annulus_rel`` (both normalized convolutions: pixels of weight 0, e.g. tall clamps
    or no data, take no part), so a clamp a few um proud shows whatever smooth bias the
    surface below it has. Returns (contrast [m], valid: enough weight in both: 0.3 of the
    disc and ``annulus_min`` of the annulus, or 0.05 of it over ``annulus_weight``).
    """
    kd = _disc(cfg.disc_radius_rel * d_px).astype(np.float32)
    ka = _annulus(cfg.annulus_rel[0] * d_px, cfg.annulus_rel[1] * d_px).astype(np.float32)

    def conv(a, k):
        return cv2.filter2D(a, cv2.CV_32F, k, borderType=cv2.BORDER_REFLECT)

    rw = resid * weight
    dn, dd = conv(rw, kd), conv(weight, kd)
    an, ad = conv(rw, ka), conv(weight, ka)
    ann = an / np.maximum(ad, 1e-9)
    valid = (dd > 0.3 * kd.sum()) & (ad > annulus_min * ka.sum())
    if annulus_weight is not None:  # the annulus over these pixels only
        an, ad = conv(resid * annulus_weight, ka), conv(annulus_weight, ka)
        ann = an / np.maximum(ad, 1e-9)
        valid = (dd > 0.3 * kd.sum()) & (ad > 0.05 * ka.sum())
    c = np.where(valid, dn / np.maximum(dd, 1e-9) - ann, 0.0)
    return c.astype(np.float32), valid


def contrast_sigma(sigma_px: float, d_px: float, cfg: ReliefConfig) -> float:
    """Noise sigma of :func:`disc_contrast` [m] from the pixel sigma: white noise over the
    disc and annulus pixel counts, x ``contrast_noise_factor`` for the roughness's
    correlation over neighbouring pixels (measured on clamp-free renders, docs/vision.md)."""
    nd = float(_disc(cfg.disc_radius_rel * d_px).sum())
    na = float(_annulus(cfg.annulus_rel[0] * d_px, cfg.annulus_rel[1] * d_px).sum())
    return cfg.contrast_noise_factor * sigma_px * math.sqrt(1.0 / nd + 1.0 / max(na, 1.0))


def contrast_peaks(contrast: np.ndarray, threshold: float, d_px: float,
                   valid: np.ndarray | None = None) -> np.ndarray:
    """Local maxima (window 0.5 d_f) of a contrast image above ``threshold`` -> (N, 2) (x, y) [px]."""
    size = max(int(round(0.5 * d_px)) | 1, 3)
    peak = (contrast == ndimage.maximum_filter(contrast, size=size)) & (contrast > threshold)
    if valid is not None:
        peak &= valid
    y, x = np.nonzero(peak)
    return np.column_stack([x, y]).astype(np.float64)


def cover_discs(shape: tuple[int, int], centers: np.ndarray, radius_px: float | np.ndarray) -> np.ndarray:
    """bool image, True inside discs of ``radius_px`` around ``centers`` (N, >=2) (x, y) [px]."""
    cover = np.zeros(shape, np.uint8)
    radii = np.broadcast_to(np.asarray(radius_px, float), (len(centers),))
    for (x, y), r in zip(centers[:, :2], radii):
        cv2.circle(cover, (int(round(x)), int(round(y))), max(int(round(r)), 1), 1, -1)
    return cover > 0


def _epoxy_fit(img: np.ndarray, mask: np.ndarray, d_px: float, cfg: ReliefConfig) -> np.ndarray:
    """Quadratic fit of the masked pixels, near (fit_sigma_rel) where they are dense enough,
    blended into the wide one (fit_sigma_wide_rel) where a cluster leaves little epoxy."""
    k_near = max(1, int(round(cfg.fit_sigma_rel * d_px / 3)))   # ~3 coarse px per sigma
    k_wide = max(1, int(round(cfg.fit_sigma_wide_rel * d_px / 3)))
    near, den = _masked_fit(img, mask, cfg.fit_sigma_rel * d_px, k_near)
    wide, _ = _masked_fit(img, mask, cfg.fit_sigma_wide_rel * d_px, k_wide)
    blend = np.clip(den / 0.15, 0.0, 1.0)
    return (blend * near + (1 - blend) * wide).astype(np.float32)


def epoxy_surface(image: np.ndarray, d_px: float, cfg: ReliefConfig, *,
                  nodata: np.ndarray | None = None,
                  exclude: np.ndarray | None = None,
                  initial: tuple[np.ndarray, np.ndarray, float] | None = None
                  ) -> tuple[np.ndarray, np.ndarray, float]:
    """Epoxy surface under a working image [m] -> (surface, epoxy mask, pixel sigma [m]).

    image: float32 heights, NaN-free (see :func:`fill_nearest`); nodata pixels are
    not epoxy evidence; ``exclude`` (bool) marks pixels known to be clamp (the discs of
    detected clamps) that never count as epoxy.

    1. A grey opening with a disc wider than a clamp gives a lower envelope; its
       residual's histogram mode is the epoxy level, and the first epoxy pixels are
       those below ``initial_fraction`` of the way to the 90th percentile (clamp tops).
    2. Local quadratic fit of the epoxy pixels; the pixel sigma from the residuals below
       the fit (epoxy scatters both ways, clamps only upwards); the threshold halves each
       time down to ``epoxy_k`` sigma, and tall pixels (above it, dilated by 0.1 d_f:
       their edges) leave the epoxy.
    3. A low clamp hides in the pixel noise but not in its disc-vs-annulus contrast over
       the non-tall pixels (:func:`disc_contrast`): maxima standing ``low_clamp_k``
       contrast sigmas up take a disc of ``exclude_radius_rel`` d_f out of the epoxy, so
       the fit does not rise into clamps a few um proud.
    Steps 2-3 run ``fit_iterations`` times; the last fit is returned. ``initial`` (surface,
    mask, sigma of an earlier call) replaces step 1 and the first fit, and steps 3-2 then
    run ``refit_iterations`` times (a refit with clamp discs excluded).
    """
    img = cv2.medianBlur(image.astype(np.float32), 3)  # spikes must not make the envelope
    ok = np.ones(img.shape, bool) if nodata is None else ~nodata
    if exclude is not None:
        ok_fit = ok & ~exclude
    else:
        ok_fit = ok
    if initial is None:
        # lower envelope on a 2x min-pooled image (16x cheaper; the disc is ~0.4 d_f there)
        kern = _disc(cfg.opening_radius_rel * d_px / 2)
        env = cv2.dilate(cv2.erode(_pool(img, 2, "min"), kern, borderType=cv2.BORDER_REFLECT),
                         kern, borderType=cv2.BORDER_REFLECT)
        surface = _upsample(env, 2, img.shape)
        step = max(1, int(ok.sum()) // 400_000)
        raw = img - surface
        sample = raw[ok][::step]
        mode, sigma = lower_side_sigma(sample)
        top = float(np.percentile(sample, 90)) if sample.size else mode
        thr = mode + cfg.initial_fraction * max(top - mode, 0.0)
        mask = ok_fit & (raw < thr)
        rounds = cfg.fit_iterations
    else:
        surface, mask, sigma = initial
        thr = cfg.epoxy_k * sigma
        mask = mask & ok_fit
        rounds = cfg.refit_iterations
    dil = _disc(0.1 * d_px)
    low_kern = _disc(cfg.local_low_rel * d_px) if cfg.local_low_k > 0 else None
    for it in range(rounds):
        if initial is None or it:
            surface = _epoxy_fit(img, mask, d_px, cfg)
        raw = img - surface
        sigma = _negative_sigma(raw, mask) or sigma
        thr = max(cfg.epoxy_k * sigma, 0.5 * thr)
        above = raw > thr
        lowest = None
        if low_kern is not None:
            # where the fit went astray (a stretch without epoxy pixels, a sharp trend) the
            # epoxy is still the lowest thing around: pixels near the local minimum of the
            # residual stay epoxy however far they are from the fit, also inside the discs
            # of candidates (some lie on the gaps between clamps)
            lowest = raw - cv2.erode(raw, low_kern) <= cfg.local_low_k * sigma
            above &= ~lowest
        tall = cv2.dilate(above.astype(np.uint8), dil) > 0
        mask = ok_fit & ~tall
        if exclude is not None and lowest is not None:
            mask |= ok & ~tall & lowest
        if cfg.low_clamp_k > 0:
            # on a 2x mean-pooled image (4x cheaper; a clamp is 10 px across there): the
            # pooled sigma halves and the pixel counts quarter, so the contrast sigma holds
            c, valid = disc_contrast(_pool(raw, 2), _pool(mask.astype(np.float32), 2), d_px / 2, cfg)
            peaks = contrast_peaks(c, cfg.low_clamp_k * contrast_sigma(sigma / 2, d_px / 2, cfg),
                                   d_px / 2, valid)
            if len(peaks):
                mask &= ~cover_discs(img.shape, 2 * peaks + 0.5, cfg.exclude_radius_rel * d_px)
    surface = _epoxy_fit(img, mask, d_px, cfg)
    sigma = _negative_sigma(img - surface, mask) or sigma
    return surface, mask, sigma


def disc_average(image: np.ndarray, radius_px: float) -> np.ndarray:
    """Mean over a disc of ``radius_px`` around every pixel (a matched filter for a clamp's top)."""
    k = _disc(radius_px).astype(np.float32)
    return cv2.filter2D(image, cv2.CV_32F, k / k.sum(), borderType=cv2.BORDER_REFLECT)


def disc_peaks(disc_mean: np.ndarray, sigma_disc: float, d_px: float, cfg: ReliefConfig, *,
               nodata: np.ndarray | None = None) -> np.ndarray:
    """Candidates the binary image cannot show (clamps a few sigma proud): local maxima of the
    disc average over 0.7 d_f that stand ``peak_k`` disc-noise sigmas up -> (N, 4) (x, y, r, 0)."""
    size = max(int(round(0.7 * d_px)) | 1, 3)
    peak = (disc_mean == ndimage.maximum_filter(disc_mean, size=size)) \
        & (disc_mean > cfg.peak_k * sigma_disc)
    if nodata is not None:
        peak &= ~nodata
    y, x = np.nonzero(peak)
    return np.column_stack([x, y, np.full(x.size, 0.5 * d_px), np.zeros(x.size)]).astype(np.float64)


def distance_peaks(binary: np.ndarray, d_px: float, min_rel: float = 0.3) -> np.ndarray:
    """Candidates for touching clamps: maxima of the distance transform of the binary image.

    Two discs of radius r whose centers are s apart merge into one blob, but the distance to
    its boundary still peaks at both centers (r there, sqrt(r^2 - s^2/4) at the waist), which
    a Hough vote of the blob's outline may not show -> (N, 4) (x, y, r, 0) [px].
    """
    dt = cv2.distanceTransform((binary > 0).astype(np.uint8), cv2.DIST_L2, 5)
    size = max(int(round(0.5 * d_px)) | 1, 3)
    peak = (dt == ndimage.maximum_filter(dt, size=size)) & (dt >= min_rel * d_px)
    y, x = np.nonzero(peak)
    r = np.clip(dt[y, x], 0.4 * d_px, 0.6 * d_px)
    return np.column_stack([x, y, r, np.zeros(x.size)]).astype(np.float64)


def relative_binarize(relief: np.ndarray, d_px: float, sigma: float, cfg: ReliefConfig, *,
                      nodata: np.ndarray | None = None) -> np.ndarray:
    """255 where the (smoothed) relief [m] is above ``top_fraction`` of the local top and the floor."""
    top = cv2.dilate(relief, _disc(cfg.top_radius_rel * d_px))
    gate = np.maximum(cfg.top_fraction * top, cfg.floor_k * sigma)
    binary = np.where(relief > gate, 255, 0).astype(np.uint8)
    if nodata is not None:
        binary[nodata] = 0
    return binary


@dataclass(frozen=True, kw_only=True)
class Evidence:
    """Per candidate (N,): contrast [m], contrast / sigma, disc-average contrast / its sigma,
    edge support (0-1), visible fraction."""

    contrast: np.ndarray
    z: np.ndarray
    z_disc: np.ndarray
    support: np.ndarray
    visible: np.ndarray


def _sample(image: np.ndarray, ok: np.ndarray, x: np.ndarray, y: np.ndarray):
    """Bilinear samples of ``image`` at (x, y) [px]; second array: inside the image and with data."""
    h, w = image.shape
    inside = (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1)
    xc, yc = np.clip(x, 0, w - 1), np.clip(y, 0, h - 1)
    x0, y0 = np.minimum(xc.astype(np.int64), w - 2), np.minimum(yc.astype(np.int64), h - 2)
    fx, fy = xc - x0, yc - y0
    val = (image[y0, x0] * (1 - fx) * (1 - fy) + image[y0, x0 + 1] * fx * (1 - fy)
           + image[y0 + 1, x0] * (1 - fx) * fy + image[y0 + 1, x0 + 1] * fx * fy)
    good = inside & ok[np.rint(yc).astype(np.int64), np.rint(xc).astype(np.int64)]
    return val, good


def _row_percentile(values: np.ndarray, q: float) -> np.ndarray:
    """Per row, the ``q`` percentile of the finite values (linear interpolation, as
    numpy's), NaN for a row without any; one sort instead of numpy's per-row nanpercentile."""
    v = np.where(np.isfinite(values), values, np.inf)
    v.sort(axis=1)
    n = np.isfinite(values).sum(1)
    pos = (np.maximum(n, 1) - 1) * q / 100.0
    lo = np.floor(pos).astype(np.int64)
    hi = np.minimum(lo + 1, np.maximum(n - 1, 0))
    rows = np.arange(len(v))
    frac = pos - lo
    out = v[rows, lo] * (1 - frac) + np.where(frac > 0, v[rows, hi], 0.0) * frac
    return np.where(n > 0, out, np.nan)


def candidate_evidence(relief: np.ndarray, circles: np.ndarray, sigma: float, *,
                       nodata: np.ndarray | None = None, directions: int = 48,
                       disc_mean: np.ndarray | None = None,
                       sigma_disc: float | None = None,
                       epoxy: np.ndarray | None = None,
                       edges: np.ndarray | None = None, surface_floor: bool = False) -> Evidence:
    """Height contrast and edge support of circles (N, >=3) (x, y, r) [px] on a relief image [m].

    Inner level: median over the disc to 0.6 r. Ring level: 30th percentile over
    1.3-1.7 r (touching neighbours cover part of the ring; the gaps show its epoxy), or
    the median of its (at least 8) ``epoxy`` samples where that is lower; with
    ``surface_floor`` at most 0 (the epoxy surface the relief is measured from).
    Edge support: of ``directions`` rays, those whose inward slope (best over radii
    0.8-1.2 r) reaches contrast / 4 per edge width (2.5 px), among rays with data.
    """
    n = len(circles)
    if n == 0:
        z = np.zeros(0)
        return Evidence(contrast=z, z=z, z_disc=z, support=z, visible=z)
    ok = np.ones(relief.shape, bool) if nodata is None else ~nodata
    x0, y0, r = circles[:, 0:1], circles[:, 1:2], circles[:, 2:3]
    t = np.linspace(0, 2 * math.pi, directions, endpoint=False)[None, :]
    ct, st = np.cos(t), np.sin(t)
    inner_f = np.array([0.0, 0.2, 0.4, 0.6])
    vals, good = [], []
    for f in inner_f:
        v, g = _sample(relief, ok, x0 + f * r * ct, y0 + f * r * st)
        vals.append(v)
        good.append(g)
    inner = np.where(np.concatenate(good, 1), np.concatenate(vals, 1), np.nan)
    ring, ring_e = [], []
    for f in (1.3, 1.5, 1.7):
        v, g = _sample(relief, ok, x0 + f * r * ct, y0 + f * r * st)
        ring.append(np.where(g, v, np.nan))
        if epoxy is not None:
            _, ge = _sample(relief, epoxy & ok, x0 + f * r * ct, y0 + f * r * st)
            ring_e.append(np.where(ge, v, np.nan))
    ring = np.concatenate(ring, 1)
    import warnings

    with warnings.catch_warnings():  # all-NaN rows (no data around a candidate) give NaN, then 0
        warnings.simplefilter("ignore", RuntimeWarning)
        inner_lvl = np.nanmedian(inner, axis=1)
        ring_lvl = _row_percentile(ring, 30)
        edge_ref = np.nan_to_num(inner_lvl - ring_lvl, nan=0.0)
        if epoxy is not None:
            # the epoxy between the neighbours where it is lower, not the neighbours themselves
            # (in a dense pattern they cover most of the ring, and a low clamp's are taller)
            ring_e = np.concatenate(ring_e, 1)
            n_e = np.isfinite(ring_e).sum(1)
            ring_lvl = np.where(n_e >= 8, np.minimum(np.nanmedian(ring_e, axis=1), ring_lvl), ring_lvl)
            if surface_floor:
                ring_lvl = np.minimum(ring_lvl, 0.0)
    contrast = np.nan_to_num(inner_lvl - ring_lvl, nan=0.0)
    # edge: inward slope across the rim, at radii 0.8 ... 1.2 r, step +-1.25 px around each
    # the rim must fall by a quarter of the step to the ring's level (seams of pressed
    # clamps and their groove count; the epoxy deeper down in a gap need not be reached)
    need = np.maximum(np.minimum(contrast, edge_ref), 0.0)[:, None] / 4.0
    best = np.full((n, directions), -np.inf)
    vis = np.zeros((n, directions), bool)
    rim_img = relief if edges is None else edges
    for f in (0.8, 0.9, 1.0, 1.1, 1.2):
        rr = f * r
        a, ga = _sample(rim_img, ok, x0 + (rr - 1.25) * ct, y0 + (rr - 1.25) * st)
        b, gb = _sample(rim_img, ok, x0 + (rr + 1.25) * ct, y0 + (rr + 1.25) * st)
        g = ga & gb
        best = np.where(g, np.maximum(best, a - b), best)
        vis |= g
    support = ((best >= need) & vis).sum(1) / directions
    z_disc = np.zeros(n)
    if disc_mean is not None and sigma_disc:
        dm, g = _sample(disc_mean, ok, x0[:, 0], y0[:, 0])
        z_disc = np.where(g, np.nan_to_num(dm - ring_lvl, nan=0.0), 0.0) / max(sigma_disc, 1e-12)
    return Evidence(contrast=contrast, z=contrast / max(sigma, 1e-12), z_disc=z_disc,
                    support=support, visible=vis.mean(1))


def prepare_relief(height: np.ndarray, pitch: tuple[float, float], filament_diameter: float,
                   cfg: ReliefConfig, pre, *, circumference: float | None = None,
                   expect_full: bool = True, notes: list[str] | None = None):
    """Steps 1-5 of the relief detector: raw heights [m] -> :class:`WorkingImage` with ``relief``.

    pre: the :class:`~brush_sim.vision.preprocess.PreprocessConfig` (working resolution).
    """
    from brush_sim.errors import UserError
    from brush_sim.vision.preprocess import (WorkingImage, _warn, resize_equal_axes,
                                             trim_revolution, working_pixel)

    pixel = working_pixel(filament_diameter, pitch, pre, notes=notes)
    trimmed, full = trim_revolution(height, pitch[0], circumference, expect_full=expect_full,
                                    notes=notes)
    img, frac, (py, px) = resize_equal_axes(trimmed, pitch, pixel)
    if not np.isfinite(img).any():
        raise UserError("scan has no valid height samples (all NaN); nothing to detect")
    missing = ~np.isfinite(img)
    if missing.mean() > 0.5:
        _warn(f"{missing.mean():.0%} of the scan has no data; detections cover the rest only", notes)
    d_px = filament_diameter / max(py, px)
    dist = cv2.distanceTransform(missing.astype(np.uint8), cv2.DIST_L2, 5)
    nodata = dist > 0.25 * d_px
    pad = int(math.ceil(1.0 * d_px)) if full else 0
    pad_bg = 3 * pad  # the background sees 3 d_f of the wrapped mantle beyond each end
    filled = fill_nearest(img)
    if pad:
        filled = np.pad(filled, ((pad_bg, pad_bg), (0, 0)), mode="wrap")
        nodata_bg = np.pad(nodata, ((pad_bg, pad_bg), (0, 0)), mode="wrap")
    else:
        nodata_bg = nodata
    surface, mask, sigma_px = epoxy_surface(filled, d_px, cfg, nodata=nodata_bg)
    if pad:
        cut = slice(pad_bg - pad, filled.shape[0] - (pad_bg - pad))
        filled, surface, mask = filled[cut], surface[cut], mask[cut]
        nodata = np.pad(nodata, ((pad, pad), (0, 0)), mode="wrap")
        frac = np.pad(frac, ((pad, pad), (0, 0)), mode="wrap")
    ok = ~nodata
    raw = filled - surface
    span = np.percentile(raw[ok], 99) - np.percentile(raw[ok], 1) if ok.any() else 0.0
    if not span > 2e-6:
        raise UserError(f"scan is flat after trend removal (1-99 % height range {span*1e6:.3g} um); "
                        "clamps must stand proud of the body by at least a few um")
    origin = (0.5 * py - 0.5 * pitch[0] - pad * py, 0.5 * px - 0.5 * pitch[1])
    work = WorkingImage(normalized=np.zeros(filled.shape, np.float32),
                        binary=np.zeros(filled.shape, np.uint8), valid=frac, nodata=nodata,
                        pixel=(py, px), origin=origin,
                        rows_per_revolution=img.shape[0] if full else None, pad_rows=pad,
                        height=filled, raw=trimmed, raw_pitch=(float(pitch[0]), float(pitch[1])))
    return relief_images(work, surface, mask, sigma_px, d_px, cfg)


def relief_images(work, surface: np.ndarray, mask: np.ndarray, sigma_px: float, d_px: float,
                  cfg: ReliefConfig):
    """The working image's relief, its noise sigmas, gate and relative image for an epoxy
    ``surface`` (same shape as ``work.height``) -> a new :class:`WorkingImage`."""
    from dataclasses import replace

    nodata = work.nodata
    raw = (work.height - surface).astype(np.float32)
    relief = cv2.GaussianBlur(raw, (0, 0), cfg.smooth_px)
    relief = np.where(nodata, 0.0, relief).astype(np.float32)
    step = max(1, int(mask.sum()) // 400_000)
    _, sigma = lower_side_sigma(relief[mask][::step])
    edges = relief
    if cfg.seam_gain > 0:
        # the seam between pressed clamps is a groove a few pixels wide (each face drops to
        # half height); the black-hat of the unsmoothed relief shows it, and deepened by
        # seam_gain it separates the clamps of a cluster for the gate, the vote and the rim
        seams = cv2.morphologyEx(raw, cv2.MORPH_BLACKHAT, _disc(cfg.seam_radius_rel * d_px))
        seams = np.maximum(seams - cfg.seam_floor_k * sigma_px, 0.0)
        # the filled no-data beyond a brush face is no groove
        seams[cv2.dilate(nodata.astype(np.uint8), _disc(0.25 * d_px)) > 0] = 0.0
        edges = (relief - cfg.seam_gain * cv2.GaussianBlur(seams, (0, 0), cfg.smooth_px)).astype(np.float32)
        edges[nodata] = 0.0
    binary = relative_binarize(edges, d_px, sigma, cfg, nodata=nodata)
    disc_mean = disc_average(relief, cfg.disc_radius_rel * d_px)
    _, sigma_disc = lower_side_sigma(disc_mean[mask][::step])
    # the relief relative to its local top: every clamp ~1 whatever its height, seams visible
    top = np.maximum(cv2.dilate(relief, _disc(cfg.top_radius_rel * d_px)), 2 * cfg.floor_k * sigma)
    relative = np.clip(edges / top, 0.0, 1.0).astype(np.float32)
    relative[nodata] = 0.0
    return replace(work, normalized=relative, binary=binary, relief=relief, sigma=sigma, epoxy=mask,
                   disc_mean=disc_mean, sigma_disc=sigma_disc, sigma_px=sigma_px, surface=surface,
                   edges=edges)


def _stage(trace: dict | None, name: str, circles: np.ndarray, **extra) -> None:
    """Record a copy of the candidates at a named stage (development and tests only)."""
    if trace is not None:
        trace[name] = {"circles": np.array(circles, copy=True), **{k: np.array(v, copy=True)
                                                                  for k, v in extra.items()}}


def _keep(xy: np.ndarray, metric: np.ndarray, dist: float, *, both: np.ndarray | None = None,
          both_beyond: float = 0.0, pair_ok=None) -> np.ndarray:
    """Indices (sorted) kept by a greedy suppression: of points closer than ``dist`` the
    higher metric stays (ties: the lower index), as :func:`~brush_sim.vision.stitch.suppress_close`.
    both: points that do not suppress each other if both are set and they are at least
    ``both_beyond`` apart."""
    from scipy.spatial import cKDTree

    n = len(xy)
    if n < 2:
        return np.arange(n)
    pairs = cKDTree(xy).query_pairs(dist, output_type="ndarray")
    if len(pairs) and both is not None:
        d = np.hypot(*(xy[pairs[:, 0]] - xy[pairs[:, 1]]).T)
        stay = both[pairs[:, 0]] & both[pairs[:, 1]] & (d >= both_beyond)
        if pair_ok is not None:
            stay |= pair_ok(pairs, d)
        pairs = pairs[~stay]
    if len(pairs) == 0:
        return np.arange(n)
    nbrs: list[list[int]] = [[] for _ in range(n)]
    for a, b in pairs.tolist():
        nbrs[a].append(b)
        nbrs[b].append(a)
    alive = np.ones(n, bool)
    keep = []
    for i in np.lexsort((np.arange(n), -metric)).tolist():
        if alive[i]:
            keep.append(i)
            for j in nbrs[i]:
                alive[j] = False
    return np.sort(np.array(keep, dtype=np.int64))


def _ray_profile(relief: np.ndarray, weight: np.ndarray, cx: np.ndarray, cy: np.ndarray,
                 r: np.ndarray, fractions: np.ndarray, rays: int = 24):
    """Weighted samples of ``relief`` on circles of ``fractions`` x r around each center ->
    (values (N, len(fractions), rays), weights (same))."""
    t = np.linspace(0, 2 * math.pi, rays, endpoint=False)
    rr = r[:, None, None] * fractions[None, :, None]
    x = cx[:, None, None] + rr * np.cos(t)[None, None, :]
    y = cy[:, None, None] + rr * np.sin(t)[None, None, :]
    h, w = relief.shape
    inside = (x >= 0) & (x <= w - 1) & (y >= 0) & (y <= h - 1)
    return _remap(relief, x, y), _remap(weight, x, y) * inside


def _disc_profile(relief: np.ndarray, weight: np.ndarray, cx: np.ndarray, cy: np.ndarray,
                  r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Radial profile of discs at (cx, cy) of radius r [px] on the weighted ``relief`` ->
    (centre (0-0.45 r), ring (0.6-0.8 r), outside (1.2-1.45 r) levels [m], sectors of 6 with
    a rim step: 0.6-0.8 r inside above 1.2-1.45 r outside by a quarter of centre - outside)."""
    fr = np.array([0.0, 0.25, 0.45, 0.6, 0.7, 0.8, 1.2, 1.3, 1.45])
    val, wt = _ray_profile(relief, weight, cx, cy, r, fr)

    def band(sel):
        ww = wt[:, sel, :]
        return (val[:, sel, :] * ww).sum((1, 2)) / np.maximum(ww.sum((1, 2)), 1e-6)

    centre, ring, outside = band(slice(0, 3)), band(slice(3, 6)), band(slice(6, 9))
    n_rays = val.shape[2]
    sec = np.arange(n_rays) * 6 // n_rays
    steps = np.zeros((len(cx), 6))

    def sector_mean(rings: slice, m: np.ndarray) -> np.ndarray:
        v, w = val[:, rings][:, :, m], wt[:, rings][:, :, m]
        return (v * w).sum((1, 2)) / np.maximum(w.sum((1, 2)), 1e-6)

    for k in range(6):
        m = sec == k
        inn, out = sector_mean(slice(3, 6), m), sector_mean(slice(6, 9), m)
        seen = (wt[:, 3:9][:, :, m] > 0.5).mean((1, 2)) > 0.5
        steps[:, k] = np.where(seen, inn - out, 0.0)
    sectors = (steps > 0.25 * np.maximum(centre - outside, 0)[:, None]).sum(1)
    return centre, ring, outside, sectors


def low_clamp_pass(work, found: np.ndarray, d_px: float, rc: "ReliefConfig",
                   trace: dict | None = None,
                   starts: np.ndarray | None = None,
                   first_relief: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """Clamps too low for their rim to place them (a few um proud): maxima of the matched
    disc-vs-annulus contrast over the pixels outside the clamps already ``found`` (N, >=3)
    (x, y, r) [px] -> (circles (M, 4) (x, y, r, metric) [px], candidates rejected).

    The contrast (:func:`disc_contrast`, disc ``low_disc_rel``, annulus ``low_annulus_rel``)
    of a disc is largest at its center, whatever smooth bias the epoxy surface leaves; its
    noise sigma comes from its values below 0 on the epoxy. A maximum standing
    ``low_k`` sigmas up is a clamp if its radial profile is a disc's: the band 0.55-0.85 r
    stands at least half as high above the outside (1.15-1.5 r) as the center does, and
    at least ``low_sectors`` of 6 sectors show a rim step.
    """
    shape = work.relief.shape
    weight = ~work.nodata
    near = np.zeros(shape, bool)
    if len(found):
        # a found clamp's disc and the skirt of its edge take no part
        weight &= ~cover_discs(shape, found, found[:, 2] + 0.15 * d_px)
        near = cover_discs(shape, found, np.full(len(found), rc.suppression_rel * d_px))
    wf = weight.astype(np.float32)
    low = replace(rc, disc_radius_rel=rc.low_disc_rel, annulus_rel=rc.low_annulus_rel)
    c, valid = disc_contrast(work.relief, wf, d_px, low,
                             annulus_weight=(work.epoxy & weight).astype(np.float32))
    sig = _negative_sigma(c, valid & work.epoxy & weight)
    if sig is None:
        return np.zeros((0, 4)), 0
    # maxima away from the found clamps (ridges along their skirts must not hide a low one)
    peaks = contrast_peaks(np.where(near, -1.0, c).astype(np.float32), rc.low_k * sig, d_px,
                           valid & weight & ~near)
    if starts is not None and len(starts):
        peaks = np.vstack([peaks, starts[:, :2]])
    _stage(trace, "low_peaks", peaks, sigma=np.array([sig]))
    if len(peaks) == 0:
        return np.zeros((0, 4)), 0
    if len(found):
        from scipy.spatial import cKDTree

        dist, _ = cKDTree(found[:, :2]).query(peaks)
        peaks = peaks[dist >= rc.suppression_rel * d_px]
    h, w = shape
    if rc.low_locate:
        # placed by the matched disc average (no annulus: the sparse epoxy between the
        # neighbours moves the contrast's maximum), its largest value within 0.25 d_f
        k = _disc(rc.low_locate_rel * d_px).astype(np.float32)
        num = cv2.filter2D(work.relief * wf, cv2.CV_32F, k, borderType=cv2.BORDER_REFLECT)
        den = cv2.filter2D(wf, cv2.CV_32F, k, borderType=cv2.BORDER_REFLECT)
        # least squares of a disc of free height on the weighted pixels: num / sqrt(den)
        m = np.where(den > 0.5 * k.sum(), num / np.sqrt(np.maximum(den, 1e-9)), -1.0).astype(np.float32)
        if rc.low_locate_edge > 0:
            edge = replace(rc, disc_radius_rel=rc.low_locate_rel - 0.05,
                           annulus_rel=(rc.low_locate_rel + 0.05, rc.low_locate_rel + rc.low_locate_edge))
            ce, cv = disc_contrast(work.relief, wf, d_px, edge)
            m = np.where(cv & (den > 0.5 * k.sum()), ce, -1.0).astype(np.float32)
        rad = max(int(round(rc.low_search_rel * d_px)), 1)
        best_x, best_y = _climb(m, peaks[:, 0], peaks[:, 1], rad)
        ixc, iyc = np.clip(best_x, 1, w - 2), np.clip(best_y, 1, h - 2)
        img = m
    else:
        ixc = np.clip(peaks[:, 0].astype(np.int64), 1, w - 2)
        iyc = np.clip(peaks[:, 1].astype(np.int64), 1, h - 2)
        img = c
    sx = _parabola(img[iyc, ixc - 1], img[iyc, ixc], img[iyc, ixc + 1])
    sy = _parabola(img[iyc - 1, ixc], img[iyc, ixc], img[iyc + 1, ixc])
    cx, cy = ixc + sx, iyc + sy
    # its contrast: the largest within 2 px of the place (the contrast's own maximum wanders)
    z = ndimage.maximum_filter(np.where(valid, c, 0.0), size=5)[iyc, ixc] / sig
    z_first = None
    if first_relief is not None and rc.low_first_share > 0:
        # the same contrast on the relief of the first epoxy surface (before the refit took
        # the candidates' discs out): a low clamp shows there too, if less; a dome the refit
        # sank into a gap ringed by tall clamps does not
        aw = (work.epoxy & weight).astype(np.float32)
        z_first = np.max([_contrast_at(first_relief, wf, aw, np.clip(ixc + dx, 0, w - 1),
                                       np.clip(iyc + dy, 0, h - 1), d_px, low)
                          for dx in (-2, 0, 2) for dy in (-2, 0, 2)], axis=0) / sig
    if len(found):
        from scipy.spatial import cKDTree

        far = cKDTree(found[:, :2]).query(np.column_stack([cx, cy]))[0] >= rc.low_min_rel * d_px
        cx, cy, z, peaks = cx[far], cy[far], z[far], peaks[far]
        if z_first is not None:
            z_first = z_first[far]
    r = np.full(len(cx), 0.5 * d_px)
    centre, ring, outside, sectors = _disc_profile(work.relief, wf, cx, cy, r)
    shaped = (centre - outside > 0) & (ring - outside >= 0.5 * (centre - outside))
    # one sector short of low_sectors (a neighbour's skirt or a dropout on one side) needs
    # the contrast low_k_short sigmas up
    if z_first is not None:
        shaped = shaped & (z_first >= rc.low_first_share * z)
    good = ((z >= rc.low_k) & shaped & (centre - outside >= rc.min_contrast)
            & ((sectors >= rc.low_sectors) | ((sectors == rc.low_sectors - 1) & (z >= rc.low_k_short))))
    _stage(trace, "low", np.column_stack([cx, cy, r, z]), good=good, shaped=shaped, sectors=sectors)
    out = np.column_stack([cx, cy, r, np.minimum(z, 50.0) / 4])[good]
    keep = _keep(out[:, :2], out[:, 3], rc.suppression_rel * d_px)
    return out[keep], int(len(peaks) - len(keep))


def seam_depth(work, a: np.ndarray, b: np.ndarray, *, lines: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """Groove between circle centers a and b (N, 2) (x, y) [px] at the scan's full resolution
    -> (depth [m], top [m]): the lower of the two tops (median height at 0.1-0.25 and
    0.75-0.9 of the way) less the lowest point of the middle (0.3-0.7), on the median of
    ``lines`` parallel profiles one raw pitch apart (the seam between two pressed clamps runs
    across the segment), and that lower top above the epoxy surface."""
    raw, (dy, dx) = work.raw, work.raw_pitch
    py, px = work.pixel
    n = len(a)
    if n == 0 or raw is None:
        return np.zeros(n), np.zeros(n)
    # working px -> raw (row, col)
    def to_raw(p):
        u = work.origin[0] + p[..., 1] * py
        v = work.origin[1] + p[..., 0] * px
        return u / dy, v / dx
    step = min(dy, dx)
    length = np.hypot(*(b - a).T) * min(py, px)
    m = max(int(np.ceil(length.max() / step)), 8)
    f = np.linspace(0.0, 1.0, m + 1)
    d = (b - a) / np.maximum(np.hypot(*(b - a).T), 1e-9)[:, None]
    perp = np.column_stack([-d[:, 1], d[:, 0]]) * (step / min(py, px))
    profs = []
    rows_full = work.rows_per_revolution is not None
    for k in range(lines):
        off = (k - (lines - 1) / 2) * perp
        p = a[:, None, :] + f[None, :, None] * (b - a)[:, None, :] + off[:, None, :]
        r, c = to_raw(p)
        r = np.rint(r).astype(np.int64)
        c = np.clip(np.rint(c).astype(np.int64), 0, raw.shape[1] - 1)
        r = np.mod(r, raw.shape[0]) if rows_full else np.clip(r, 0, raw.shape[0] - 1)
        profs.append(raw[r, c])
    with np.errstate(all="ignore"):
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            prof = np.nanmedian(np.stack(profs), axis=0)
            side_a = np.nanmedian(prof[:, (f >= 0.1) & (f <= 0.25)], axis=1)
            side_b = np.nanmedian(prof[:, (f >= 0.75) & (f <= 0.9)], axis=1)
            mid = np.nanmin(prof[:, (f >= 0.3) & (f <= 0.7)], axis=1)
    top = np.minimum(side_a, side_b)
    mx = 0.5 * (a + b)
    base, _ = _sample(work.surface, np.ones(work.surface.shape, bool), mx[:, 0], mx[:, 1])
    return np.nan_to_num(top - mid, nan=0.0), np.nan_to_num(top - base, nan=0.0)


def _climb(m: np.ndarray, x: np.ndarray, y: np.ndarray, rad: int, times: int = 2):
    """Integer pixels (x, y) of the largest value of ``m`` within ``rad`` px of each start,
    ``times`` over (a start off by more than the radius gets there)."""
    h, w = m.shape
    best_x = np.clip(np.round(x).astype(np.int64), 0, w - 1)
    best_y = np.clip(np.round(y).astype(np.int64), 0, h - 1)
    for _ in range(times):
        ix, iy = best_x.copy(), best_y.copy()
        for dy in range(-rad, rad + 1):
            for dx in range(-rad, rad + 1):
                if dx * dx + dy * dy > rad * rad:
                    continue
                qx, qy = np.clip(ix + dx, 0, w - 1), np.clip(iy + dy, 0, h - 1)
                better = m[qy, qx] > m[best_y, best_x]
                best_x, best_y = np.where(better, qx, best_x), np.where(better, qy, best_y)
    return best_x, best_y


def _contrast_at(image: np.ndarray, weight: np.ndarray, annulus_weight: np.ndarray,
                 ix: np.ndarray, iy: np.ndarray, d_px: float, cfg: ReliefConfig) -> np.ndarray:
    """:func:`disc_contrast` (with ``annulus_weight``) at integer pixels (ix, iy) only, from
    their windows (a few hundred points cost less than filtering the whole image); 0 where
    it is not valid."""
    kd = _disc(cfg.disc_radius_rel * d_px).astype(np.float32)
    ka = _annulus(cfg.annulus_rel[0] * d_px, cfg.annulus_rel[1] * d_px).astype(np.float32)
    o = (ka.shape[0] - kd.shape[0]) // 2
    kd_full = np.zeros_like(ka)
    kd_full[o:o + kd.shape[0], o:o + kd.shape[1]] = kd
    h = ka.shape[0] // 2
    pad = ((h, h), (h, h))
    img = np.pad(image, pad, mode="reflect")
    wd = np.pad(weight, pad, mode="reflect")
    wa = np.pad(annulus_weight, pad, mode="reflect")
    out = np.zeros(len(ix))
    for k, (x, y) in enumerate(zip(np.asarray(ix, int), np.asarray(iy, int))):
        win = (slice(y, y + 2 * h + 1), slice(x, x + 2 * h + 1))
        v, a, b = img[win], wd[win], wa[win]
        dd, ad = float((a * kd_full).sum()), float((b * ka).sum())
        if dd > 0.3 * kd.sum() and ad > 0.05 * ka.sum():
            out[k] = float((v * a * kd_full).sum()) / dd - float((v * b * ka).sum()) / ad
    return out


def _parabola(f_m: np.ndarray, f_0: np.ndarray, f_p: np.ndarray) -> np.ndarray:
    den = f_m - 2 * f_0 + f_p
    with np.errstate(invalid="ignore", divide="ignore"):
        off = np.where(den < 0, 0.5 * (f_m - f_p) / den, 0.0)
    return np.clip(off, -0.5, 0.5)


def detect_relief(work, d_px: float, radius_px: tuple[float, float], cfg, sensitivity: float,
                  trace: dict | None = None):
    """Steps 4-7 of the relief detector on a prepared working image -> (circles (N, 4)
    (x, y, r, metric) [px], candidates rejected by reason, the working image with the
    relief of the refitted epoxy surface).

    cfg: the :class:`~brush_sim.vision.pipeline.DetectConfig` (its ``relief`` options, disc
    tests and refinement). trace: if a dict, the candidates of every stage are put in it.
    """
    from brush_sim.vision.chaccum import find_circles_phase

    rc = cfg.relief
    r_min, r_max = radius_px
    rejected: dict[str, int] = {}
    first_relief = None
    hough = find_circles_phase(work.normalized if rc.gray_hough else work.binary, r_min, r_max,
                               sensitivity=sensitivity)
    extra = np.vstack([disc_peaks(work.disc_mean, work.sigma_disc, d_px, rc, nodata=work.nodata),
                       distance_peaks(work.binary, d_px)])
    _stage(trace, "hough", hough)
    _stage(trace, "extra", extra)
    on_data = work.valid >= 0.5
    c = np.vstack([hough, extra])
    n0 = len(c)
    c = c[disc_fraction(on_data, c) >= cfg.min_data_coverage]
    rejected["off data or border"] = n0 - len(c)
    n0 = len(c)
    c = c[_keep(c[:, :2], c[:, 3], rc.merge_rel * d_px)]
    suppressed = n0 - len(c)
    fit = rim_fit(work.edges, ~work.nodata, c, d_px, min_step=3 * math.sqrt(2) * work.sigma)
    if cfg.refine:
        c = c.copy()
        c[fit.ok, 0], c[fit.ok, 1], c[fit.ok, 2] = fit.x[fit.ok], fit.y[fit.ok], fit.r[fit.ok]
    if rc.refit and work.height is not None:
        # the clamps' own discs leave the epoxy: a clamp a few um proud among tall ones is
        # no longer the local majority of the fit's pixels
        clamp = fit.ok & (fit.inliers >= rc.refit_min_rays)
        exclude = cover_discs(work.height.shape, c[clamp], c[clamp, 2] + 1.5)
        surface, mask, sigma_px = epoxy_surface(work.height, d_px, rc, nodata=work.nodata,
                                                exclude=exclude,
                                                initial=(work.surface, work.epoxy, work.sigma_px))
        first_relief = work.relief
        work = relief_images(work, surface, mask, sigma_px, d_px, rc)
    keep = _keep(c[:, :2], c[:, 3], rc.merge_rel * d_px)  # candidates of one clamp meet at its center
    suppressed += len(c) - len(keep)
    c = c[keep]
    fit = RimFit(**{k: getattr(fit, k)[keep] for k in ("x", "y", "r", "inliers", "one_sided", "step", "ok")})
    _stage(trace, "candidates", c)
    ev = candidate_evidence(work.relief, c, work.sigma, nodata=work.nodata,
                            disc_mean=work.disc_mean, sigma_disc=work.sigma_disc,
                            epoxy=work.epoxy if rc.epoxy_ring else None, edges=work.edges,
                            surface_floor=rc.ring_surface_floor)
    rim_snr = fit.step / (math.sqrt(2) * work.sigma)
    weak = (((ev.z < rc.min_contrast_sigma) & (ev.z_disc < rc.min_disc_sigma))
            | (ev.contrast < rc.min_contrast))
    # height evidence from the rim itself: a clamp sunk into a sloping body has little
    # height over its own disc, but a full-height step along most of its visible rim
    # (a pressed clamp inside a cluster has only seams and short free arcs, but tall ones)
    rim_height = (fit.ok & (fit.step >= rc.min_contrast)
                  & (((rim_snr >= rc.rim_accept_snr) & (fit.inliers >= rc.rim_accept_rays))
                     | ((rim_snr >= 3 * rc.rim_accept_snr) & (fit.inliers >= rc.rim_accept_rays // 2))))
    weak &= ~rim_height
    no_edge = ~weak & (ev.support < rc.min_edge_support)
    if rc.pressed_support > 0:
        # a pressed clamp shares much of its rim with seams: a strong rim of its own and a
        # clear height over its ring stand in for the edge directions the seams take
        strong = (fit.ok & (fit.inliers >= rc.rim_accept_rays) & (rim_snr >= 2 * rc.rim_accept_snr)
                  & (ev.z >= rc.pressed_z))
        no_edge &= ~(strong & (ev.support >= rc.pressed_support))
    placed = fit.ok & (rim_snr >= rc.rim_snr_min) if rc.low_pass else np.ones(len(c), bool)
    _stage(trace, "evidence", c, z=ev.z, z_disc=ev.z_disc, contrast=ev.contrast,
           support=ev.support, weak=weak, no_edge=no_edge, rim_snr=rim_snr, placed=placed,
           inliers=fit.inliers, one_sided=fit.one_sided)
    rejected["weak relief"] = int(weak.sum())
    rejected["no edge"] = int(no_edge.sum())
    good = ~weak & ~no_edge & placed
    rejected["weak relief"] += int((~weak & ~no_edge & ~placed).sum())
    deferred = c[~placed & (ev.z >= 3)]
    c = c[good]
    # of two candidates on one clamp keep the one its rim agrees with: the rim rays on the
    # fitted circle count fully, the height only by its logarithm (a circle shifted onto the
    # high side of a clamp sunk into a sloping body has more contrast, not more rim)
    height = np.clip(np.maximum(ev.z[good], ev.z_disc[good] / 4), 0.0, 50.0)
    c[:, 3] = ev.support[good] * np.log1p(height) * (fit.inliers[good] / 48) ** rc.rim_power
    n1 = len(c)
    # pressed clamps are 0.8 d_f apart: between pressed_rel and the suppression distance two
    # circles both stay if each has a rim of its own (a duplicate shifted off a clamp has not)
    own_rim = (fit.inliers[good] >= rc.pressed_rays) & (rim_snr[good] >= rc.rim_accept_snr)
    seam_ok = None
    if rc.seam_split > 0 and work.raw is not None:
        # two pressed clamps have a groove between them at full resolution (each face drops
        # to half height over ~15 um, a fraction of a working pixel); two circles on one
        # clamp have its top there
        def seam_ok(pairs, dist):
            out = np.zeros(len(pairs), bool)
            far = dist >= rc.seam_beyond_rel * d_px
            if far.any():
                depth, top = seam_depth(work, c[pairs[far, 0], :2], c[pairs[far, 1], :2])
                out[far] = (top >= rc.seam_min_sigma * work.sigma) & (depth >= rc.seam_split * top)
            return out
    c = c[_keep(c[:, :2], c[:, 3], cfg.suppression * d_px,
                both=own_rim if rc.pressed_rel < cfg.suppression else None,
                both_beyond=rc.pressed_rel * d_px, pair_ok=seam_ok)]
    suppressed += n1 - len(c)
    if rc.low_pass:
        low, n_low = low_clamp_pass(work, c, d_px, rc, trace,
                                    starts=deferred if rc.low_from_deferred else None,
                                    first_relief=first_relief)
        rejected["weak relief"] += n_low
        n0 = len(low)
        # no rim backs a low clamp: its whole disc must lie on data
        low = low[disc_fraction(on_data, low) >= rc.low_data_coverage] if len(low) else low
        rejected["off data or border"] += n0 - len(low)
        c = np.vstack([c, low])
    if rc.residual_pass:
        more, n_more = residual_pass(work, c, d_px, rc, first_relief=first_relief, trace=trace)
        rejected["weak relief"] += n_more
        n0 = len(more)
        more = more[disc_fraction(on_data, more) >= rc.low_data_coverage] if len(more) else more
        rejected["off data or border"] += n0 - len(more)
        c = np.vstack([c, more])
    rejected["suppressed"] = suppressed
    _stage(trace, "final", c)
    return c, rejected, work


@dataclass(frozen=True, kw_only=True)
class RimFit:
    """Per candidate (N,): refined center x, y and radius r [px], rim rays used (inliers), the
    rays' mean resultant length of their directions (0 = all round, 1 = one side), the
    median rim step [m] and whether the fit was accepted."""

    x: np.ndarray
    y: np.ndarray
    r: np.ndarray
    inliers: np.ndarray
    one_sided: np.ndarray
    step: np.ndarray
    ok: np.ndarray


def _remap(image: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Bilinear samples of ``image`` at float arrays x, y [px] (same shape; outside: edge value)."""
    shape = x.shape
    mx = x.reshape(-1, shape[-1]).astype(np.float32)
    my = y.reshape(-1, shape[-1]).astype(np.float32)
    out = np.empty(mx.shape, np.float32)
    # cv2.remap is limited to 32767 rows per call
    for a in range(0, mx.shape[0], 32000):
        out[a:a + 32000] = cv2.remap(image, mx[a:a + 32000], my[a:a + 32000], cv2.INTER_LINEAR,
                                     borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(shape)


RHO_STEP = 1.0  # px between the radii sampled along a ray (the step's peak is refined by a parabola)


def rim_fit(relief: np.ndarray, ok: np.ndarray, circles: np.ndarray, d_px: float, *,
            rays: int = 48, rounds: int = 2, min_step: np.ndarray | float = 0.0,
            tukey_rel: float = 0.25, prior_weight: float = 0.5, rel_step: float = 0.3) -> RimFit:
    """Refine circle centers (N, >=2) (x, y, ...) [px] on their own rim, robustly.

    Along each of ``rays`` rays from the center the rim is the radius of the largest inward
    step (relief falling outwards across 2.5 px) between 0.55 and 1.45 x the nominal
    radius d_f / 2; rays whose step is below ``min_step`` [m] (per circle or one value), that
    leave the image or cross no data give none. A circle (center and radius, the radius
    pulled towards d_f / 2 by ``prior_weight``) is fitted to the rim points by
    Gauss-Newton with Tukey weights (scale ``tukey_rel`` x d_f / 2), so the points that are
    not on the circle - the seam towards a pressed neighbour, the chord of a chip, the
    buried side of a clamp sunk into a sloping body - drop out; ``rounds`` times, sampling
    the rays again around the last center.
    """
    n = len(circles)
    r_nom = 0.5 * d_px
    empty = np.zeros(n)
    if n == 0:
        return RimFit(x=empty, y=empty, r=empty, inliers=empty, one_sided=empty, step=empty,
                      ok=np.zeros(0, bool))
    t = np.linspace(0, 2 * math.pi, rays, endpoint=False)
    ct, st = np.cos(t)[None, :, None], np.sin(t)[None, :, None]
    rho = np.arange(0.4 * r_nom, 1.6 * r_nom + 0.25, RHO_STEP)[None, None, :]
    h = 1.25
    cx = circles[:, 0].astype(np.float64).copy()
    cy = circles[:, 1].astype(np.float64).copy()
    r = np.full(n, r_nom)
    okf = ok.astype(np.float32)
    min_step = np.broadcast_to(np.asarray(min_step, float), (n,))
    H, W = relief.shape
    w = np.zeros((n, rays))
    px = py = None
    step = np.zeros((n, rays))
    for _ in range(rounds):
        x0, y0 = cx[:, None, None], cy[:, None, None]
        xin, yin = x0 + (rho - h) * ct, y0 + (rho - h) * st
        xout, yout = x0 + (rho + h) * ct, y0 + (rho + h) * st
        g = _remap(relief, xin, yin) - _remap(relief, xout, yout)
        # a ray is usable while it stays on the image and on data up to its outer end
        xe, ye = x0 + (rho[..., -1:] + h) * ct, y0 + (rho[..., -1:] + h) * st
        inside = ((xe >= 0) & (xe <= W - 1) & (ye >= 0) & (ye <= H - 1))[..., 0]
        seen = np.minimum(_remap(okf, xin, yin), _remap(okf, xout, yout)).min(axis=2) > 0.5
        k = np.argmax(g, axis=2)
        gk = np.take_along_axis(g, k[..., None], 2)[..., 0]
        km, kp = np.clip(k - 1, 0, rho.shape[-1] - 1), np.clip(k + 1, 0, rho.shape[-1] - 1)
        gm = np.take_along_axis(g, km[..., None], 2)[..., 0]
        gp = np.take_along_axis(g, kp[..., None], 2)[..., 0]
        den = gm - 2 * gk + gp
        with np.errstate(invalid="ignore", divide="ignore"):
            off = np.where(den < 0, 0.5 * (gm - gp) / den, 0.0)
        rr = rho[0, 0, k] + RHO_STEP * np.clip(off, -1, 1)
        interior = (k > 0) & (k < rho.shape[-1] - 1)
        usable = inside & seen & interior & (gk > min_step[:, None]) & (gk > 0)
        # a rim step is a sizeable share of the clamp's typical one (its 80th percentile)
        ranked = np.sort(np.where(usable, gk, -np.inf), axis=1)
        n_use = usable.sum(1)
        at = np.clip(rays - 1 - (0.2 * np.maximum(n_use - 1, 0)).astype(np.int64), 0, rays - 1)
        typ = np.where(n_use > 0, ranked[np.arange(n), at], np.inf)
        usable &= gk >= rel_step * typ[:, None]
        step = np.where(usable, gk, 0.0)
        px = cx[:, None] + rr * np.cos(t)[None, :]
        py = cy[:, None] + rr * np.sin(t)[None, :]
        w0 = usable.astype(np.float64)
        fx, fy, fr = cx.copy(), cy.copy(), r.copy()
        for it in range(8):
            c_tukey = max(tukey_rel, 0.7 * 0.75 ** it) * r_nom  # graduated: far rims first
            dx, dy = px - fx[:, None], py - fy[:, None]
            dist = np.maximum(np.hypot(dx, dy), 1e-6)
            e = dist - fr[:, None]
            u = np.clip(e / c_tukey, -1, 1)
            w = w0 * (1 - u * u) ** 2 * (np.abs(e) < c_tukey)
            jx, jy = -dx / dist, -dy / dist
            # normal equations of (cx, cy, r) with J = [jx, jy, -1] and the radius prior
            A = np.empty((n, 3, 3))
            A[:, 0, 0] = (w * jx * jx).sum(1)
            A[:, 0, 1] = A[:, 1, 0] = (w * jx * jy).sum(1)
            A[:, 0, 2] = A[:, 2, 0] = -(w * jx).sum(1)
            A[:, 1, 1] = (w * jy * jy).sum(1)
            A[:, 1, 2] = A[:, 2, 1] = -(w * jy).sum(1)
            sw = w.sum(1)
            lam = prior_weight * np.maximum(sw, 1.0)
            A[:, 2, 2] = sw + lam
            b = np.stack([(w * jx * e).sum(1), (w * jy * e).sum(1),
                          -(w * e).sum(1) + lam * (fr - r_nom)], axis=1)
            A += 1e-6 * np.eye(3)[None]
            delta = np.linalg.solve(A, -b[..., None])[..., 0]
            fx, fy, fr = fx + delta[:, 0], fy + delta[:, 1], fr + delta[:, 2]
        good = (w > 0.3).sum(1) >= 6
        move = np.hypot(fx - circles[:, 0], fy - circles[:, 1])
        good &= (move < 0.6 * r_nom) & (fr > 0.7 * r_nom) & (fr < 1.35 * r_nom)
        cx = np.where(good, fx, cx)
        cy = np.where(good, fy, cy)
        r = np.where(good, fr, r)
    inl = w > 0.3
    n_in = inl.sum(1)
    res = np.hypot((inl * np.cos(t)[None, :]).sum(1), (inl * np.sin(t)[None, :]).sum(1)) / np.maximum(n_in, 1)
    med = np.array([np.median(s[m]) if m.any() else 0.0 for s, m in zip(step, inl)])
    good = (n_in >= 6) & (np.hypot(cx - circles[:, 0], cy - circles[:, 1]) < 0.6 * r_nom)
    return RimFit(x=cx, y=cy, r=r, inliers=n_in.astype(float), one_sided=res, step=med, ok=good)


def clamp_model(relief: np.ndarray, circles: np.ndarray, smooth_px: float, *,
                top_rel: float = 0.6) -> np.ndarray:
    """The found clamps as the relief image renders them -> float32 image like ``relief`` [m].

    Each circle (N, >=3) (x, y, r) [px] is a flat disc of radius r (its rim anti-aliased over
    one pixel, the working pixel's own area average) at its top plateau's level, the median
    of ``relief`` inside ``top_rel`` r (0 if that is below 0); pressed discs keep the higher one
    where they overlap; the whole is smoothed by the relief image's Gaussian (``smooth_px``),
    so the skirt of every clamp's edge is modelled as the relief shows it.
    """
    h, w = relief.shape
    model = np.zeros((h, w), np.float32)
    for x, y, r in np.asarray(circles, float)[:, :3]:
        e = int(math.ceil(r + 1.5))
        x0, x1 = max(int(math.floor(x)) - e, 0), min(int(math.ceil(x)) + e + 1, w)
        y0, y1 = max(int(math.floor(y)) - e, 0), min(int(math.ceil(y)) + e + 1, h)
        if x1 <= x0 or y1 <= y0:
            continue
        yy, xx = np.mgrid[y0:y1, x0:x1]
        dist = np.hypot(xx - x, yy - y)
        top = relief[y0:y1, x0:x1][dist <= top_rel * r]
        level = max(float(np.median(top)), 0.0) if top.size else 0.0
        cov = np.clip(r - dist + 0.5, 0.0, 1.0).astype(np.float32)
        np.maximum(model[y0:y1, x0:x1], level * cov, out=model[y0:y1, x0:x1])
    if smooth_px > 0:
        model = cv2.GaussianBlur(model, (0, 0), smooth_px)
    return model


def residual_pass(work, found: np.ndarray, d_px: float, rc: "ReliefConfig",
                  first_relief: np.ndarray | None = None,
                  trace: dict | None = None) -> tuple[np.ndarray, int]:
    """Low clamps beside taller ones, found on the relief with the found clamps taken out.

    The found clamps (N, >=3) (x, y, r) [px] are modelled (:func:`clamp_model`: their tops,
    footprints and skirts as the relief renders them) and subtracted; on the residual, outside
    their discs widened by ``residual_margin_rel`` d_f, the matched disc-vs-annulus contrast
    (:func:`disc_contrast`, disc ``low_disc_rel``, annulus ``low_annulus_rel``, both over every
    remaining pixel: the neighbours' skirts are gone, so the annulus need not be epoxy, and a
    ``residual_annulus_min`` share of it suffices) is
    searched for maxima ``residual_k`` sigmas up (:func:`contrast_sigma`, the epoxy's pixel
    noise through the filter), placed by the maximum (sub-pixel parabola), at least
    ``residual_min_rel`` d_f from the found clamps and at least ``min_contrast`` high, whose radial
    profile on the residual is a disc's with a rim step in ``residual_sectors`` of 6 sectors
    (:func:`_disc_profile`). With
    ``first_relief`` (the relief of the first epoxy surface) the same contrast there must be
    ``residual_first_share`` of it (a gap ringed by tall clamps, into which the refit sank, has
    less). Pixels of the found clamps' lobes beyond their circles (``residual_protrude``) take
    no part.
    ``residual_rounds`` times, the clamps found joining the model. -> (circles (M, 4)
    (x, y, r, metric = contrast sigmas / 4) [px], maxima rejected).
    """
    from scipy.spatial import cKDTree

    shape = work.relief.shape
    h, w = shape
    low = replace(rc, disc_radius_rel=rc.low_disc_rel, annulus_rel=rc.low_annulus_rel)
    out = np.zeros((0, 4))
    rejected = 0
    for _ in range(max(rc.residual_rounds, 1)):
        allc = np.vstack([found[:, :3], out[:, :3]]) if len(out) else found[:, :3]
        flat = clamp_model(work.relief, allc, 0.0)
        model = cv2.GaussianBlur(flat, (0, 0), rc.smooth_px) if rc.smooth_px > 0 else flat
        resid = work.relief - model
        weight = ~work.nodata
        far = np.ones(shape, bool)
        if len(allc):
            weight &= ~cover_discs(shape, allc, allc[:, 2] + rc.residual_margin_rel * d_px)
            far = ~cover_discs(shape, allc, np.full(len(allc), rc.residual_min_rel * d_px))
        if rc.residual_protrude > 0 and len(allc):
            # a found clamp's own parts beyond its circle (an elliptical stub's ends, an
            # out-of-round lobe) stand near its top in the residual, a low clamp beside it
            # does not: those pixels and their skirts take no part
            level = cv2.dilate(flat, _disc(0.35 * d_px))
            lobe = (resid > np.maximum(rc.residual_protrude * level, rc.residual_lobe_min)) & (level > 0)
            weight &= cv2.dilate(lobe.astype(np.uint8), _disc(0.1 * d_px)) == 0
        wf = weight.astype(np.float32)
        c, valid = disc_contrast(resid, wf, d_px, low, annulus_min=rc.residual_annulus_min)
        # the epoxy's noise through the matched filter: the contrast's own spread is no
        # measure here, the unfound low clamps' rings of negative contrast widen it 5-10x
        sig = contrast_sigma(work.sigma_px, d_px, low)
        peaks = contrast_peaks(np.where(far, c, -1.0).astype(np.float32), rc.residual_k * sig, d_px,
                               valid & far)
        _stage(trace, "residual_peaks", peaks, sigma=np.array([sig]))
        if len(peaks) == 0:
            break
        ix = np.clip(peaks[:, 0].astype(np.int64), 1, w - 2)
        iy = np.clip(peaks[:, 1].astype(np.int64), 1, h - 2)
        cx = ix + _parabola(c[iy, ix - 1], c[iy, ix], c[iy, ix + 1])
        cy = iy + _parabola(c[iy - 1, ix], c[iy, ix], c[iy + 1, ix])
        z = c[iy, ix] / sig
        good = c[iy, ix] >= rc.min_contrast
        if rc.residual_sectors > 0:
            centre, ring, outside, sectors = _disc_profile(resid, wf, cx, cy, np.full(len(cx), 0.5 * d_px))
            good &= (sectors >= rc.residual_sectors) & (centre - outside > 0) \
                & (ring - outside >= 0.5 * (centre - outside))
        if len(allc):
            good &= cKDTree(allc[:, :2]).query(np.column_stack([cx, cy]))[0] >= rc.residual_min_rel * d_px
        if first_relief is not None and rc.residual_first_share > 0:
            z_first = _contrast_at(first_relief - model, wf, wf, ix, iy, d_px, low) / sig
            good &= z_first >= rc.residual_first_share * z
        new = np.column_stack([cx, cy, np.full(len(cx), 0.5 * d_px), np.minimum(z, 50.0) / 4])[good]
        keep = _keep(new[:, :2], new[:, 3], rc.low_min_rel * d_px)
        rejected += len(peaks) - len(keep)
        if len(keep) == 0:
            break
        out = np.vstack([out, new[keep]])
    _stage(trace, "residual", out)
    return out, rejected
