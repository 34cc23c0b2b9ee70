"""Provenance of a result file: what produced it, so that it can be reproduced from the file alone.

Every result file (``summary.json``, ``sweep.json``, bench results, bag metadata custom data)
embeds :func:`provenance`: the resolved scene (or its hash), the ``--set`` overrides, the package
version and git commit, the device, and the warp and numpy versions. :func:`scene_hash` is the one
definition of a scene's identity (used by sweep resume to decide that a stored point is the same).
"""

from __future__ import annotations

import datetime as _dt
import functools
import hashlib
import json
import platform
import subprocess
from pathlib import Path
from typing import Any

__all__ = ["provenance", "scene_hash", "git_commit", "package_version"]

_ROOT = Path(__file__).resolve().parent.parent


def _canonical(data: Any) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)


def scene_hash(scene: Any) -> str:
    """SHA-256 (hex, 16 chars) of the resolved scene's canonical JSON; a Scene or its plain dict."""
    if not isinstance(scene, dict):
        from brush_sim.scene import scene_to_dict

        scene = scene_to_dict(scene)
    return hashlib.sha256(_canonical(scene).encode()).hexdigest()[:16]


def package_version() -> str:
    from brush_sim import __version__

    return __version__


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the source tree (with ``-dirty`` when it has local changes), or None outside git."""
    try:
        rev = subprocess.run(["git", "-C", str(_ROOT), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=5)
        if rev.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(_ROOT), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5)
        return rev.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def _version(module: str) -> str | None:
    try:
        from importlib.metadata import version

        return version(module)
    except Exception:  # noqa: BLE001 - a missing distribution is reported as None
        return None


def provenance(*, scene: Any = None, overrides: list[str] | tuple[str, ...] = (), device: str | None = None,
               include_scene: bool = True, extra: dict | None = None) -> dict:
    """Plain-data provenance block (module doc). ``include_scene`` False keeps only the scene's hash
    and name (for files that hold many points, which carry their scenes elsewhere)."""
    import numpy

    out: dict[str, Any] = {
        "package": "brush-cell",
        "version": package_version(),
        "git_commit": git_commit(),
        "created_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "warp": _version("warp-lang"),
        "host": platform.node(),
        "device": device,
        "overrides": list(overrides),
    }
    if scene is not None:
        from brush_sim.scene import scene_to_dict

        data = scene if isinstance(scene, dict) else scene_to_dict(scene)
        out["scene_name"] = data.get("name")
        out["scene_hash"] = scene_hash(data)
        if include_scene:
            out["scene"] = data
    if extra:
        out.update(extra)
    return out


def recorded_overrides(record: dict) -> dict[str, str]:
    """The ``--set KEY=VALUE`` overrides of a written record (a run's ``summary.json``, any
    section with a ``provenance`` entry) as ``{key: value}`` strings; empty when none are recorded."""
    ov = (record.get("provenance") or {}).get("overrides") or []
    return dict(o.split("=", 1) for o in ov if "=" in o)
