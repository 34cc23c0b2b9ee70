"""`Model`: the immutable (time-invariant) part of a filament DEM, as contiguous Warp arrays.

Per element (shape ``(element_count,)``):
- ``element_filament`` int32, owning filament; ``element_index`` int32, 0 = root element;
- ``element_mass`` float32 [kg]; ``element_inertia`` vec3 [kg m^2], body-frame diagonal
  (perp, perp, axial); ``element_radius`` float32 [m]; ``element_half_length`` float32 [m];
- ``element_kinematic`` int32, 1 for fixed root elements (they move rigidly with the hub);
  ``element_flags`` int32 (bit 1 kinematic, 2 root, 4 tip), ``element_inv_mass`` [1/kg] and
  ``element_inv_inertia`` vec3 [1/(kg m^2)] are derived copies for the kernels;
- ``element_rest_x`` vec3 [m] and ``element_rest_q`` quat: rest pose in the hub frame;
- ``joint_stiffness`` vec4 (axial [N/m], shear [N/m], bending [N m/rad], torsion [N m/rad]) and
  ``joint_damping`` vec4 (same modes, [N s/m], [N m s/rad]) of the joint at the element's root end.

Per filament (shape ``(filament_count,)``): ``filament_start``, ``filament_element_count`` int32;
``filament_root`` vec3 [m] and ``filament_root_q`` quat (hub-frame clamp anchor; the anchor frame's
z is the filament direction); ``filament_direction`` vec3; ``filament_length`` float32 [m].

Element body frame: local z along the element axis (root -> tip); element ``i`` spans
``x -+ half_length * axis``. World frame = ``brush_tool`` frame; the hub rotates about its z.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Model", "warp_device"]

_DTYPES = {
    "element_filament": "int32", "element_index": "int32", "element_mass": "float32",
    "element_inertia": "vec3", "element_radius": "float32", "element_half_length": "float32",
    "element_kinematic": "int32", "element_flags": "int32", "element_inv_mass": "float32",
    "element_inv_inertia": "vec3", "element_rest_x": "vec3", "element_rest_q": "quat",
    "joint_stiffness": "vec4", "joint_damping": "vec4", "filament_start": "int32",
    "filament_element_count": "int32", "filament_root": "vec3", "filament_root_q": "quat",
    "filament_direction": "vec3", "filament_length": "float32",
}


def warp_device(device: str | None):
    """The Warp device named ``device`` ("cpu", "cuda", "cuda:1"; None = Warp's default).

    Raises `ParameterError` ("device"; not Warp's RuntimeError/ValueError) for an unknown name or a device
    this machine lacks, naming the devices it has.
    """
    import warp as wp

    from brush_sim.errors import ParameterError

    # no start-up banner on stdout (--json, tables); Warp 1.19 has no config.quiet
    level, wp.config.log_level = wp.config.log_level, max(wp.config.log_level, wp.LOG_WARNING)
    try:
        wp.init()
    finally:
        wp.config.log_level = level
    try:
        return wp.get_device(device)
    except (RuntimeError, ValueError) as exc:
        raise ParameterError("device", f"{device}: {exc}; devices here: "
                        f"{', '.join(d.alias for d in wp.get_devices())}") from None


@dataclass(frozen=True, kw_only=True, eq=False)
class Model:
    """Time-invariant filament arrays on one device; make it with `FilamentBuilder.finalize`."""

    device: str
    element_count: int
    filament_count: int
    specs: tuple  #: the builder's `FilamentSpec` per add call (host)
    element_filament: object
    element_index: object
    element_mass: object
    element_inertia: object
    element_radius: object
    element_half_length: object
    element_kinematic: object
    element_flags: object  #: int32 bits: 1 kinematic, 2 root (index 0), 4 tip (kernels_rod.FLAG_*)
    element_inv_mass: object  #: 1 / element_mass [1/kg]
    element_inv_inertia: object  #: 1 / element_inertia, component-wise [1/(kg m^2)]
    element_rest_x: object
    element_rest_q: object
    joint_stiffness: object
    joint_damping: object
    filament_start: object
    filament_element_count: object
    filament_root: object
    filament_root_q: object
    filament_direction: object
    filament_length: object
    host: dict = field(repr=False)  #: numpy copies of the arrays above (float64 where float)

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], *, specs: tuple, device: str | None) -> "Model":
        import warp as wp

        dev = warp_device(device)
        dtypes = {"int32": wp.int32, "float32": wp.float32, "vec3": wp.vec3, "vec4": wp.vec4,
                  "quat": wp.quat}
        dev_arrays = {}
        for name, kind in _DTYPES.items():
            a = arrays[name]
            a = a.astype(np.int32) if kind == "int32" else a.astype(np.float32)
            dev_arrays[name] = wp.array(a, dtype=dtypes[kind], device=dev)
        return cls(device=str(dev), element_count=int(len(arrays["element_mass"])),
                   filament_count=int(len(arrays["filament_start"])), specs=tuple(specs),
                   host={k: np.array(v) for k, v in arrays.items()}, **dev_arrays)

    # ------------------------------------------------------------ factories
    def state(self, *, hub_angle: float = 0.0, hub_speed: float = 0.0):
        """A `State` in the rest pose turned by ``hub_angle`` [rad], in rigid rotation at
        ``hub_speed`` [rad/s] about the spindle axis (z)."""
        from brush_sim.dem.state import State

        return State.rigid(self, hub_angle=hub_angle, hub_speed=hub_speed)

    def control(self, *, hub_speed: float = 0.0, tip_loads: bool = False):
        """A `Control` with hub speed [rad/s]; ``tip_loads`` allocates per-filament tip force/torque."""
        from brush_sim.dem.state import Control

        return Control(self, hub_speed=hub_speed, tip_loads=tip_loads)

    # ------------------------------------------------------------ host helpers
    def filament_elements(self, filament: int) -> slice:
        """Slice of the element arrays that belongs to ``filament``."""
        s = int(self.host["filament_start"][filament])
        return slice(s, s + int(self.host["filament_element_count"][filament]))

    @property
    def tip_elements(self) -> np.ndarray:
        """Element index (int, (filament_count,)) of each filament's tip element."""
        return (self.host["filament_start"] + self.host["filament_element_count"] - 1).astype(np.int64)
