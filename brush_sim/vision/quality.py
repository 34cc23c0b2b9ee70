"""Per-scan quality report: when not to trust a detection (docs/vision.md, "Scan quality").

For each half scan, from its working image and its detections:

- relief: the detected clamps' height above the epoxy around them [m] (10/50/90 %
  percentiles and the share below 10 um and 10-30 um, where detection gets hard);
- coverage: the share of the line on the body (columns beyond the brush faces read
  nothing), the share of the body area with data (holes larger than 0.25 d_f are
  not), and the scanned arc;
- dropouts: the share of samples missing on the body (NaN holes, shadowed edges);
- wobble: the rotation-speed variation estimated from the clamps' stretch along u
  (a speed change eps stretches every clamp of those profiles by 1 + eps along u:
  the spread of the mean u/v aspect ratio of bins of d_f along u, less the part the
  clamps' own scatter explains, x sqrt(2) for a sine);
- rejected: candidate circles dropped, by reason.

:func:`quality_report` returns a plain dict (JSON-ready, SI units); :func:`quality_lines`
turns it into the lines `detect` prints; :func:`quality_warnings` says which figures
are outside the range the detector was checked on (docs/vision.md).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["quality_report", "quality_lines", "quality_warnings", "quality_statuses", "LIMITS"]

# beyond these the bench (docs/vision.md) no longer backs the result
LIMITS = {"coverage_min": 0.9, "dropouts_max": 0.02, "wobble_max": 0.04, "low_relief_max": 0.05}


def _relief_image(work, pre) -> np.ndarray:
    """Height above the epoxy [m] of the working image (relief detector) or the differential image."""
    if work.relief is not None:
        return work.relief
    return work.normalized * (pre.norm_high - pre.norm_low) + pre.norm_low


def _clamp_pixels(half) -> np.ndarray:
    """(N, 3) (x, y, r) [px] of a half's detections in its working image."""
    w = half.working
    py, px = w.pixel
    c = half.clamps
    return np.column_stack([(c.v - w.origin[1]) / px, (c.u - w.origin[0]) / py,
                            c.radius / (0.5 * (py + px))])


