"""Difficulty presets and scan geometry for synthetic LLTS scans.

A preset describes how a cut brush body *looks* to the sensor (clamp shape,
roughness, trends, speed wobble, dropouts, noise); the filament diameter and
the geometry of the two half scans are separate so every preset can be
rendered for any ``d_f``. Lengths in m; "rel" values are fractions of the clamp
radius ``d_f/2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from brush_sim.errors import UserError

__all__ = ["SynthPreset", "ScanGeometry", "PRESETS", "get_preset", "reference_geometry",
           "REFERENCE_HUB_RADIUS", "REFERENCE_WIDTH", "REFERENCE_COUNT", "REFERENCE_DF"]

REFERENCE_HUB_RADIUS = 0.050   # m, seed 1 body: d_b/2 - l_f = 75 - 25 mm
REFERENCE_WIDTH = 0.020        # m, b_b
REFERENCE_COUNT = 4094         # N_f measured in seed 1
REFERENCE_DF = 0.0011          # m


@dataclass(frozen=True, kw_only=True)
class SynthPreset:
    """Appearance of a cut brush body in an LLTS heightmap.

    filament_diameter: default d_f [m] of the preset.
    clamp_height / clamp_height_std: clamp top above the epoxy [m] and its spread.
    radius_std_rel: spread of the clamp radius, fraction of d_f/2.
    out_of_round_rel: amplitude of the angular harmonics 2..5 of the clamp outline.
    edge_width: width of the clamp's edge slope [m] (cut edge rounding).
    top_roughness / epoxy_roughness: RMS height noise on clamp tops / in the gaps [m],
        correlated over ``roughness_length`` [m].
    trend_tangential / trend_axial: amplitudes of the low-frequency height trends [m].
    dark_regions_per_m2 / dark_depth: broad depressions from cutting (count density, depth [m]).
    speed_wobble: relative rotation-speed variation (clamps become elliptical).
    dropout_fraction: area fraction of NaN blobs; edge_dropout: probability that a
        clamp's shadowed edge reads NaN; outlier_fraction: fraction of spike pixels.
    noise: sensor white noise RMS [m].
    relief_min / relief_max: if relief_max > 0, clamp reliefs (top above the epoxy at the
        clamp's center [m]) are log-uniform in [relief_min, relief_max] instead of
        clamp_height +- clamp_height_std.
    top_follow: how much of the body's trend (tangential, axial, ripple, dark regions) the
        clamp tops follow across their own disc: 1 = the whole top rides on the epoxy
        surface; 0 = a flat cut top at the trend's level at the clamp center, so the relief
        changes across the disc where the epoxy slopes (and a low clamp can be flush on one side).
    trend_k_max: highest harmonic (waves per circumference) of the tangential trend.
    ripple_amplitude / ripple_wavelength: three plane waves in random directions [m] (a
        cut body's washboard; periodic over the circumference).
    min_spacing_rel: closest clamp centers in the patterns the bench and tests draw for
        this preset, fraction of d_f (below 1: touching, merged stubs).
    chip_fraction / chip_depth_rel: probability that a clamp is chipped, and the largest
        depth of the chord cut off it (fraction of its radius).
    ellipse_rel: stubs are elliptical with axis ratio b/a uniform in [1 - ellipse_rel, 1]
        (area kept, random orientation), apart from the speed wobble's stretch.
    """

    name: str
    filament_diameter: float = REFERENCE_DF
    clamp_height: float = 100e-6
    clamp_height_std: float = 15e-6
    radius_std_rel: float = 0.03
    out_of_round_rel: float = 0.03
    edge_width: float = 15e-6
    top_roughness: float = 6e-6
    epoxy_roughness: float = 8e-6
    roughness_length: float = 40e-6
    trend_tangential: float = 80e-6
    trend_axial: float = 40e-6
    dark_regions_per_m2: float = 300.0
    dark_depth: float = 80e-6
    speed_wobble: float = 0.02
    dropout_fraction: float = 0.002
    edge_dropout: float = 0.05
    outlier_fraction: float = 0.0
    noise: float = 2e-6
    relief_min: float = 0.0
    relief_max: float = 0.0
    top_follow: float = 1.0
    trend_k_max: int = 40
    ripple_amplitude: float = 0.0
    ripple_wavelength: float = 4e-3
    min_spacing_rel: float = 1.0
    chip_fraction: float = 0.0
    chip_depth_rel: float = 0.0
    ellipse_rel: float = 0.0

    def __post_init__(self) -> None:
        if self.relief_max > 0 and not 0 < self.relief_min <= self.relief_max:
            raise UserError(f"preset {self.name}: need 0 < relief_min <= relief_max, got "
                            f"{self.relief_min}, {self.relief_max} m")
        if not 0 <= self.top_follow <= 1:
            raise UserError(f"preset {self.name}: top_follow must be in [0, 1], got {self.top_follow}")
        if not 0.5 <= self.min_spacing_rel <= 2:
            raise UserError(f"preset {self.name}: min_spacing_rel must be in [0.5, 2], got "
                            f"{self.min_spacing_rel}")
        if not (0 <= self.chip_depth_rel < 1 and 0 <= self.ellipse_rel < 1
                and 0 <= self.chip_fraction <= 1):
            raise UserError(f"preset {self.name}: chip_fraction in [0, 1], chip_depth_rel and "
                            "ellipse_rel in [0, 1)")


# the failure modes of real scans (docs/vision.md, "Synthetic scans"): each preset isolates one,
# 'real' combines them
_LOW = dict(relief_min=3e-6, relief_max=100e-6, clamp_height_std=0.0)
PRESETS: dict[str, SynthPreset] = {
    "easy": SynthPreset(name="easy", clamp_height=120e-6, clamp_height_std=5e-6, radius_std_rel=0.01,
                        out_of_round_rel=0.01, top_roughness=2e-6, epoxy_roughness=3e-6,
                        trend_tangential=10e-6, trend_axial=5e-6, dark_regions_per_m2=0.0,
                        speed_wobble=0.0, dropout_fraction=0.0, edge_dropout=0.0, noise=1e-6),
    "paper": SynthPreset(name="paper"),
    "thin": SynthPreset(name="thin", filament_diameter=0.0006, clamp_height=70e-6,
                        clamp_height_std=15e-6, radius_std_rel=0.05, out_of_round_rel=0.09,
                        edge_width=12e-6),
    "hard": SynthPreset(name="hard", clamp_height=80e-6, clamp_height_std=25e-6, radius_std_rel=0.05,
                        out_of_round_rel=0.06, top_roughness=10e-6, epoxy_roughness=15e-6,
                        trend_tangential=400e-6, trend_axial=250e-6, dark_regions_per_m2=1500.0,
                        dark_depth=200e-6, speed_wobble=0.15, dropout_fraction=0.02,
                        edge_dropout=0.25, outlier_fraction=2e-4, noise=3e-6),
    "lowrelief": SynthPreset(name="lowrelief", **_LOW),
    "trend": SynthPreset(name="trend", relief_min=15e-6, relief_max=100e-6, top_follow=0.0,
                         trend_tangential=150e-6, trend_axial=100e-6, trend_k_max=40,
                         ripple_amplitude=15e-6, ripple_wavelength=4e-3, dark_regions_per_m2=1000.0,
                         dark_depth=120e-6),
    "touching": SynthPreset(name="touching", min_spacing_rel=0.8, radius_std_rel=0.05),
    "damaged": SynthPreset(name="damaged", chip_fraction=0.3, chip_depth_rel=0.45, ellipse_rel=0.3,
                           speed_wobble=0.10, dropout_fraction=0.01, edge_dropout=0.15,
                           outlier_fraction=1e-4),
    "real": SynthPreset(name="real", relief_min=5e-6, relief_max=100e-6, clamp_height_std=0.0,
                        top_follow=0.0, trend_tangential=120e-6, trend_axial=80e-6,
                        trend_k_max=40, ripple_amplitude=10e-6, dark_regions_per_m2=800.0,
                        dark_depth=100e-6, min_spacing_rel=0.85, radius_std_rel=0.05,
                        chip_fraction=0.15, chip_depth_rel=0.35, ellipse_rel=0.2,
                        speed_wobble=0.05, dropout_fraction=0.005, edge_dropout=0.1,
                        outlier_fraction=5e-5),
}


def get_preset(name: str, **overrides) -> SynthPreset:
    """A preset by name, with optional field overrides (e.g. ``filament_diameter``)."""
    if name not in PRESETS:
        raise UserError(f"unknown scan preset '{name}'; choose one of {sorted(PRESETS)}")
    return replace(PRESETS[name], **overrides) if overrides else PRESETS[name]


@dataclass(frozen=True, kw_only=True)
class ScanGeometry:
    """Where the two half scans lie on the body.

    body_radius: mantle radius R [m]; circumference 2 pi R.
    width: brush (body) width b_b [m]; clamps lie in v in [0, width].
    line_length: laser line length [m] (LJ-X8060: 16 mm); dx: axial point spacing [m].
    dy: nominal tangential profile spacing [m] (surface speed / profile rate).
    left_offset / right_offset: axial position of each half's column 0 on the body [m].
    u_start_left / u_start_right: arc position on the body where each scan starts [m].
    arc_length: scanned arc per half [m] (> circumference for a full scan with overrun).
    """

    body_radius: float = REFERENCE_HUB_RADIUS
    width: float = REFERENCE_WIDTH
    line_length: float = 0.016
    dx: float = 5e-6
    dy: float = 2 * math.pi * REFERENCE_HUB_RADIUS * (2.0 / 60.0) / 1000.0  # 2 rpm, 1 kHz
    left_offset: float = -0.0005
    right_offset: float = 0.0045
    u_start_left: float = 0.0
    u_start_right: float = 0.0
    arc_length: float = 2 * math.pi * REFERENCE_HUB_RADIUS * 1.01

    @property
    def circumference(self) -> float:
        return 2.0 * math.pi * self.body_radius

    @property
    def cols(self) -> int:
        return int(round(self.line_length / self.dx))

    @property
    def rows(self) -> int:
        return int(round(self.arc_length / self.dy))


def reference_geometry(*, arc_length: float | None = None, u_start_left: float = 0.0,
                       u_start_right: float = 0.0137) -> ScanGeometry:
    """Seed-1 body (R 50 mm, 20 mm wide) scanned in two 16 mm halves at 5 um x ~10.5 um.

    ``arc_length`` None scans one revolution plus 1 % overrun; a smaller value
    scans a patch (a sub-region of the mantle).
    """
    g = ScanGeometry(u_start_left=u_start_left, u_start_right=u_start_right)
    if arc_length is not None:
        g = replace(g, arc_length=float(arc_length))
    return g
