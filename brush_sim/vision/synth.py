"""Synthetic LLTS scans of a cut brush body, with independent ground truth.

The renderer works in body coordinates (arc length ``u``, axial ``v``, metres)
and evaluates an analytic surface per sensor sample: epoxy with trends and
roughness, clamps as raised, slightly out-of-round discs with a soft edge and
rough tops, elliptical where the rotation speed wavered, NaN dropouts and
sensor noise. It shares no code with the detector (no image filters, no
resizing, no thresholds): truth comes from the pattern, not from an image.

Shapes: a half scan is (rows, cols) = (profiles along u, points along v), as
in :mod:`brush_sim.vision.io`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from scipy.spatial import cKDTree

from brush_sim.errors import UserError
from brush_sim.vision.io import Clamps, Scan
from brush_sim.vision.synth_presets import (REFERENCE_COUNT, REFERENCE_DF, REFERENCE_WIDTH,
                                            ScanGeometry, SynthPreset)

__all__ = ["random_pattern", "reference_count", "clamp_properties", "contact_planes", "render_half",
           "render_scans", "truth_in_frame"]

_BLOCK_ROWS = 2048


def random_pattern(*, count: int, circumference: float, width: float, min_distance: float,
                   seed: int = 0, margin: float = 0.0, iterations: int = 400) -> np.ndarray:
    """Uniform random clamps pushed apart until no pair is closer than ``min_distance``.

    Returns (count, 2) float64 (u, v) [m], u in [0, circumference) (periodic),
    v in [margin, width - margin]. Raises UserError if the density cannot reach
    the distance (above random close packing).
    """
    rng = np.random.default_rng(seed)
    area = circumference * (width - 2 * margin)
    if count <= 0 or area <= 0:
        raise UserError(f"random_pattern: need count > 0 and width > 2*margin (count={count})")
    packing = count * math.pi * min_distance ** 2 / 4 / area
    if packing > 0.8:
        raise UserError(f"random_pattern: {count} clamps of spacing {min_distance*1e3:.3g} mm "
                        f"cover {packing:.0%} of the area; random packing jams above ~80 %")
    pts = np.column_stack([rng.uniform(0, circumference, count),
                           rng.uniform(margin, width - margin, count)])
    box = [circumference, 1e3 * (width + 1.0)]
    for _ in range(iterations):
        tree = cKDTree(np.column_stack([pts[:, 0] % circumference, pts[:, 1]]), boxsize=box)
        pairs = tree.query_pairs(min_distance * 0.999, output_type="ndarray")
        if pairs.size == 0:
            break
        d = pts[pairs[:, 1]] - pts[pairs[:, 0]]
        d[:, 0] -= circumference * np.round(d[:, 0] / circumference)
        dist = np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-12)
        push = ((min_distance * 1.02 - dist) / 2 / dist)[:, None] * d
        shift = np.zeros_like(pts)
        np.add.at(shift, pairs[:, 1], push)
        np.add.at(shift, pairs[:, 0], -push)
        pts += shift + rng.normal(0, min_distance * 1e-3, pts.shape)
        pts[:, 0] %= circumference
        pts[:, 1] = np.clip(pts[:, 1], margin, width - margin)
    return pts


def reference_count(*, filament_diameter: float, circumference: float,
                    width: float = REFERENCE_WIDTH) -> int:
    """Clamp count for the seed-1 area coverage (4094 x pi (1.1 mm)^2 / 4 on 314 x 20 mm)."""
    ref_area = 2 * math.pi * 0.05 * REFERENCE_WIDTH
    cover = REFERENCE_COUNT * REFERENCE_DF ** 2 / ref_area
    return int(round(cover * circumference * width / filament_diameter ** 2))


def clamp_properties(pattern: np.ndarray, preset: SynthPreset, *, seed: int = 0,
                     filament_diameter: float | None = None) -> dict[str, np.ndarray]:
    """Per-clamp physical attributes, shared by both half scans of one body.

    Keys: ``u``, ``v`` [m], ``radius`` [m], ``height`` [m], ``harm_amp`` (N, 4)
    relative amplitudes of harmonics 2..5, ``harm_phase`` (N, 4) [rad],
    ``edge_drop`` (N,) bool (shadowed edge reads NaN), ``axis_ratio`` / ``axis_angle``
    (N,) elliptical stub b/a and orientation [rad], ``chip_depth`` (N,) depth of the chord cut
    off (fraction of the radius, 0 = whole) at ``chip_angle`` [rad].
    """
    pattern = np.asarray(pattern, dtype=float)
    if pattern.ndim != 2 or pattern.shape[1] != 2 or len(pattern) == 0:
        raise UserError(f"pattern must be a non-empty (N, 2) array of (u, v) in m, got {pattern.shape}")
    d_f = filament_diameter or preset.filament_diameter
    rng = np.random.default_rng(seed + 7919)
    n = len(pattern)
    k = np.arange(2, 6)
    props = {
        "u": pattern[:, 0].copy(), "v": pattern[:, 1].copy(),
        "radius": d_f / 2 * (1 + preset.radius_std_rel * rng.standard_normal(n)).clip(0.85, 1.15),
        "height": np.maximum(preset.clamp_height + preset.clamp_height_std * rng.standard_normal(n),
                             0.3 * preset.clamp_height),
        "harm_amp": preset.out_of_round_rel * rng.uniform(0, 1, (n, 4)) * (2.0 / k),
        "harm_phase": rng.uniform(0, 2 * math.pi, (n, 4)),
        "edge_drop": rng.uniform(size=n) < preset.edge_dropout,
    }
    # damage and relief spread draw from their own stream: the older presets keep their scans
    rng2 = np.random.default_rng(seed + 15485863)
    if preset.relief_max > 0:
        lo, hi = math.log(preset.relief_min), math.log(preset.relief_max)
        props["height"] = np.exp(rng2.uniform(lo, hi, n))
    props["axis_ratio"] = 1.0 - preset.ellipse_rel * rng2.uniform(0, 1, n)
    props["axis_angle"] = rng2.uniform(0, math.pi, n)
    chipped = rng2.uniform(size=n) < preset.chip_fraction
    props["chip_depth"] = np.where(chipped, preset.chip_depth_rel * rng2.uniform(0.3, 1.0, n), 0.0)
    props["chip_angle"] = rng2.uniform(0, 2 * math.pi, n)
    return props


class _BodyFields:
    """Low-frequency and rough body fields, sampled at body (u, v) [m]."""

    def __init__(self, preset: SynthPreset, geom: ScanGeometry, seed: int) -> None:
        rng = np.random.default_rng(seed + 104729)
        self.c = geom.circumference
        ks = rng.choice(np.arange(1, max(preset.trend_k_max, 7)), size=6, replace=False)
        amps = rng.uniform(0.3, 1.0, 6)
        self.t_k, self.t_amp = ks, preset.trend_tangential * amps / amps.sum() * 2
        self.t_phase = rng.uniform(0, 2 * math.pi, 6)
        self.curv = preset.trend_axial * rng.uniform(-1, 1)
        self.width = geom.width
        n_dark = rng.poisson(preset.dark_regions_per_m2 * self.c * geom.width)
        self.dark = np.column_stack([rng.uniform(0, self.c, n_dark), rng.uniform(0, geom.width, n_dark),
                                     rng.uniform(1e-3, 4e-3, n_dark),
                                     preset.dark_depth * rng.uniform(0.5, 1.0, n_dark)])
        self.spacing = preset.roughness_length
        nu = int(math.ceil(self.c / self.spacing))
        nv = int(math.ceil((geom.width + 0.004) / self.spacing)) + 2
        self.v0 = -0.002
        self.epoxy = (preset.epoxy_roughness * rng.standard_normal((nu, nv))).astype(np.float32)
        self.top = (preset.top_roughness * rng.standard_normal((nu, nv))).astype(np.float32)
        rng2 = np.random.default_rng(seed + 32452843)  # own stream: older presets unchanged
        self.ripple = []
        if preset.ripple_amplitude > 0:
            for ang in rng2.uniform(0, math.pi, 3):
                # whole waves per circumference, so the ripple is periodic in u
                ku = round(math.cos(ang) * self.c / preset.ripple_wavelength) / self.c
                kv = math.sin(ang) / preset.ripple_wavelength
                self.ripple.append((ku, kv, rng2.uniform(0, 2 * math.pi), preset.ripple_amplitude / 3))

    def trend(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """(len(u), len(v)) tangential + axial + dark-region height [m]."""
        tu = (self.t_amp[None, :] * np.sin(2 * math.pi * self.t_k[None, :] * u[:, None] / self.c
                                            + self.t_phase[None, :])).sum(1)
        tv = self.curv * ((v - self.width / 2) / (self.width / 2)) ** 2
        out = (tu[:, None] + tv[None, :]).astype(np.float32)
        for ku, kv, ph, amp in self.ripple:
            out += (amp * np.sin(2 * math.pi * (ku * u[:, None] + kv * v[None, :]) + ph)).astype(np.float32)
        for uc, vc, sig, depth in self.dark:
            du = (u - uc + self.c / 2) % self.c - self.c / 2
            rows = np.abs(du) < 3 * sig
            if rows.any() and (v.min() - 3 * sig < vc < v.max() + 3 * sig):
                g = np.exp(-0.5 * (du[rows, None] ** 2 + (v[None, :] - vc) ** 2) / sig ** 2)
                out[rows] -= (depth * g).astype(np.float32)
        return out

    def trend_points(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The same trend as :meth:`trend` at points (u[i], v[i]) -> (N,) [m]."""
        tu = (self.t_amp[None, :] * np.sin(2 * math.pi * self.t_k[None, :] * u[:, None] / self.c
                                            + self.t_phase[None, :])).sum(1)
        out = tu + self.curv * ((v - self.width / 2) / (self.width / 2)) ** 2
        for ku, kv, ph, amp in self.ripple:
            out = out + amp * np.sin(2 * math.pi * (ku * u + kv * v) + ph)
        for uc, vc, sig, depth in self.dark:
            du = (u - uc + self.c / 2) % self.c - self.c / 2
            out = out - depth * np.exp(-0.5 * (du ** 2 + (v - vc) ** 2) / sig ** 2)
        return out

    def sample(self, field: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Bilinear sample of a coarse body field (periodic in u) -> (len(u), len(v))."""
        fu = (u % self.c) / self.spacing
        fv = np.clip((v - self.v0) / self.spacing, 0, field.shape[1] - 1.001)
        iu = np.floor(fu).astype(np.int64)
        wu = (fu - iu).astype(np.float32)[:, None]
        iu %= field.shape[0]
        iu1 = (iu + 1) % field.shape[0]
        rows = field[iu] * (1 - wu) + field[iu1] * wu
        iv = np.floor(fv).astype(np.int64)
        wv = (fv - iv).astype(np.float32)[None, :]
        return rows[:, iv] * (1 - wv) + rows[:, iv + 1] * wv


def _row_positions(geom: ScanGeometry, u_start: float, wobble: float, rng) -> np.ndarray:
    """True body arc position [m] of each profile row: nominal pitch plus speed wobble."""
    s = geom.dy * np.arange(geom.rows)
    u = u_start + s
    if wobble > 0:
        lam = rng.uniform(2e-3, 8e-3, 3)
        for lk in lam:
            a = wobble / 3 * lk / (2 * math.pi)
            u = u + a * np.sin(2 * math.pi * s / lk + rng.uniform(0, 2 * math.pi))
    return u


def contact_planes(props: dict[str, np.ndarray], circumference: float) -> dict[int, np.ndarray]:
    """Clamps closer than the sum of their radii are pressed flat against each other.

    Filaments cannot overlap: where two stubs' discs would, they share a flat contact face
    on the radical line (the power-diagram boundary). Returns, per such clamp i, rows
    (n_u, n_v, a): the unit normal towards the neighbour and the face's distance from
    i's center [m]; the renderer cuts the disc there, so the seam shows as a groove of
    the edge width on both sides.
    """
    uv = np.column_stack([props["u"] % circumference, props["v"]])
    span = float(uv[:, 1].max() - uv[:, 1].min()) + 1.0
    tree = cKDTree(np.column_stack([uv[:, 0], uv[:, 1] - uv[:, 1].min()]),
                   boxsize=[circumference, 4 * span])
    r = props["radius"]
    pairs = tree.query_pairs(2 * float(r.max()), output_type="ndarray")
    out: dict[int, list] = {}
    for i, j in pairs:
        d = uv[j] - uv[i]
        d[0] -= circumference * round(d[0] / circumference)
        dist = math.hypot(d[0], d[1])
        if dist <= 1e-9 or dist >= r[i] + r[j]:
            continue
        n = d / dist
        a_i = (dist * dist + r[i] ** 2 - r[j] ** 2) / (2 * dist)
        out.setdefault(int(i), []).append((n[0], n[1], a_i))
        out.setdefault(int(j), []).append((-n[0], -n[1], dist - a_i))
    return {k: np.array(v) for k, v in out.items()}


def _render_clamp(block, cover, nanmask, u_rows, v_cols, props, i, c, dx, v0, edge_w,
                  trend=None, follow=1.0, contacts=None):
    """Raise clamp ``i`` (and its periodic copies) into ``block``/``cover`` in place.

    trend: the body trend on this block (rows, cols) [m]; with ``follow`` < 1 the clamp top
    keeps (1 - follow) of the trend's level at its center instead of riding on the epoxy.
    """
    q = props["axis_ratio"][i]
    r_max = props["radius"][i] * (1 + props["harm_amp"][i].sum()) / math.sqrt(q) + 3 * edge_w
    vc = props["v"][i]
    j0 = max(int(math.floor((vc - r_max - v0) / dx)), 0)
    j1 = min(int(math.ceil((vc + r_max - v0) / dx)) + 1, len(v_cols))
    if j1 <= j0:
        return
    base_u = props["u"][i]
    k_lo = math.floor((u_rows[0] - r_max - base_u) / c)
    k_hi = math.ceil((u_rows[-1] + r_max - base_u) / c)
    for kk in range(k_lo, k_hi + 1):
        uc = base_u + kk * c
        i0 = int(np.searchsorted(u_rows, uc - r_max))
        i1 = int(np.searchsorted(u_rows, uc + r_max))
        if i1 <= i0:
            continue
        du = (u_rows[i0:i1] - uc)[:, None]
        dv = (v_cols[j0:j1] - vc)[None, :]
        rho = np.hypot(du, dv)
        phi = np.arctan2(du, dv)
        edge = np.full_like(rho, props["radius"][i])
        for h in range(4):
            edge += props["radius"][i] * props["harm_amp"][i, h] * np.cos((h + 2) * phi
                                                                        + props["harm_phase"][i, h])
        if q < 1:  # elliptical stub, area kept: r(psi) = r / sqrt(q cos^2 psi + sin^2 psi / q)
            psi = phi - props["axis_angle"][i]
            edge /= np.sqrt(q * np.cos(psi) ** 2 + np.sin(psi) ** 2 / q)
        depth = props["chip_depth"][i]
        if depth > 0:  # a chord cut off at distance r (1 - depth) from the center
            cos_c = np.cos(phi - props["chip_angle"][i])
            with np.errstate(divide="ignore"):
                chord = np.where(cos_c > 1e-6, props["radius"][i] * (1 - depth) / cos_c, np.inf)
            edge = np.minimum(edge, chord)
        inside = edge - rho
        if contacts is not None and i in contacts:  # flat contact faces with pressed neighbours
            for n_u, n_v, a in contacts[i]:
                inside = np.minimum(inside, a - (du * n_u + dv * n_v))
        s = 0.5 * (1 + np.tanh(inside / edge_w))
        sub_b = block[i0:i1, j0:j1]
        sub_c = cover[i0:i1, j0:j1]
        if follow < 1 and trend is not None:
            rel = props["height"][i] + (1 - follow) * (props["trend_c"][i] - trend[i0:i1, j0:j1])
            top = np.maximum(rel, 0.0) * s
        else:
            top = props["height"][i] * s
        np.maximum(sub_b, top.astype(np.float32), out=sub_b)
        np.maximum(sub_c, s.astype(np.float32), out=sub_c)
        if props["edge_drop"][i]:
            # triangulation shadow: the edge facing +v reads nothing
            band = (s > 0.03) & (s < 0.97) & (dv > 0.35 * rho)
            nanmask[i0:i1, j0:j1] |= band


def render_half(props: dict[str, np.ndarray], preset: SynthPreset, geom: ScanGeometry, *,
                half: str, seed: int = 0, fields: _BodyFields | None = None,
                progress: bool = False) -> Scan:
    """Render one half scan (``half`` 'left' or 'right') as a :class:`Scan` (float32 [m])."""
    if half not in ("left", "right"):
        raise UserError(f"half must be 'left' or 'right', got '{half}'")
    fields = fields or _BodyFields(preset, geom, seed)
    rng = np.random.default_rng(seed + (1 if half == "left" else 2))
    offset = geom.left_offset if half == "left" else geom.right_offset
    u_start = geom.u_start_left if half == "left" else geom.u_start_right
    u_rows = _row_positions(geom, u_start, preset.speed_wobble, rng)
    v_cols = offset + geom.dx * np.arange(geom.cols)
    tilt = preset.trend_axial * rng.standard_normal() / geom.line_length
    setup = rng.normal(0, 3e-4)
    height = np.empty((geom.rows, geom.cols), dtype=np.float32)
    c = geom.circumference
    order = np.argsort(props["u"])
    edge_w = preset.edge_width
    n_blobs = rng.poisson(preset.dropout_fraction * geom.rows * geom.dy * geom.line_length
                          / (math.pi * (0.5e-3) ** 2))
    blobs = np.column_stack([rng.integers(0, geom.rows, n_blobs), rng.integers(0, geom.cols, n_blobs),
                             rng.uniform(0.1e-3, 0.9e-3, n_blobs), rng.uniform(0.3, 1.0, n_blobs)])
    starts = range(0, geom.rows, _BLOCK_ROWS)
    if progress:
        from tqdm import tqdm
        starts = tqdm(starts, desc=f"render {half}", unit="block")
    u_sorted = props["u"][order]
    contacts = contact_planes(props, c)
    if preset.top_follow < 1 and "trend_c" not in props:
        props = {**props, "trend_c": fields.trend_points(props["u"], props["v"])}
    for r0 in starts:
        r1 = min(r0 + _BLOCK_ROWS, geom.rows)
        ub = u_rows[r0:r1]
        block = np.zeros((r1 - r0, geom.cols), dtype=np.float32)
        cover = np.zeros_like(block)
        nanmask = np.zeros(block.shape, dtype=bool)
        r_max = 0.8 * preset.filament_diameter / math.sqrt(1 - preset.ellipse_rel) + 3 * edge_w
        lo, hi = ub[0] - r_max, ub[-1] + r_max
        cand = []
        for kk in range(math.floor(lo / c) - 1, math.ceil(hi / c) + 1):
            a = np.searchsorted(u_sorted, lo - kk * c)
            b = np.searchsorted(u_sorted, hi - kk * c)
            cand.extend(order[a:b].tolist())
        trend = fields.trend(ub, v_cols)
        for i in sorted(set(cand)):
            _render_clamp(block, cover, nanmask, ub, v_cols, props, i, c, geom.dx, offset, edge_w,
                          trend=trend, follow=preset.top_follow, contacts=contacts)
        h = trend + fields.sample(fields.epoxy, ub, v_cols)
        h += block + cover * fields.sample(fields.top, ub, v_cols)
        h += (tilt * (v_cols - offset - geom.line_length / 2) + setup).astype(np.float32)[None, :]
        h += (preset.noise * rng.standard_normal(h.shape)).astype(np.float32)
        if preset.outlier_fraction > 0:
            m = rng.uniform(size=h.shape) < preset.outlier_fraction
            h[m] += rng.uniform(-1e-3, 1e-3, int(m.sum())).astype(np.float32)
        for br, bc, rad, asp in blobs:
            rr = np.arange(max(r0, int(br - rad / geom.dy)), min(r1, int(br + rad / geom.dy) + 1))
            if rr.size == 0:
                continue
            cc = np.arange(max(0, int(bc - rad / geom.dx)), min(geom.cols, int(bc + rad / geom.dx) + 1))
            e = (((rr[:, None] - br) * geom.dy / (rad * asp)) ** 2
                 + ((cc[None, :] - bc) * geom.dx / rad) ** 2) < 1
            nanmask[np.ix_(rr - r0, cc)] |= e
        h[nanmask] = np.nan
        h[:, (v_cols < 0) | (v_cols > geom.width)] = np.nan  # beyond the brush faces
        height[r0:r1] = h
    return Scan(height=height, pitch=(geom.dy, geom.dx), body_radius=geom.body_radius,
                axial_offset=offset, filament_diameter=preset.filament_diameter,
                source=f"synthetic {preset.name} {half}")


def truth_in_frame(props: dict[str, np.ndarray], geom: ScanGeometry, *, half: str,
                   halves: tuple[str, ...]) -> Clamps:
    """True clamps seen by ``halves``, in the scan frame of ``half`` (u from its start, v from its col 0)."""
    offset = geom.left_offset if half == "left" else geom.right_offset
    u_start = geom.u_start_left if half == "left" else geom.u_start_right
    c = geom.circumference
    keep = np.zeros(len(props["u"]), dtype=bool)
    for h in halves:
        off = geom.left_offset if h == "left" else geom.right_offset
        start = geom.u_start_left if h == "left" else geom.u_start_right
        du = (props["u"] - start) % c
        keep |= ((props["v"] >= off) & (props["v"] < off + geom.line_length)
                 & (du < min(geom.arc_length, c)))
    u = (props["u"][keep] - u_start) % c
    return Clamps(u=u, v=props["v"][keep] - offset, radius=props["radius"][keep],
                  metric=np.ones(int(keep.sum())))


def render_scans(pattern: np.ndarray, preset: SynthPreset, geom: ScanGeometry, *,
                 halves: tuple[str, ...] = ("left", "right"), seed: int = 0,
                 filament_diameter: float | None = None,
                 progress: bool = False) -> tuple[list[Scan], Clamps]:
    """Render the requested half scans of one body; truth in the first half's frame."""
    d_f = filament_diameter or preset.filament_diameter
    preset = replace(preset, filament_diameter=d_f)
    props = clamp_properties(pattern, preset, seed=seed, filament_diameter=d_f)
    fields = _BodyFields(preset, geom, seed)
    scans = [render_half(props, preset, geom, half=h, seed=seed, fields=fields, progress=progress)
             for h in halves]
    truth = truth_in_frame(props, geom, half=halves[0], halves=halves)
    return scans, truth
