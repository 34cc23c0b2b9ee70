"""Study designs: which points of the scene's parameter space a sweep runs.

A :class:`Design` is a list of points, each a ``{scene key: value}`` dict (values as ``--set`` would
give them), plus what made it. Four kinds:

- ``grid``: every combination of ``--grid KEY=V1,V2,...`` values (the first key varies slowest);
- ``lhs``: a Latin hypercube of N points over ``--range KEY=LO:HI`` boxes (``scipy.stats.qmc``);
- ``sobol``: N = 2^m scrambled Sobol points over the same boxes;
- ``points``: explicit points, one per row of a CSV file whose header names the scene keys.

Sampled designs are reproducible from ``--seed``, so a rerun in the same folder asks for the same
points and resume can find them. A range whose bounds are both integers (``tool.filament_count=200:800``)
gives integers.
"""

from __future__ import annotations

import csv
import itertools
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brush_sim.errors import UserError

__all__ = ["Design", "parse_grid", "parse_ranges", "grid_design", "sampled_design", "csv_design"]


@dataclass(frozen=True, kw_only=True)
class Design:
    """Points of a study: ``kind`` (grid, lhs, sobol, points), the scene ``keys`` in column order,
    ``points`` (one dict per point, keyed by those keys) and ``meta`` (what made it: values, ranges,
    seed, file)."""

    kind: str
    keys: tuple[str, ...]
    points: tuple[dict, ...]
    meta: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {"kind": self.kind, "keys": list(self.keys), "count": len(self.points), **self.meta}


def _value(key: str, raw: str) -> Any:
    """A value parsed as ``--set KEY=raw`` parses it (YAML scalar; ``1e-3`` a float)."""
    from brush_sim.scene import parse_override

    return parse_override(f"{key}={raw}")[1]


def parse_grid(items: list[str]) -> list[tuple[str, list]]:
    """``["a.b=1,2"]`` -> ``[("a.b", [1, 2])]`` (values parsed as the scene's ``--set`` values are:
    YAML scalars, ``1e-3`` a float)."""
    grid = []
    for item in items:
        if "=" not in item:
            raise UserError(f"--grid {item!r}: expected KEY=V1,V2,...")
        key, vals = item.split("=", 1)
        if not key.strip():
            raise UserError(f"--grid {item!r}: empty key; expected KEY=V1,V2,...")
        values = [_value(key, v) for v in vals.split(",") if v.strip()]
        if not values:
            raise UserError(f"--grid {item!r}: no values")
        grid.append((key.strip(), values))
    _no_repeats([k for k, _ in grid], "--grid")
    return grid


def _no_repeats(keys: list[str], option: str) -> None:
    seen = {k for k in keys if keys.count(k) > 1}
    if seen:
        raise UserError(f"{option}: key {sorted(seen)[0]} given more than once; expected each key once")


def grid_design(items: list[str]) -> Design:
    """Full factorial design of ``--grid`` items (module doc)."""
    grid = parse_grid(items)
    keys = tuple(k for k, _ in grid)
    points = tuple(dict(zip(keys, values)) for values in itertools.product(*[v for _, v in grid]))
    return Design(kind="grid", keys=keys, points=points, meta={"values": {k: v for k, v in grid}})


def parse_ranges(items: list[str]) -> list[tuple[str, float, float, bool]]:
    """``["a.b=0.001:0.003", "c=200:800"]`` -> ``[("a.b", 0.001, 0.003, False), ("c", 200, 800, True)]``:
    key, low, high and whether the samples are integers (both bounds written as integers)."""
    out = []
    for item in items:
        key, sep, rest = item.partition("=")
        lo_s, sep2, hi_s = rest.partition(":")
        if not sep or not sep2 or not key.strip():
            raise UserError(f"--range {item!r}: expected KEY=LOW:HIGH, e.g. process.infeed=0.001:0.003")
        lo, hi = _value(key, lo_s), _value(key, hi_s)
        for v in (lo, hi):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise UserError(f"--range {item!r}: bound {v!r} is not a finite number")
        if not lo < hi:
            raise UserError(f"--range {item!r}: expected LOW < HIGH")
        out.append((key.strip(), lo, hi, isinstance(lo, int) and isinstance(hi, int)))
    _no_repeats([r[0] for r in out], "--range")
    return out


def sampled_design(kind: str, count: int, ranges: list[str], *, seed: int = 0) -> Design:
    """``lhs`` or ``sobol`` design of ``count`` points over the ``--range`` boxes (module doc)."""
    from scipy.stats import qmc

    if not ranges:
        raise UserError(f"--{kind} {count}: needs at least one --range KEY=LOW:HIGH")
    if count < 1:
        raise UserError(f"--{kind} {count}: expected at least 1 point")
    rs = parse_ranges(ranges)
    d = len(rs)
    if kind == "lhs":
        unit = qmc.LatinHypercube(d, rng=seed).random(count)
    elif kind == "sobol":
        m = round(math.log2(count))
        if 2 ** m != count:
            raise UserError(f"--sobol {count}: expected a power of 2 (Sobol points are balanced only then), "
                            f"e.g. {2 ** max(m, 1)}")
        unit = qmc.Sobol(d, scramble=True, rng=seed).random_base2(m)
    else:  # pragma: no cover - the CLI offers only these two
        raise ValueError(kind)
    lo = [r[1] for r in rs]
    hi = [r[2] for r in rs]
    if any(r[3] for r in rs):
        # integer keys: sample the box widened by half a step each side, then round, so that every
        # integer of LOW..HIGH has the same share of the unit interval
        lo = [v - 0.5 if r[3] else v for v, r in zip(lo, rs)]
        hi = [v + 0.5 if r[3] else v for v, r in zip(hi, rs)]
    scaled = qmc.scale(unit, lo, hi)
    points = []
    for row in scaled:
        p = {}
        for (key, lo_k, hi_k, integer), v in zip(rs, row):
            p[key] = int(min(max(round(float(v)), lo_k), hi_k)) if integer else float(v)
        points.append(p)
    return Design(kind=kind, keys=tuple(r[0] for r in rs), points=tuple(points),
                  meta={"ranges": {k: [lo_k, hi_k] for k, lo_k, hi_k, _ in rs}, "seed": seed})


def csv_design(path: str | Path) -> Design:
    """Explicit points: a CSV file whose header row names the scene keys, one point per row."""
    path = Path(path)
    try:
        with path.open(newline="") as fh:
            reader = csv.reader(fh)
            rows = [(reader.line_num, r) for r in reader if any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise UserError(f"--points {path}: cannot read the file ({getattr(exc, 'strerror', None) or exc})") from None
    if len(rows) < 2:
        raise UserError(f"--points {path}: expected a header row of scene keys and at least one point row")
    first, header = rows[0]
    keys = [k.strip() for k in header]
    if not all(keys):
        raise UserError(f"--points {path} line {first}: an empty column name; expected scene keys, e.g. process.infeed")
    _no_repeats(keys, f"--points {path} line {first}")
    points = []
    for n, row in rows[1:]:
        if len(row) != len(keys):
            raise UserError(f"--points {path} line {n}: {len(row)} values for {len(keys)} keys")
        if any(not c.strip() for c in row):
            raise UserError(f"--points {path} line {n}: an empty value; every point needs all {len(keys)} keys")
        points.append({k: _value(k, c.strip()) for k, c in zip(keys, row)})
    return Design(kind="points", keys=tuple(keys), points=tuple(points), meta={"file": str(path)})
