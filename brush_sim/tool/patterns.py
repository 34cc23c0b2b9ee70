"""Filament clamp patterns on the unrolled body mantle.

A pattern is a float64 array of shape (N, 2): column 0 is ``u``, the arc length
along the mantle [m] in ``[0, circumference)`` (periodic: ``u = 0`` and
``u = circumference`` are the same line, the "seam"); column 1 is ``v``, the
axial position [m] in ``[0, width]``. :func:`generate` makes one for a model:

- ``square``: a rectangular grid as close to square as an exact count allows;
- ``hexagonal``: a triangular (hexagonal close packed) grid with Gaussian noise
  and an optional guaranteed minimum distance;
- ``random``: uniform random with colliders, i.e. random sequential adsorption
  (RSA) with a minimum distance, exact up to jamming;
- ``poisson``: Poisson disk sampling (Bridson), topped up by RSA or thinned to
  the exact count;
- ``measured``: read from a CSV of the vision pipeline (``u_m,v_m,radius_m,metric``).

Every model is reproducible from ``seed`` and returns exactly ``count`` points
ordered by ``u`` (``measured``: the file's points in the file's order).
Parameters of each model are listed in :data:`MODEL_PARAMS` and documented in
``docs/patterns.md``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brush_sim.errors import UserError
from brush_sim.tool._sampling import Strip, bridson, rsa, wrap

__all__ = [
    "MODELS", "MODEL_PARAMS", "RSA_JAMMING_COVERAGE", "generate", "max_min_distance",
    "PatternFile", "read_pattern_csv", "write_pattern_csv",
]

MODELS = ("square", "hexagonal", "random", "poisson", "measured")

#: Saturation coverage of RSA of disks in the plane (Feder 1980; Hinrichsen et al. 1986: 0.547).
RSA_JAMMING_COVERAGE = 0.547

#: Parameters each model accepts (all lengths in metres); see docs/patterns.md.
MODEL_PARAMS: dict[str, dict[str, str]] = {
    "square": {"rows": "number of rows along v (default: the most square grid for the count)",
               "offset_u": "u of the first column [m] (default half a column spacing)"},
    "hexagonal": {"rows": "number of rows along v (default: the most regular grid for the count)",
                  "noise": "standard deviation of the Gaussian displacement per axis [m] (default 0)",
                  "min_distance": "guaranteed minimum centre distance [m] (default 0: none)",
                  "tries": "displacement draws per point before it stays on its site (default 8)"},
    "random": {"min_distance": "collider diameter: minimum centre distance [m] "
                               "(default: filament_diameter if reachable, else the distance at coverage 0.5)",
               "margin": "keep centres this far from v = 0 and v = width [m] (default 0)",
               "filament_diameter": "used only for the default min_distance [m]"},
    "poisson": {"min_distance": "Poisson disk radius r: minimum centre distance [m] (default: the "
                                "radius at which Bridson gives at most the count, then RSA fill-in)",
                "tries": "candidates per active point (Bridson's k, default 30)",
                "margin": "keep centres this far from v = 0 and v = width [m] (default 0)",
                "filament_diameter": "unused (accepted for a uniform interface)"},
    "measured": {"file": "CSV with header u_m,v_m,radius_m,metric (required)",
                 "filament_diameter": "unused (accepted for a uniform interface)"},
}

# Mean count density of Bridson's sampler (k = 30) in units of 1/r^2, measured on periodic squares
# of 50 and 100 r (0.608-0.618); bounded strips give ~3 % more (points line the edges). Used only
# for the first guess of the default radius.
_BRIDSON_DENSITY = 0.615


def generate(model: str, *, count: int | None, circumference: float, width: float, seed: int = 0,
             density: float | None = None, **params) -> np.ndarray:
    """Clamp positions (N, 2) = (u arc length [m] in [0, circumference), v axial [m] in [0, width]).

    ``count`` is the exact number of points; alternatively ``density`` [1/m^2]
    gives ``count = round(density * circumference * width)``. ``random`` with
    neither runs RSA to saturation; ``measured`` takes the file's count (a
    given count must match it). ``seed`` makes the result reproducible.
    Unknown parameters, impossible counts and unreachable minimum distances
    raise :class:`~brush_sim.errors.UserError`.
    """
    if model not in MODELS:
        raise UserError(f"pattern model {model!r} is unknown; expected one of {', '.join(MODELS)}")
    if not (circumference > 0 and width > 0 and math.isfinite(circumference) and math.isfinite(width)):
        raise UserError(f"pattern mantle must have circumference > 0 and width > 0 [m], "
                        f"got {circumference!r} x {width!r}")
    unknown = sorted(set(params) - set(MODEL_PARAMS[model]))
    if unknown:
        raise UserError(f"pattern model {model!r} has no parameter {', '.join(unknown)}; "
                        f"it takes {', '.join(MODEL_PARAMS[model])}")
    params = _coerce(model, params)
    if count is not None and density is not None:
        raise UserError(f"pattern: give count or density, not both (count {count}, density {density} 1/m^2)")
    if density is not None:
        count = int(round(float(density) * circumference * width))
    if count is not None:
        if int(count) != count or count < 0:
            raise UserError(f"pattern count must be a whole number >= 0, got {count!r}")
        count = int(count)
    if count is None and model not in ("random", "measured"):
        raise UserError(f"pattern model {model!r} needs count (or density)")
    rng = np.random.default_rng(seed)
    fn = {"square": _square, "hexagonal": _hexagonal, "random": _random, "poisson": _poisson,
          "measured": _measured}[model]
    uv = fn(count=count, c=float(circumference), w=float(width), rng=rng, **params)
    uv = np.ascontiguousarray(uv, dtype=np.float64).reshape(-1, 2)
    uv[:, 0] = wrap(uv[:, 0], float(circumference))
    if model != "measured":  # neighbours get nearby indices: memory locality for the DEM's grids
        uv = uv[np.argsort(uv[:, 0], kind="stable")]
    return uv


_INT_PARAMS = ("rows", "tries")
_STR_PARAMS = ("file",)


def _coerce(model: str, params: dict) -> dict:
    """Parameters as numbers (scene YAML may give '1e-3' as a string); None stays None."""
    out = {}
    for key, value in params.items():
        if value is None or key in _STR_PARAMS:
            out[key] = value
            continue
        try:
            out[key] = int(value) if key in _INT_PARAMS else float(value)
        except (TypeError, ValueError):
            raise UserError(f"pattern model {model!r}: parameter {key} = {value!r} is not "
                            f"{'a whole number' if key in _INT_PARAMS else 'a number [m]'}") from None
        if key in _INT_PARAMS and out[key] != float(value):
            raise UserError(f"pattern model {model!r}: parameter {key} = {value!r} must be a whole number")
    return out


def max_min_distance(count: int, area: float, coverage: float = RSA_JAMMING_COVERAGE) -> float:
    """Minimum distance [m] at which ``count`` disks of that diameter cover ``coverage`` of ``area`` [m^2].

    With the default coverage this is the largest collider diameter RSA can
    reach for the count (in the limit of infinite attempts).
    """
    return math.sqrt(4.0 * coverage * area / (math.pi * count)) if count > 0 else math.inf


# ---------------------------------------------------------------------------------------------
# lattices
def _grid_shape(count: int, c: float, w: float, row_pitch_factor: float, rows: int | None) -> tuple[int, int]:
    """(columns, rows) with rows * columns >= count, rows spaced close to the ideal pitch."""
    if count == 0:
        return 0, 0
    if rows is None:
        spacing = math.sqrt(c * w / count / row_pitch_factor)  # column pitch of the ideal lattice
        rows = max(1, int(round(w / (spacing * row_pitch_factor))))
    rows = int(rows)
    if rows < 1:
        raise UserError(f"pattern parameter rows must be >= 1, got {rows}")
    cols = math.ceil(count / rows)
    return cols, rows


def _drop_evenly(n_total: int, count: int) -> np.ndarray:
    """Indices of ``count`` of ``n_total`` items, the dropped ones spread evenly."""
    drop = n_total - count
    if drop <= 0:
        return np.arange(n_total)
    gone = np.floor((np.arange(drop) + 0.5) * n_total / drop).astype(np.int64)
    mask = np.ones(n_total, dtype=bool)
    mask[gone] = False
    return np.flatnonzero(mask)


def _lattice(count: int, c: float, w: float, *, rows: int | None, hexagonal: bool,
             offset_u: float | None) -> tuple[np.ndarray, float, float]:
    """Lattice sites (count, 2), column pitch [m] and row pitch [m]."""
    cols, rows = _grid_shape(count, c, w, math.sqrt(3) / 2 if hexagonal else 1.0, rows)
    if count == 0:
        return np.empty((0, 2)), math.inf, math.inf
    pu, pv = c / cols, w / rows
    u0 = 0.5 * pu if offset_u is None else float(offset_u)
    ii, jj = np.meshgrid(np.arange(cols), np.arange(rows), indexing="ij")  # column-major: u first
    u = u0 + ii * pu + (0.5 * pu * (jj % 2) if hexagonal else 0.0)
    v = (jj + 0.5) * pv
    sites = np.column_stack([wrap(u.ravel(), c), v.ravel()])
    return sites[_drop_evenly(len(sites), count)], pu, pv


def _square(*, count, c, w, rng, rows=None, offset_u=None):
    sites, _, _ = _lattice(count, c, w, rows=rows, hexagonal=False, offset_u=offset_u)
    return sites


def _hexagonal(*, count, c, w, rng, rows=None, noise=0.0, min_distance=0.0, tries=8):
    sites, pu, pv = _lattice(count, c, w, rows=rows, hexagonal=True, offset_u=None)
    noise, dmin = float(noise), float(min_distance)
    if noise < 0 or dmin < 0:
        raise UserError(f"hexagonal: noise and min_distance must be >= 0 [m], got {noise}, {dmin}")
    if count < 2 or noise == 0:
        return sites
    rows = round(w / pv)
    lattice_min = min(pu, math.hypot(pu / 2, pv) if rows > 1 else math.inf, 2 * pv if rows > 2 else math.inf)
    if dmin > lattice_min * (1 + 1e-12):
        raise UserError(f"hexagonal: min_distance {dmin:.4g} m exceeds the lattice spacing "
                        f"{lattice_min:.4g} m for {count} points on {c:.4g} x {w:.4g} m")
    from brush_sim.tool._hexnoise import displace

    return displace(sites, rng, c=c, w=w, noise=noise, min_distance=dmin, tries=int(tries))


# ---------------------------------------------------------------------------------------------
# hard-core random models
def _strip(c: float, w: float, margin: float, d: float) -> Strip:
    margin = float(margin)
    if margin < 0 or 2 * margin > w:
        raise UserError(f"pattern margin must be in [0, width/2] = [0, {w / 2:.4g}] m, got {margin}")
    if d < 0 or not math.isfinite(d):
        raise UserError(f"pattern min_distance must be finite and >= 0 [m], got {d}")
    return Strip(circumference=c, v_lo=margin, v_hi=w - margin, min_distance=d)


def _default_min_distance(count: int, area: float, filament_diameter: float | None) -> float:
    reach = max_min_distance(count, area, 0.5)
    return reach if filament_diameter is None else min(float(filament_diameter), reach)


def _random(*, count, c, w, rng, min_distance=None, margin=0.0, filament_diameter=None):
    area = c * (w - 2 * float(margin))
    if min_distance is None and count is None:
        raise UserError("random: running RSA to saturation (no count) needs min_distance")
    d = _default_min_distance(count, area, filament_diameter) if min_distance is None else float(min_distance)
    strip = _strip(c, w, margin, d)
    pts = rsa(strip, rng, count=count)
    if count is not None and len(pts) < count:
        raise UserError(
            f"random: RSA jammed at {len(pts)} of {count} points with min_distance {d:.4g} m on "
            f"{c:.4g} x {w:.4g} m; jamming (coverage {RSA_JAMMING_COVERAGE}) allows at most about "
            f"{max_min_distance(count, area):.4g} m for this count")
    return pts


def _poisson(*, count, c, w, rng, min_distance=None, tries=30, margin=0.0, filament_diameter=None):
    area = c * (w - 2 * float(margin))
    if count == 0:
        return np.empty((0, 2))
    if min_distance is not None and float(min_distance) == 0.0:
        return rsa(_strip(c, w, margin, 0.0), rng, count=count)
    if min_distance is None:
        # the radius at which Bridson gives about the count; enlarged until it gives no more
        # than the count, so the rest is filled by RSA into the largest gaps (no thinning holes)
        d = math.sqrt(_BRIDSON_DENSITY * area / count)
        for _ in range(4):
            strip = _strip(c, w, margin, d)
            pts = bridson(strip, rng, tries=int(tries))
            if len(pts) <= count:
                break
            d *= math.sqrt(len(pts) / count) * 1.002
    else:
        d = float(min_distance)
        strip = _strip(c, w, margin, d)
        pts = bridson(strip, rng, tries=int(tries))
    if len(pts) > count:  # thin at random: keeps the minimum distance (a given radius was small)
        pts = pts[np.sort(rng.choice(len(pts), count, replace=False))]
    elif len(pts) < count:  # Bridson is not maximal: top up with RSA at the same radius
        pts = rsa(strip, rng, count=count)
        if len(pts) < count:
            raise UserError(
                f"poisson: only {len(pts)} of {count} points fit with min_distance {d:.4g} m on "
                f"{c:.4g} x {w:.4g} m even after RSA fill-in; at most about "
                f"{max_min_distance(count, area):.4g} m is reachable for this count")
    return pts


# ---------------------------------------------------------------------------------------------
# measured patterns
@dataclass(frozen=True, kw_only=True)
class PatternFile:
    """A clamp CSV: ``uv`` (N, 2) [m], ``radius`` (N,) [m] and ``metric`` (N,) (NaN where absent)."""

    uv: np.ndarray
    radius: np.ndarray
    metric: np.ndarray


_HEADER = ("u_m", "v_m", "radius_m", "metric")


def read_pattern_csv(path: str | Path) -> PatternFile:
    """Read a clamp CSV with header ``u_m,v_m,radius_m,metric`` (radius and metric may be empty)."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise UserError(f"cannot read pattern CSV {path}: {exc.strerror}") from exc
    rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise UserError(f"pattern CSV {path} is empty; expected the header {','.join(_HEADER)}")
    header = [h.strip() for h in rows[0]]
    if "u_m" not in header or "v_m" not in header:
        raise UserError(f"pattern CSV {path}: header {','.join(header)} lacks u_m and v_m; "
                        f"expected {','.join(_HEADER)}")
    col = {name: header.index(name) for name in _HEADER if name in header}
    data = np.full((len(rows) - 1, 4), np.nan)
    for n, row in enumerate(rows[1:]):
        for k, name in enumerate(_HEADER):
            if name in col and col[name] < len(row) and row[col[name]].strip():
                try:
                    data[n, k] = float(row[col[name]])
                except ValueError:
                    raise UserError(f"pattern CSV {path} line {n + 2}: {name} = {row[col[name]]!r} "
                                    f"is not a number") from None
    bad = ~np.isfinite(data[:, :2]).all(axis=1)
    if bad.any():
        raise UserError(f"pattern CSV {path} line {int(np.flatnonzero(bad)[0]) + 2}: u_m and v_m "
                        f"must be finite numbers")
    return PatternFile(uv=data[:, :2].copy(), radius=data[:, 2].copy(), metric=data[:, 3].copy())


