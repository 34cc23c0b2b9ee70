"""Heightmap (.npz) and clamp (.csv) files, validated on the way in.

Heightmap ``.npz`` (docs/vision.md): ``height`` float32 [m], shape (rows, cols)
with rows = successive profiles = tangential direction and cols = points along
the laser line = axial direction, NaN where the sensor saw nothing; ``pitch``
float64 ``[dy, dx]`` [m] (tangential profile spacing, axial point spacing).
Optional scalars: ``body_radius`` [m], ``axial_offset`` [m] (axial position
of column 0 on the body, from the brush's left face), ``filament_diameter``
[m].

Clamp ``.csv``: header ``u_m,v_m,radius_m,metric``; ``u`` arc length along the
mantle from the scan start [m], ``v`` axial position from the scan's left
edge [m], ``radius`` the detected clamp radius [m], ``metric`` the detector's
score (higher is better; 1.0 for ground truth).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from brush_sim.errors import UserError

__all__ = ["Scan", "Clamps", "load_scan", "save_scan", "load_clamps", "save_clamps",
           "CLAMP_HEADER"]

CLAMP_HEADER = "u_m,v_m,radius_m,metric"


@dataclass(frozen=True, kw_only=True)
class Scan:
    """One LLTS heightmap.

    height: float32 [m], (rows, cols), rows tangential, cols axial, NaN = no data.
    pitch: (dy, dx) [m], tangential profile spacing and axial point spacing.
    body_radius: radius of the scanned mantle [m] or None (unknown circumference).
    axial_offset: axial position of column 0 on the body [m] or None.
    filament_diameter: d_f [m] if the file says so, else None.
    source: where it came from (for messages).
    """

    height: np.ndarray
    pitch: tuple[float, float]
    body_radius: float | None = None
    axial_offset: float | None = None
    filament_diameter: float | None = None
    source: str = "<array>"

    def __post_init__(self) -> None:
        h = self.height
        if not isinstance(h, np.ndarray) or h.ndim != 2:
            shape = getattr(h, "shape", None)
            raise UserError(f"{self.source}: 'height' must be a 2-D array (rows = profiles, "
                            f"cols = points along the line), got shape {shape}")
        if h.shape[0] < 2 or h.shape[1] < 2:
            raise UserError(f"{self.source}: 'height' has shape {h.shape}; need at least 2 x 2")
        if not np.issubdtype(h.dtype, np.floating):
            raise UserError(f"{self.source}: 'height' must be floating point [m], got {h.dtype}")
        p = tuple(float(x) for x in np.asarray(self.pitch, dtype=float).ravel())
        if len(p) != 2 or not all(math.isfinite(x) and x > 0 for x in p):
            raise UserError(f"{self.source}: 'pitch' must be two positive numbers [dy, dx] in m, "
                            f"got {self.pitch!r}")
        if max(p) > 1e-3:
            raise UserError(f"{self.source}: 'pitch' {p} m looks like mm or px, expected metres "
                            "(an LLTS samples every few micrometres)")
        object.__setattr__(self, "pitch", p)
        for name in ("body_radius", "filament_diameter"):
            val = getattr(self, name)
            if val is not None and not (math.isfinite(val) and val > 0):
                raise UserError(f"{self.source}: '{name}' must be a positive length in m, got {val}")

    @property
    def shape(self) -> tuple[int, int]:
        return tuple(self.height.shape)

    @property
    def circumference(self) -> float | None:
        """Mantle circumference 2 pi R [m], or None if the body radius is unknown."""
        return None if self.body_radius is None else 2.0 * math.pi * self.body_radius


@dataclass(frozen=True, kw_only=True)
class Clamps:
    """Detected (or true) clamps: arrays of shape (N,), SI units.

    u: arc length from the scan start [m]; v: axial position from the scan's left
    edge [m]; radius [m]; metric: detector score (unitless, higher is better).
    """

    u: np.ndarray
    v: np.ndarray
    radius: np.ndarray
    metric: np.ndarray

    def __post_init__(self) -> None:
        arrs = [np.asarray(getattr(self, k), dtype=float).ravel() for k in ("u", "v", "radius", "metric")]
        n = arrs[0].size
        if any(a.size != n for a in arrs):
            raise ValueError("Clamps: u, v, radius, metric must have the same length")
        for k, a in zip(("u", "v", "radius", "metric"), arrs):
            object.__setattr__(self, k, a)

    def __len__(self) -> int:
        return int(self.u.size)

    @property
    def uv(self) -> np.ndarray:
        """(N, 2) array of (u, v) [m]."""
        return np.column_stack([self.u, self.v])

    def take(self, index) -> "Clamps":
        return Clamps(u=self.u[index], v=self.v[index], radius=self.radius[index],
                      metric=self.metric[index])

    @staticmethod
    def empty() -> "Clamps":
        z = np.zeros(0)
        return Clamps(u=z, v=z, radius=z, metric=z)

    @staticmethod
    def concat(parts: list["Clamps"]) -> "Clamps":
        if not parts:
            return Clamps.empty()
        return Clamps(**{k: np.concatenate([getattr(p, k) for p in parts])
                         for k in ("u", "v", "radius", "metric")})


def _optional_scalar(data, key: str, source: str) -> float | None:
    if key not in data.files:
        return None
    arr = np.asarray(data[key], dtype=float)
    if arr.size != 1:
        raise UserError(f"{source}: '{key}' must be a scalar in m, got shape {arr.shape}")
    return float(arr.ravel()[0])


def load_scan(path: str | Path) -> Scan:
    """Read a heightmap .npz; raises UserError on missing keys or bad values."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such heightmap file (expected an .npz with 'height' and 'pitch')")
    with path.open("rb") as fh:
        magic = fh.read(4)
    if magic != b"PK\x03\x04":  # an .npz is a zip archive; np.load would call anything else "pickled"
        kind = "empty" if not magic else ("a single .npy array" if magic.startswith(b"\x93NUM")
                                          else "not a zip archive (text or another format?)")
        raise UserError(f"{path}: not an .npz heightmap: the file is {kind}; expected an .npz "
                        "(numpy.savez) with 'height' [m] and 'pitch' [dy, dx] in m")
    try:
        data = np.load(path, allow_pickle=False)
    except Exception as exc:  # zip/format errors come in many types
        raise UserError(f"{path}: not a readable .npz heightmap ({exc})") from exc
    with data:
        missing = [k for k in ("height", "pitch") if k not in data.files]
        if missing:
            raise UserError(f"{path}: missing key(s) {missing}; a heightmap needs 'height' "
                            f"[m, rows x cols] and 'pitch' [dy, dx] in m (has {data.files})")
        height = data["height"]
        if height.dtype != np.float32 and np.issubdtype(height.dtype, np.floating):
            height = height.astype(np.float32)
        return Scan(height=height, pitch=tuple(np.asarray(data["pitch"], dtype=float).ravel()),
                    body_radius=_optional_scalar(data, "body_radius", str(path)),
                    axial_offset=_optional_scalar(data, "axial_offset", str(path)),
                    filament_diameter=_optional_scalar(data, "filament_diameter", str(path)),
                    source=str(path))


