"""Per-point result files of a study folder, and resume.

Each point has a folder ``DIR/run_NN`` with the run's outputs and ``point.json``: its index, point,
``status`` (``ok`` or ``failed``), the resume ``key``, the summary or the ``error`` (type, message,
where), and the provenance of the worker that ran it. ``point.json`` is written last and atomically
(temporary file, then rename), so a point whose ``point.json`` says ``ok`` has all its files, also
when the driver was killed a moment later.

The resume key is the resolved scene's hash (:func:`brush_sim.provenance.scene_hash`) with the run
options that are not part of the scene (device, sector, max-time, clamps): a rerun in the same
folder skips a point whose stored record is ``ok`` with the same key, and runs it again otherwise
(failed before, never finished, or anything about it changed).
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

__all__ = ["RECORD", "point_name", "resume_key", "clamps_hash", "read_record", "write_point", "reusable"]

RECORD = "point.json"


def point_name(index: int, count: int) -> str:
    """``run_NN``: the folder of point ``index`` of ``count`` (at least two digits)."""
    return f"run_{index:0{max(2, len(str(max(count - 1, 0))))}d}"


def clamps_hash(clamps) -> str | None:
    """SHA-256 (16 hex) of clamp arrays (positions, directions), or None."""
    if clamps is None:
        return None
    import numpy as np

    h = hashlib.sha256()
    for a in clamps:
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


def resume_key(scene, *, device: str, sector: float | None, max_time: float | None,
               clamps=None) -> dict:
    """What must match for a stored point to be reused (module doc)."""
    from brush_sim.provenance import scene_hash

    return {"scene_hash": scene_hash(scene), "device": str(device), "sector_deg": sector,
            "max_time": max_time, "clamps": clamps_hash(clamps)}


def read_record(folder: Path) -> dict | None:
    """The stored ``point.json`` of a point folder, or None (missing or unreadable: run it again)."""
    try:
        return json.loads((Path(folder) / RECORD).read_text())
    except (OSError, ValueError):
        return None


def reusable(record: dict | None, key: dict) -> bool:
    """True when ``record`` is a finished ``ok`` point with this resume key."""
    return bool(record) and record.get("status") == "ok" and record.get("key") == key


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def write_point(folder: Path, record: dict, files: dict[str, bytes]) -> Path:
    """Write a finished point: its output files, then ``point.json`` (module doc). A failed point's
    folder keeps no stale outputs of an earlier run, so its files never pass for this run's."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    old = folder / RECORD
    if old.exists():
        old.unlink()  # first, so that a kill below leaves no record that speaks for mixed files
    if record.get("status") != "ok":
        for p in folder.iterdir():
            if p.is_file():
                p.unlink()
    for name, data in files.items():
        if Path(name).name != name or name == RECORD:
            raise ValueError(f"output file name {name!r}: expected a plain file name")
        _atomic_write(folder / name, data)
    _atomic_write(old, (json.dumps(record, indent=2) + "\n").encode())
    return old
