"""Host-side quaternion helpers (numpy, float64) in Warp's layout ``(x, y, z, w)``.

Their own module so that the builder, the state and the solver's diagnostics share them without
importing each other (builder -> model -> state -> builder was a cycle).
"""

from __future__ import annotations

import numpy as np

__all__ = ["quat_multiply", "quat_conjugate", "quat_rotate", "quat_from_axis_angle", "quat_from_z",
           "quat_rotation_vector"]


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of (..., 4) arrays in (x, y, z, w) layout."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    av, aw = a[..., :3], a[..., 3:]
    bv, bw = b[..., :3], b[..., 3:]
    v = aw * bv + bw * av + np.cross(av, bv)
    w = aw * bw - np.sum(av * bv, axis=-1, keepdims=True)
    return np.concatenate([v, w], axis=-1)


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    q = np.array(q, dtype=np.float64)
    q[..., :3] *= -1.0
    return q


def quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors (..., 3) by unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u, w = q[..., :3], q[..., 3:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_from_axis_angle(axis: np.ndarray, angle) -> np.ndarray:
    """Unit quaternion(s) rotating by ``angle`` [rad] about ``axis`` (normalized here)."""
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    return np.concatenate([axis * np.sin(half), np.cos(half)], axis=-1)


def quat_from_z(direction: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4) taking body z onto unit ``direction`` (N, 3), minimal rotation."""
    d = np.asarray(direction, dtype=np.float64).reshape(-1, 3)
    q = np.empty((len(d), 4))
    q[:, 0] = -d[:, 1]
    q[:, 1] = d[:, 0]
    q[:, 2] = 0.0
    q[:, 3] = 1.0 + d[:, 2]
    flip = q[:, 3] < 1e-9  # direction ~ -z: half turn about x
    q[flip] = (1.0, 0.0, 0.0, 0.0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def quat_rotation_vector(q: np.ndarray) -> np.ndarray:
    """Rotation vector(s) [rad] (..., 3) of unit quaternion(s) (..., 4)."""
    q = np.array(q, dtype=np.float64)
    q[q[..., 3] < 0] *= -1.0
    s = np.linalg.norm(q[..., :3], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., 3:])
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-300), 2.0)
    return q[..., :3] * scale