def save_scan(path: str | Path, scan: Scan, *, compress: bool = False) -> Path:
    """Write a heightmap .npz (uncompressed by default: full scans load ~5x faster)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"height": np.asarray(scan.height, dtype=np.float32),
               "pitch": np.asarray(scan.pitch, dtype=np.float64)}
    for key in ("body_radius", "axial_offset", "filament_diameter"):
        val = getattr(scan, key)
        if val is not None:
            payload[key] = np.float64(val)
    with path.open("wb") as fh:
        (np.savez_compressed if compress else np.savez)(fh, **payload)
    return path


def save_clamps(path: str | Path, clamps: Clamps) -> Path:
    """Write clamps as CSV with header ``u_m,v_m,radius_m,metric``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = np.column_stack([clamps.u, clamps.v, clamps.radius, clamps.metric])
    np.savetxt(path, table, delimiter=",", header=CLAMP_HEADER, comments="", fmt="%.9g")
    return path


def load_clamps(path: str | Path) -> Clamps:
    """Read a clamp CSV. Also accepts a pattern CSV with only ``u_m,v_m`` (radius, metric NaN/1)."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such clamp/pattern CSV")
    with path.open() as fh:
        header = fh.readline().strip().lstrip("#").strip()
    cols = [c.strip() for c in header.split(",")]
    if cols[:2] != ["u_m", "v_m"]:
        raise UserError(f"{path}: header must start with 'u_m,v_m' (full clamp header: "
                        f"'{CLAMP_HEADER}'), got '{header}'")
    try:  # empty fields (no radius / metric) read as NaN
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # "Empty input file"
            table = np.genfromtxt(path, delimiter=",", skip_header=1, ndmin=2, invalid_raise=True)
    except ValueError as exc:
        raise UserError(f"{path}: could not parse numbers ({exc})") from exc
    if table.size == 0:
        table = np.zeros((0, len(cols)))
    if table.shape[1] != len(cols):
        raise UserError(f"{path}: header has {len(cols)} columns but rows have {table.shape[1]}")
    if not np.all(np.isfinite(table[:, :2])):
        raise UserError(f"{path}: u_m/v_m contain non-finite values")
    get = {c: table[:, i] for i, c in enumerate(cols)}
    n = table.shape[0]
    return Clamps(u=get["u_m"], v=get["v_m"], radius=get.get("radius_m", np.full(n, np.nan)),
                  metric=get.get("metric", np.ones(n)))