def _relief_at(image: np.ndarray, circles: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Median height inside 0.6 r minus the 30th percentile over 1.3-1.7 r, per circle [m]."""
    if len(circles) == 0:
        return np.zeros(0)
    t = np.linspace(0, 2 * math.pi, 24, endpoint=False)
    h, w = image.shape

    def sample(fr):
        x = circles[:, 0:1] + np.outer(circles[:, 2], fr * np.cos(t)).reshape(len(circles), -1)
        y = circles[:, 1:2] + np.outer(circles[:, 2], fr * np.sin(t)).reshape(len(circles), -1)
        ix, iy = np.rint(x).astype(np.int64), np.rint(y).astype(np.int64)
        inside = (ix >= 0) & (ix < w) & (iy >= 0) & (iy < h)
        ix, iy = np.clip(ix, 0, w - 1), np.clip(iy, 0, h - 1)
        return np.where(inside & ok[iy, ix], image[iy, ix], np.nan)

    inner = np.concatenate([sample(np.full(24, f)) for f in (0.0, 0.3, 0.6)], axis=1)
    ring = np.concatenate([sample(np.full(24, f)) for f in (1.3, 1.5, 1.7)], axis=1)
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        out = np.nanmedian(inner, axis=1) - np.nanpercentile(ring, 30, axis=1)
    return np.nan_to_num(out, nan=0.0)


def _aspect(mask: np.ndarray, circles: np.ndarray) -> np.ndarray:
    """u/v extent ratio of the clamp pixels within 0.8 r... 1.2 r of each center (second moments)."""
    out = np.full(len(circles), np.nan)
    h, w = mask.shape
    for k, (x, y, r) in enumerate(circles):
        R = int(math.ceil(1.2 * r))
        x0, x1 = max(int(x) - R, 0), min(int(x) + R + 1, w)
        y0, y1 = max(int(y) - R, 0), min(int(y) + R + 1, h)
        if x1 - x0 < R or y1 - y0 < R:
            continue
        yy, xx = np.mgrid[y0:y1, x0:x1]
        sel = mask[y0:y1, x0:x1] & ((xx - x) ** 2 + (yy - y) ** 2 <= (1.2 * r) ** 2)
        if sel.sum() < 10:
            continue
        dx, dy = xx[sel] - xx[sel].mean(), yy[sel] - yy[sel].mean()
        mvv, muu = float(np.mean(dx * dx)), float(np.mean(dy * dy))
        if mvv > 0:
            out[k] = math.sqrt(muu / mvv)
    return out


def _wobble(u: np.ndarray, aspect: np.ndarray, d_f: float) -> float | None:
    """Speed wobble from the clamps' u/v aspect ratios: all clamps of one profile time share it.

    Clamps are binned along u (bins of d_f, a dozen clamps across the line); the spread
    of the bin means, less what their own scatter explains (out-of-round stubs, pixels),
    is the stretch (1 + eps sin) seen along u: eps = sqrt(2) x that spread.
    """
    ok = np.isfinite(aspect)
    if ok.sum() < 20:
        return None
    u, a = u[ok], aspect[ok]
    b = np.floor((u - u.min()) / d_f).astype(np.int64)
    n = np.bincount(b)
    s1 = np.bincount(b, a)
    s2 = np.bincount(b, a * a)
    use = n >= 4
    if use.sum() < 5:
        return None
    mean = s1[use] / n[use]
    within = (s2[use] / n[use] - mean ** 2) * n[use] / (n[use] - 1)
    var = float(np.var(mean) - np.mean(within / n[use]))
    return float(math.sqrt(2 * max(var, 0.0)))


def quality_report(report, pre=None) -> dict:
    """Quality figures of a :class:`~brush_sim.vision.pipeline.DetectionReport` (per half + all)."""
    from brush_sim.vision.preprocess import PreprocessConfig

    pre = pre or PreprocessConfig()
    halves = []
    for i, half in enumerate(report.halves):
        w = half.working
        pad = w.pad_rows
        rows = slice(pad, w.valid.shape[0] - pad) if pad else slice(None)
        valid = w.valid[rows]
        # columns beyond the brush faces read nothing in every profile: not body
        cols = valid.mean(axis=0) > 0.5
        line_on_body = float(cols.mean())
        body = valid[:, cols]
        coverage = float(np.mean(~w.nodata[rows][:, cols])) if body.size else 0.0
        dropouts = float(np.mean(1.0 - body)) if body.size else 1.0
        circles = _clamp_pixels(half)
        relief = _relief_at(_relief_image(w, pre), circles, ~w.nodata)
        aspect = _aspect(w.binary > 0, circles)
        wobble = _wobble(half.clamps.u, aspect, report.filament_diameter)
        py, _ = w.pixel
        arc = (w.valid.shape[0] - 2 * pad) * py
        pct = (np.percentile(relief, [10, 50, 90]).tolist() if relief.size else [None] * 3)
        halves.append({
            "half": i, "clamps": len(half.clamps),
            "relief_p10_m": pct[0], "relief_median_m": pct[1], "relief_p90_m": pct[2],
            "relief_below_10um": float(np.mean(relief < 10e-6)) if relief.size else None,
            "relief_10_30um": float(np.mean((relief >= 10e-6) & (relief < 30e-6))) if relief.size else None,
            "line_on_body": line_on_body, "coverage": coverage, "dropouts": dropouts,
            "arc_m": arc, "full_revolution": half.full_revolution,
            "wobble_estimate": wobble,
            "noise_sigma_m": w.sigma,
            "rejected": dict(half.rejected),
        })
    out = {"filament_diameter_m": report.filament_diameter, "clamps": len(report.clamps),
           "halves": halves}
    if report.stitch is not None:
        out["stitch_overlap_fraction"] = report.stitch.overlap_fraction
    out["warnings"] = quality_warnings(out)
    return out


def quality_warnings(q: dict) -> list[str]:
    """Figures outside the range the detector was checked on, as sentences."""
    msgs = []
    for h in q["halves"]:
        tag = f"half {h['half']}"
        if h["coverage"] < LIMITS["coverage_min"]:
            msgs.append(f"{tag}: data on only {h['coverage']:.0%} of the scanned area")
        if h["dropouts"] > LIMITS["dropouts_max"]:
            msgs.append(f"{tag}: {h['dropouts']:.1%} of the samples are missing (checked up to "
                        f"{LIMITS['dropouts_max']:.0%})")
        if h["wobble_estimate"] is not None and h["wobble_estimate"] > LIMITS["wobble_max"]:
            msgs.append(f"{tag}: clamps stretched along u by ~{h['wobble_estimate']:.0%} (speed "
                        "wobble or elliptical stubs); centers move along u, use an angle encoder")
        low = h["relief_below_10um"]
        if low is not None and low > LIMITS["low_relief_max"]:
            msgs.append(f"{tag}: {low:.0%} of the found clamps stand < 10 um proud; lower ones "
                        "are likely missed (recall falls below 10 um, docs/vision.md)")
    return msgs


def quality_lines(q: dict) -> list[str]:
    """Human-readable lines of a quality report."""
    lines = []
    for h in q["halves"]:
        def um(x):
            return "-" if x is None else f"{x * 1e6:.0f}"
        rej = ", ".join(f"{k} {v}" for k, v in h["rejected"].items() if v) or "none"
        wob = "-" if h["wobble_estimate"] is None else f"{h['wobble_estimate']:.1%}"
        low = "-" if h["relief_below_10um"] is None else f"{h['relief_below_10um']:.0%}"
        lines.append(f"quality half {h['half']}: {h['clamps']} clamps, relief p10/50/90 "
                     f"{um(h['relief_p10_m'])}/{um(h['relief_median_m'])}/{um(h['relief_p90_m'])} um "
                     f"({low} < 10 um), coverage {h['coverage']:.1%}, dropouts {h['dropouts']:.2%}, "
                     f"wobble ~{wob}; candidates rejected: {rej}")
    lines += [f"quality warning: {m}" for m in q["warnings"]]
    return lines


def quality_statuses(q: dict) -> list[tuple[str, int, str, list[tuple[str, str]]]]:
    """The report as diagnostic statuses: (name suffix, level 0 OK / 1 WARN, message, key-values).

    One status per half (figures in SI units, fractions 0-1) and one for the whole scan.
    """
    out = []
    for h in q["halves"]:
        kv = [(k, "" if v is None else (f"{v:.6g}" if isinstance(v, float) else str(v)))
              for k, v in h.items() if k != "rejected"]
        kv += [(f"rejected_{k.replace(' ', '_')}", str(v)) for k, v in h["rejected"].items()]
        warn = [m for m in q["warnings"] if m.startswith(f"half {h['half']}:")]
        out.append((f"scan quality half {h['half']}", 1 if warn else 0,
                    "; ".join(warn) or f"{h['clamps']} clamps", kv))
    kv = [("clamps", str(q["clamps"])), ("filament_diameter_m", f"{q['filament_diameter_m']:.6g}")]
    if "stitch_overlap_fraction" in q:
        kv.append(("stitch_overlap_fraction", f"{q['stitch_overlap_fraction']:.4g}"))
    out.append(("scan quality", 1 if q["warnings"] else 0,
                f"{len(q['warnings'])} warning(s)" if q["warnings"] else "ok", kv))
    return out