def write_pattern_csv(path: str | Path, uv: np.ndarray, *, radius: np.ndarray | float | None = None,
                      metric: np.ndarray | None = None) -> Path:
    """Write ``uv`` (N, 2) [m] with radius [m] (``nan`` if not given) and metric (1 if not
    given, as the vision reader assumes for plain patterns) as a clamp CSV."""
    path = Path(path)
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    n = len(uv)
    rad = np.broadcast_to(np.nan if radius is None else np.asarray(radius, dtype=float), (n,))
    met = np.broadcast_to(1.0 if metric is None else np.asarray(metric, dtype=float), (n,))
    from brush_sim.outputs import output_file

    output_file(path, what="pattern CSV")
    with path.open("w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(_HEADER)
        for (u, v), r, m in zip(uv, rad, met):
            wr.writerow([repr(float(u)), repr(float(v)), repr(float(r)), repr(float(m))])
    return path


def _measured(*, count, c, w, rng, file=None, filament_diameter=None):
    if file is None:
        raise UserError("measured pattern needs parameter file (tool.pattern.file or --param file=...)")
    uv = read_pattern_csv(file).uv
    tol_u, tol_v = 1e-3 * c, 1e-3 * max(w, 1e-6)
    if (uv[:, 0] < -tol_u).any() or (uv[:, 0] > c + tol_u).any():
        raise UserError(f"measured pattern {file}: u spans [{uv[:, 0].min():.4g}, {uv[:, 0].max():.4g}] m, "
                        f"outside [0, circumference = {c:.4g}) m (wrong hub radius or units?)")
    if (uv[:, 1] < -tol_v).any() or (uv[:, 1] > w + tol_v).any():
        raise UserError(f"measured pattern {file}: v spans [{uv[:, 1].min():.4g}, {uv[:, 1].max():.4g}] m, "
                        f"outside [0, width = {w:.4g}] m")
    if count is not None and count != len(uv):
        raise UserError(f"measured pattern {file} has {len(uv)} clamps but count {count} was asked; "
                        f"pass count=None to take the file's count")
    uv = uv.copy()
    uv[:, 1] = np.clip(uv[:, 1], 0.0, w)
    return uv
