"""Workpieces on the device: geometry (plate, height field, triangle mesh), pose and motion.

Frames follow :mod:`brush_sim.process`: the workpiece frame has its origin on the plate surface,
x along the brushing direction, y = surface normal pointing into the tool, z across; the pose is
the workpiece frame in the ``brush_tool`` frame. Geometry is stored in the workpiece frame:

- ``plate``: the analytic plane y = 0 over ``|x| <= size[0]/2``, ``|z| <= size[1]/2`` (fast path);
- ``heightfield``: heights ``h(x, z)`` [m] on a grid (features: grooves, holes, bumps, or an
  ``.npz`` file), triangulated into a ``wp.Mesh`` (two triangles per cell) so its steep walls and
  edges use the same single-contact closest-point query as any mesh;
- ``mesh``: an STL file (binary or ASCII) in the workpiece frame [m], or a flat plate meshed from
  ``size`` when no file is given.

:class:`WorkpieceDriver` is a force-less evaluator that moves the pose every step from
piecewise-linear keyframes in device arrays (a motion program, or the live follower's next
segment), so it runs inside a CUDA graph; the host rewrites the keyframes between chunks. In the
folded sequence the sensors' step-end kernel computes the pose for the next step instead
(``Sensors.drive``) and the driver only places the workpiece before a run of substeps.
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import warp as wp

from brush_sim.dem import kernels_workpiece as kw
from brush_sim.errors import UserError

__all__ = ["Workpiece", "WorkpieceDriver", "heightfield_from_features", "heightfield_mesh", "plate_mesh",
           "read_stl", "workpiece_from_scene", "hub_clearance"]

KEYFRAME_CAPACITY = 64


def read_stl(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) [m] and triangles (T, 3) int of an STL file (binary or ASCII), deduplicated."""
    path = Path(path)
    if not path.exists():
        raise UserError(f"workpiece.mesh.file = {str(path)!r}: no such file")
    data = path.read_bytes()
    tris = None
    if len(data) >= 84:
        (count,) = struct.unpack_from("<I", data, 80)
        if 84 + 50 * count == len(data):
            rec = np.frombuffer(data, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]),
                                count=count, offset=84)
            tris = rec["v"].astype(np.float64)
    if tris is None:
        words = data.decode("ascii", errors="replace").split()
        pts = [[float(words[i + 1]), float(words[i + 2]), float(words[i + 3])]
               for i, w in enumerate(words) if w == "vertex"]
        if not pts or len(pts) % 3:
            raise UserError(f"workpiece.mesh.file = {str(path)!r}: not a binary or ASCII STL")
        tris = np.asarray(pts, dtype=np.float64).reshape(-1, 3, 3)
    verts, inverse = np.unique(np.round(tris.reshape(-1, 3), 12), axis=0, return_inverse=True)
    return verts, inverse.reshape(-1, 3).astype(np.int32)


def plate_mesh(size: tuple[float, float], *, cells: tuple[int, int] = (1, 1)) -> tuple[np.ndarray, np.ndarray]:
    """A flat plate y = 0 of ``size`` = (length x, width z) [m] as a triangle grid."""
    nx, nz = cells
    h = np.zeros((nz + 1, nx + 1))
    return heightfield_mesh(h, pitch=(size[0] / nx, size[1] / nz), origin=(-size[0] / 2, -size[1] / 2))


