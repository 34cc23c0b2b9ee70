"""`FilamentBuilder`: packs filaments into contiguous element arrays and finalizes a `Model`.

Layout (PyElastica style): filament ``f`` owns elements ``filament_start[f] ..
filament_start[f] + filament_element_count[f] - 1``, element index 0 at the root.
Joint ``i`` (one per element) joins element ``i`` to its parent: element ``i - 1``, or the
hub anchor for a root element. Joint stiffnesses follow :func:`brush_sim.mechanics.joint_stiffness`
(the clamp joint, hub to the first free element, bends with ``2 E I / L``); each mode is damped
with ``c = 2 zeta sqrt(k m_eff)``, ``m_eff`` the reduced mass (inertia) of the two sides, the
element's own mass (inertia) at the clamp.

Roots and directions are given in the hub frame (the ``brush_tool`` frame at hub angle 0:
spindle axis = z). Host-side quaternion helpers (re-exported here) live in :mod:`brush_sim.dem.quat`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from brush_sim import mechanics
from brush_sim.dem import flags
from brush_sim.dem.quat import (quat_conjugate, quat_from_axis_angle, quat_from_z, quat_multiply, quat_rotate,
                                quat_rotation_vector)
from brush_sim.materials import Material, get_material

__all__ = ["FilamentBuilder", "FilamentSpec", "quat_from_z", "quat_multiply", "quat_rotate",
           "quat_conjugate", "quat_from_axis_angle", "quat_rotation_vector"]


@dataclass(frozen=True, kw_only=True)
class FilamentSpec:
    """What one `add_filament(s)` call asked for (shared by the filaments it made)."""

    length: float  #: filament length l_f [m]
    diameter: float  #: filament diameter d_f [m]
    element_count: int  #: rigid elements n_f
    material: Material
    fixed_root_elements: int  #: root elements moving rigidly with the hub
    damping_ratio: float  #: joint damping ratio zeta [-]
    filament_count: int  #: how many filaments have this spec


# ---------------------------------------------------------------- builder
class FilamentBuilder:
    """Collects filaments; `finalize(device)` packs them into a `Model`.

    ``damping_ratio`` is the default joint damping ratio zeta [-] of filaments added later.
    """

    def __init__(self, *, damping_ratio: float = 0.0) -> None:
        self.damping_ratio = float(damping_ratio)
        self._blocks: list[dict] = []
        self.specs: list[FilamentSpec] = []

    @property
    def filament_count(self) -> int:
        return sum(s.filament_count for s in self.specs)

    def add_filament(self, *, root, direction, length: float, diameter: float, element_count: int,
                     material: Material | str, fixed_root_elements: int = 0,
                     damping_ratio: float | None = None) -> int:
        """Add one filament clamped at ``root`` [m] pointing along ``direction``; returns its index."""
        first = self.filament_count
        self.add_filaments(roots=np.reshape(root, (1, 3)), directions=np.reshape(direction, (1, 3)),
                           length=length, diameter=diameter, element_count=element_count,
                           material=material, fixed_root_elements=fixed_root_elements,
                           damping_ratio=damping_ratio)
        return first

    def add_filaments(self, *, roots, directions, length: float, diameter: float, element_count: int,
                      material: Material | str, fixed_root_elements: int = 0,
                      damping_ratio: float | None = None) -> range:
        """Add N filaments sharing length [m], diameter [m], element count and material.

        ``roots`` (N, 3) [m] and ``directions`` (N, 3) (normalized here) in the hub frame.
        Returns the range of the new filament indices.
        """
        roots = np.asarray(roots, dtype=np.float64).reshape(-1, 3)
        dirs = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        if roots.shape != dirs.shape:
            raise ValueError(f"add_filaments: roots {roots.shape} and directions {dirs.shape} differ; "
                             "expected two (N, 3) arrays")
        norms = np.linalg.norm(dirs, axis=1)
        if np.any(norms < 1e-12) or not np.all(np.isfinite(norms)):
            raise ValueError("add_filaments: every direction must be a finite non-zero vector")
        if not (length > 0 and diameter > 0):
            raise ValueError(f"add_filaments: length {length} m and diameter {diameter} m must be > 0")
        element_count = int(element_count)
        fixed_root_elements = int(fixed_root_elements)
        if element_count < 1 or not 0 <= fixed_root_elements < element_count:
            raise ValueError(f"add_filaments: element_count {element_count} must be >= 1 and "
                             f"fixed_root_elements {fixed_root_elements} in [0, element_count)")
        mat = get_material(material) if isinstance(material, str) else material
        zeta = self.damping_ratio if damping_ratio is None else float(damping_ratio)
        if zeta < 0:
            raise ValueError(f"add_filaments: damping_ratio {zeta} must be >= 0")
        first = self.filament_count
        spec = FilamentSpec(length=float(length), diameter=float(diameter), element_count=element_count,
                            material=mat, fixed_root_elements=fixed_root_elements, damping_ratio=zeta,
                            filament_count=len(roots))
        self.specs.append(spec)
        self._blocks.append({"roots": roots, "dirs": dirs / norms[:, None], "spec": spec})
        return range(first, first + len(roots))

    # ------------------------------------------------------------ packing
    def pack(self) -> dict[str, np.ndarray]:
        """All model arrays as numpy (host) arrays; see `Model` for names, shapes and units."""
        if not self._blocks:
            raise ValueError("FilamentBuilder: no filaments were added")
        cols: dict[str, list[np.ndarray]] = {k: [] for k in (
            "element_filament", "element_index", "element_mass", "element_inertia", "element_radius",
            "element_half_length", "element_kinematic", "element_rest_x", "element_rest_q",
            "joint_stiffness", "joint_damping", "filament_element_count", "filament_root",
            "filament_root_q", "filament_direction", "filament_length")}
        fil0 = 0
        for blk in self._blocks:
            spec: FilamentSpec = blk["spec"]
            roots, dirs = blk["roots"], blk["dirs"]
            nf, n = len(roots), spec.element_count
            mat = spec.material
            el = mechanics.element_properties(length=spec.length, diameter=spec.diameter,
                                              element_count=n, density=mat.rho)
            k_in = mechanics.joint_stiffness(E=mat.E, nu=mat.nu, diameter=spec.diameter,
                                             element_length=el.length, clamp=False)
            k_cl = mechanics.joint_stiffness(E=mat.E, nu=mat.nu, diameter=spec.diameter,
                                             element_length=el.length, clamp=True)
            idx = np.arange(n)
            clamp = idx <= spec.fixed_root_elements  # joints at or below the first free element
            k = np.where(clamp[:, None], [[k_cl.axial, k_cl.shear, k_cl.bending, k_cl.torsion]],
                         [[k_in.axial, k_in.shear, k_in.bending, k_in.torsion]])
            m_full = np.array([el.mass, el.mass, el.inertia_perp, el.inertia_axial])
            m_eff = np.where(clamp[:, None], m_full[None, :], 0.5 * m_full[None, :])
            c = 2.0 * spec.damping_ratio * np.sqrt(k * m_eff)
            # orientations as the device stores them (float32), and the centers along *their* axis,
            # so that the rest pose is an exact equilibrium of the joints on the device
            q0 = quat_from_z(dirs).astype(np.float32).astype(np.float64)  # (nf, 4)
            axis = quat_rotate(q0, np.array([0.0, 0.0, 1.0]))
            s = (idx + 0.5) * el.length  # element centers along the filament [m]
            rest_x = roots[:, None, :] + s[None, :, None] * axis[:, None, :]
            cols["element_filament"].append(np.repeat(np.arange(fil0, fil0 + nf), n))
            cols["element_index"].append(np.tile(idx, nf))
            cols["element_mass"].append(np.full(nf * n, el.mass))
            cols["element_inertia"].append(np.tile([el.inertia_perp, el.inertia_perp, el.inertia_axial],
                                                   (nf * n, 1)))
            cols["element_radius"].append(np.full(nf * n, 0.5 * spec.diameter))
            cols["element_half_length"].append(np.full(nf * n, 0.5 * el.length))
            cols["element_kinematic"].append(np.tile((idx < spec.fixed_root_elements).astype(np.int32), nf))
            cols["element_rest_x"].append(rest_x.reshape(-1, 3))
            cols["element_rest_q"].append(np.repeat(q0, n, axis=0))
            cols["joint_stiffness"].append(np.tile(k, (nf, 1)))
            cols["joint_damping"].append(np.tile(c, (nf, 1)))
            cols["filament_element_count"].append(np.full(nf, n))
            cols["filament_root"].append(roots)
            cols["filament_root_q"].append(q0)
            cols["filament_direction"].append(dirs)
            cols["filament_length"].append(np.full(nf, spec.length))
            fil0 += nf
        out = {k: np.concatenate(v) for k, v in cols.items()}
        counts = out["filament_element_count"]
        out["filament_start"] = np.concatenate([[0], np.cumsum(counts)[:-1]])
        n_of = counts[out["element_filament"]]
        out["element_flags"] = (np.where(out["element_kinematic"] != 0, flags.KINEMATIC, 0)
                                | np.where(out["element_index"] == 0, flags.ROOT, 0)
                                | np.where(out["element_index"] == n_of - 1, flags.TIP, 0)).astype(np.int32)
        out["element_inv_mass"] = 1.0 / out["element_mass"]
        out["element_inv_inertia"] = 1.0 / out["element_inertia"]
        return out

    def finalize(self, device: str | None = "cpu"):
        """An immutable `Model` on ``device`` ("cpu", "cuda", "cuda:0", ...)."""
        from brush_sim.dem.model import Model

        return Model.from_arrays(self.pack(), specs=tuple(self.specs), device=device)