def heightfield_mesh(height: np.ndarray, *, pitch, origin=(0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate heights (rows along z, cols along x) [m] into vertices (V, 3) and triangles (T, 3).

    ``pitch`` [m] (scalar or (dx, dz)); ``origin`` local (x, z) of sample (0, 0) [m]. Triangles are
    wound so their normals point to +y (into the tool).
    """
    h = np.asarray(height, dtype=np.float64)
    if h.ndim != 2 or min(h.shape) < 2:
        raise UserError(f"height field must be 2-D with at least 2 x 2 samples, got shape {h.shape}")
    dx, dz = (pitch, pitch) if np.isscalar(pitch) else pitch
    rows, cols = h.shape
    zz, xx = np.meshgrid(origin[1] + dz * np.arange(rows), origin[0] + dx * np.arange(cols), indexing="ij")
    verts = np.column_stack([xx.ravel(), h.ravel(), zz.ravel()])
    idx = np.arange(rows * cols).reshape(rows, cols)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    # (x right, z down the rows): a-c-b has normal +y for a right-handed (x, y, z) frame
    tris = np.concatenate([np.column_stack([a, c, b]), np.column_stack([b, c, d])]).astype(np.int32)
    return verts, tris


def heightfield_from_features(size: tuple[float, float], pitch: float, features) -> np.ndarray:
    """Heights (rows along z, cols along x) [m] of a plate with grooves (along x), holes and bumps.

    Each feature has ``kind``, ``center`` (x, z) [m], ``width`` (groove width or diameter) [m] and
    ``depth`` [m] (positive down; a bump's height is its ``-depth`` or ``|depth|``). Holes and
    grooves have vertical walls (as steep as the grid allows); bumps are spherical caps.
    """
    cols = int(round(size[0] / pitch)) + 1
    rows = int(round(size[1] / pitch)) + 1
    x = -size[0] / 2 + pitch * np.arange(cols)
    z = -size[1] / 2 + pitch * np.arange(rows)
    Z, X = np.meshgrid(z, x, indexing="ij")
    h = np.zeros((rows, cols))
    for f in features:
        kind = f.kind if hasattr(f, "kind") else f["kind"]
        cx, cz = (f.center if hasattr(f, "center") else f["center"])
        width = float(f.width if hasattr(f, "width") else f["width"])
        depth = float(f.depth if hasattr(f, "depth") else f["depth"])
        if kind == "groove":
            h = np.where(np.abs(Z - cz) <= width / 2, np.minimum(h, -depth), h)
        elif kind == "hole":
            h = np.where((X - cx) ** 2 + (Z - cz) ** 2 <= (width / 2) ** 2, np.minimum(h, -depth), h)
        elif kind == "bump":
            height = abs(depth)
            rad = width / 2
            rs = (rad**2 + height**2) / (2 * height)  # sphere radius of the cap
            d2 = (X - cx) ** 2 + (Z - cz) ** 2
            cap = np.sqrt(np.maximum(rs**2 - d2, 0.0)) - (rs - height)
            h = np.maximum(h, np.where(d2 <= rad**2, cap, 0.0))
        else:
            raise UserError(f"height field feature kind {kind!r}: expected groove, hole or bump")
    return h


def hub_clearance(*, position, orientation_xyzw, hub_radius: float, width: float) -> float:
    """Smallest distance [m] from the hub cylinder to the (infinite) workpiece plane, > 0 if clear."""
    q = np.asarray(orientation_xyzw, dtype=float)
    x, y, z, w = q
    # rotate the local normal (0, 1, 0)
    n = np.array([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)])
    p = np.asarray(position, dtype=float)
    return float(np.dot(-p, n) - hub_radius * math.hypot(n[0], n[1]) - 0.5 * width * abs(n[2]))


class Workpiece:
    """Geometry struct and pose arrays (device) of one workpiece."""

    def __init__(self, *, kind: str, size, thickness: float, orientation_xyzw=(0.0, 0.0, 0.0, 1.0),
                 position=(0.0, 0.0, 0.0), mesh: tuple[np.ndarray, np.ndarray] | None = None, device="cpu"):
        self.device = device
        self.kind = kind
        self.size = (float(size[0]), float(size[1]))
        self.thickness = float(thickness)
        self.orientation_xyzw = tuple(float(v) for v in orientation_xyzw)
        g = kw.WorkpieceGeometry()
        g.half_x, g.half_z, g.thickness = 0.5 * self.size[0], 0.5 * self.size[1], self.thickness
        self.mesh = None
        if kind == "plate":
            g.kind = 0
            g.lo = wp.vec3(-g.half_x, 0.0, -g.half_z)
            g.hi = wp.vec3(g.half_x, 0.0, g.half_z)
        else:
            if mesh is None:
                raise ValueError(f"workpiece kind {kind!r} needs mesh (vertices, triangles)")
            verts, tris = mesh
            self.mesh = wp.Mesh(points=wp.array(np.asarray(verts, np.float32), dtype=wp.vec3, device=device),
                                indices=wp.array(np.asarray(tris, np.int32).ravel(), dtype=wp.int32, device=device))
            g.kind = 1
            g.mesh = self.mesh.id
            g.lo = wp.vec3(*np.asarray(verts).min(axis=0).tolist())
            g.hi = wp.vec3(*np.asarray(verts).max(axis=0).tolist())
            self.vertices, self.triangles = np.asarray(verts), np.asarray(tris)
        self.geometry = g
        self.pose = wp.array([wp.transform(wp.vec3(*[float(v) for v in position]), wp.quat(*self.orientation_xyzw))],
                             dtype=wp.transform, device=device)
        self.velocity = wp.zeros(1, dtype=wp.vec3, device=device)

    def set_pose(self, position, velocity=(0.0, 0.0, 0.0)) -> None:
        """Host: place the workpiece origin at ``position`` [m] moving at ``velocity`` [m/s]."""
        self.pose.assign([wp.transform(wp.vec3(*[float(v) for v in position]), wp.quat(*self.orientation_xyzw))])
        self.velocity.assign([wp.vec3(*[float(v) for v in velocity])])

    @property
    def position(self) -> np.ndarray:
        return np.asarray(self.pose.numpy()[0][:3], dtype=float)


def workpiece_from_scene(scene, *, device="cpu", orientation_xyzw=(0.0, 0.0, 0.0, 1.0), position=(0, 0, 0),
                         base_dir: str | Path | None = None) -> Workpiece:
    """The scene's workpiece (plate, height field or mesh) on ``device``."""
    w = scene.workpiece
    common = dict(size=w.size, thickness=w.thickness, orientation_xyzw=orientation_xyzw, position=position,
                  device=device)
    if w.kind == "plate":
        return Workpiece(kind="plate", **common)
    if w.kind == "heightfield":
        hf = w.heightfield
        if hf.file:
            path = Path(hf.file)
            if not path.is_absolute() and base_dir is not None:
                path = Path(base_dir) / path
            if not path.exists():
                raise UserError(f"workpiece.heightfield.file = {hf.file!r}: no such file")
            data = np.load(path)
            if "height" not in data or "pitch" not in data:
                raise UserError(f"workpiece.heightfield.file = {hf.file!r}: expected arrays 'height' [m] "
                                f"(rows along z, cols along x) and 'pitch' [m]")
            h, pitch = np.asarray(data["height"], float), float(data["pitch"])
            origin = (-(h.shape[1] - 1) * pitch / 2, -(h.shape[0] - 1) * pitch / 2)
        else:
            pitch = hf.pitch
            h = heightfield_from_features(w.size, pitch, hf.features)
            origin = (-w.size[0] / 2, -w.size[1] / 2)
        return Workpiece(kind="heightfield", mesh=heightfield_mesh(h, pitch=pitch, origin=origin), **common)
    if w.mesh.file:
        path = Path(w.mesh.file)
        if not path.is_absolute() and base_dir is not None:
            path = Path(base_dir) / path
        return Workpiece(kind="mesh", mesh=read_stl(path), **common)
    return Workpiece(kind="mesh", mesh=plate_mesh(w.size, cells=(8, 8)), **common)


# ----------------------------------------------------------------------------- motion


class WorkpieceDriver:
    """Moves a :class:`Workpiece` along piecewise-linear keyframes in sim time (device side).

    ``time``: the device array (1,) holding the sim time [s] at the start of the step (the sensors
    advance it). Keyframes: ``set_keyframes(times (k,), positions (k, 3))`` on the host, k <= 64.
    """

    def __init__(self, workpiece: Workpiece, time, *, clearance_check=None):
        self.workpiece = workpiece
        self.time = time
        dev = workpiece.device
        self.key_t = wp.zeros(KEYFRAME_CAPACITY, dtype=wp.float64, device=dev)
        self.key_p = wp.zeros(KEYFRAME_CAPACITY, dtype=wp.vec3, device=dev)
        self.key_count = wp.zeros(1, dtype=wp.int32, device=dev)
        self.rot = wp.quat(*workpiece.orientation_xyzw)
        self.clearance_check = clearance_check
        self.adds_forces = False  #: moves the workpiece, adds no force (the solver's accumulator flag)
        self.launched: dict[str, int] = {}
        #: the sensors' step-end kernel moves the workpiece (Sensors.drive): eval launches nothing,
        #: begin() places it once before a run of substeps
        self.at_step_end = False
        self.set_keyframes([0.0], [workpiece.position])

    def set_keyframes(self, times, positions) -> None:
        t = np.asarray(times, dtype=np.float64).reshape(-1)
        p = np.asarray(positions, dtype=np.float32).reshape(-1, 3)
        if len(t) != len(p) or not 1 <= len(t) <= KEYFRAME_CAPACITY:
            raise ValueError(f"keyframes: {len(t)} times and {len(p)} positions, expected 1..{KEYFRAME_CAPACITY} of each")
        if np.any(np.diff(t) <= 0):
            raise ValueError("keyframe times must increase strictly")
        if self.clearance_check is not None:
            for pos in p:
                self.clearance_check(pos)
        kt = np.zeros(KEYFRAME_CAPACITY, np.float64)
        kp = np.zeros((KEYFRAME_CAPACITY, 3), np.float32)
        kt[:len(t)], kp[:len(p)] = t, p
        self.key_t.assign(kt)
        self.key_p.assign(kp)
        self.key_count.assign(np.array([len(t)], np.int32))

    def _drive(self) -> None:
        wp.launch(kw.drive_kernel, dim=1, inputs=[self.time, self.key_t, self.key_p, self.key_count, self.rot],
                  outputs=[self.workpiece.pose, self.workpiece.velocity], device=self.workpiece.device)

    def eval(self, model, state, control, dt):
        if not self.at_step_end:
            self._drive()
        self.launched["workpiece_drive"] = self.launched.get("workpiece_drive", 0) + 1

    def begin(self, model, state) -> None:
        """Moved at the end of every step (``at_step_end``): place the workpiece for the sim time
        now, before a run of substeps (keyframes, time or pose may have changed on the host)."""
        if self.at_step_end:
            self._drive()
