"""Contact laws, their coefficients and the contact force evaluators (docs/physics.md section 3).

Two evaluators plug into the solver (``solver.add_force_evaluator``):

- :class:`WorkpieceContacts`: every element against the workpiece (plane fast path or triangle
  mesh); history ``delta0``/``xi`` per element (one workpiece contact per element).
- :class:`FilamentContacts`: element-element contacts between filaments and within a filament more
  than one joint apart, from a Verlet neighbour list built with ``wp.HashGrid`` in the hub
  (rotating) frame, rebuilt on the device (``wp.capture_if``) only when an element end moved more
  than ``skin / 2`` there; history in ``contact_slots`` slots per element keyed by partner id.

Both only launch kernels in ``eval`` (graph capturable, no host reads) and record what they launch
in ``launched`` (kernel name -> count) so tests can check that a switched-off effect ran nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
import warp as wp

from brush_sim.dem import kernels_contact as kc
from brush_sim.dem import kernels_workpiece as kw
from brush_sim.errors import UserError
from brush_sim.mechanics import unloading_stiffness

__all__ = [
    "ContactLaw",
    "ContactGeometry",
    "ContactSettings",
    "restitution_damping_ratio",
    "make_params",
    "WorkpieceContacts",
    "FilamentContacts",
]


class ContactLaw(str, Enum):
    HYSTERETIC = "hysteretic"  #: Walton-Braun normal + linear spring Coulomb limit (seed 1)
    SPRING_DASHPOT = "spring_dashpot"  #: seed 2 eq. 5-6


class ContactGeometry(str, Enum):
    CAPSULE = "capsule"  #: segment of the element axis with radius r
    SPHERE = "sphere"  #: one sphere of radius r at each element's distal end (cheaper)


@dataclass(frozen=True, kw_only=True)
class ContactSettings:
    """Everything the contact kernels need, in SI units."""

    law: ContactLaw = ContactLaw.HYSTERETIC
    geometry: ContactGeometry = ContactGeometry.CAPSULE
    k_workpiece: float  #: K_L element-workpiece [N/m]
    k_filament: float  #: K_L element-element [N/m]
    restitution: float = 0.5  #: e [-]; K_U = K_L / e^2 (hysteretic) or the dashpot ratio (spring-dashpot)
    tangential_ratio: float = 0.8  #: r_t: K_t = r_t K_L [-]
    mu_workpiece: float = 0.3  #: [-]
    mu_filament: float = 0.3  #: [-]
    friction: bool = True  #: tangential forces and history at all
    inter_filament: bool = True  #: element-element contacts at all (between filaments and/or within one)
    pair_mask: int = 3  #: which element-element pairs: 1 between filaments, 2 within a filament (self-contact)
    slots: int = 8  #: history slots per element for element-element contacts
    neighbor_capacity: int = 48  #: neighbour-list entries (j > i) per element
    skin: float = 0.2e-3  #: Verlet skin [m]
    filament_radius_scale: float = 1.0  #: element-element contact radius / element radius [-]

    def __post_init__(self):
        if not 0.0 < self.restitution <= 1.0:
            raise UserError(f"model.restitution = {self.restitution}: expected 0 < e <= 1")
        if not 1 <= self.slots <= 31:
            raise UserError(f"model.contact_slots = {self.slots}: expected 1..31")
        for name in ("k_workpiece", "k_filament"):
            if not getattr(self, name) > 0.0:
                raise UserError(f"contact stiffness {name} = {getattr(self, name)}: expected > 0 N/m")

    @property
    def k_unload_max(self) -> float:
        """The stiffest contact spring [N/m], for the critical time step (``sqrt(m / K_U)``)."""
        k = max(self.k_workpiece, self.k_filament)
        if self.law == ContactLaw.HYSTERETIC:
            return unloading_stiffness(loading_stiffness=k, restitution=self.restitution)
        return k


def restitution_damping_ratio(e: float) -> float:
    """Damping ratio of a linear spring-dashpot with restitution ``e``: ``-ln e / sqrt(pi^2 + ln^2 e)``."""
    if e >= 1.0:
        return 0.0
    le = math.log(e)
    return -le / math.sqrt(math.pi**2 + le * le)


def make_params(s: ContactSettings, *, workpiece: bool) -> kc.ContactParams:
    """The kernel struct for the element-workpiece (``workpiece=True``) or element-element law."""
    p = kc.ContactParams()
    p.law = 0 if s.law == ContactLaw.HYSTERETIC else 1
    p.k_load = float(s.k_workpiece if workpiece else s.k_filament)
    p.k_unload = unloading_stiffness(loading_stiffness=p.k_load, restitution=s.restitution)
    p.zeta = restitution_damping_ratio(s.restitution)
    p.t_ratio = float(s.tangential_ratio)
    p.mu = float(s.mu_workpiece if workpiece else s.mu_filament)
    p.friction = 1 if s.friction else 0
    p.geometry = 0 if s.geometry == ContactGeometry.CAPSULE else 1
    p.radius_scale = 1.0 if workpiece else float(s.filament_radius_scale)
    return p


def _tip_flags(model) -> np.ndarray:
    idx = model.element_index.numpy()
    fil = model.element_filament.numpy()
    counts = model.filament_element_count.numpy()
    return (idx == counts[fil] - 1).astype(np.int32)


class WorkpieceContacts:
    """Element-workpiece contact force evaluator (adds into ``state.f`` / ``state.t``)."""

    def __init__(self, model, settings: ContactSettings, workpiece, sensors, *, device=None):
        self.device = device or model.element_radius.device
        self.settings = settings
        self.workpiece = workpiece
        self.sensors = sensors
        self.params = make_params(settings, workpiece=True)
        n = model.element_count
        self.active = wp.zeros(n, dtype=wp.int32, device=self.device)
        self.delta0 = wp.zeros(n, dtype=float, device=self.device)
        # no tangential history without friction
        self.xi = wp.zeros(n if settings.friction else 1, dtype=wp.vec3, device=self.device)
        self.is_tip = wp.array(_tip_flags(model), dtype=wp.int32, device=self.device)
        self.launched: dict[str, int] = {}

    def eval(self, model, state, control, dt):
        wpc = self.workpiece
        wp.launch(kw.workpiece_contact_kernel, dim=model.element_count,
                  inputs=[state.x, state.q, state.v, state.w, model.element_radius, model.element_half_length,
                          model.element_mass, model.element_filament, self.is_tip, wpc.pose, wpc.velocity,
                          wpc.geometry, self.params, float(dt), self.active, self.delta0, self.xi,
                          self.sensors.arrays],
                  outputs=[state.f, state.t], device=self.device)
        self.launched["workpiece_contact"] = self.launched.get("workpiece_contact", 0) + 1


class FilamentContacts:
    """Element-element contact force evaluator with a hub-frame Verlet neighbour list."""

    def __init__(self, model, settings: ContactSettings, sensors, workpiece, *, device=None):
        if not settings.inter_filament:
            raise ValueError("FilamentContacts built with inter_filament off: do not register it")
        self.device = device or model.element_radius.device
        self.settings = settings
        self.sensors = sensors
        self.workpiece = workpiece
        self.params = make_params(settings, workpiece=False)
        n = model.element_count
        r_max = float(model.element_radius.numpy().max())
        h_max = float(model.element_half_length.numpy().max())
        if settings.geometry == ContactGeometry.CAPSULE:
            self.query_radius = 2.0 * h_max + 2.0 * r_max + settings.skin
        else:
            self.query_radius = 2.0 * h_max + 2.0 * r_max + settings.skin  # distal ends, centres 2h apart at most
        self.skin = settings.skin
        dim = 128 if n > 20000 else 64
        self.grid = wp.HashGrid(dim, dim, dim, device=self.device)
        self.grid.reserve(n)
        self.centers_hub = wp.zeros(n, dtype=wp.vec3, device=self.device)
        big = np.full((n, 3), 1.0e6, dtype=np.float32)
        self.ref_a = wp.array(big, dtype=wp.vec3, device=self.device)
        self.ref_b = wp.array(big, dtype=wp.vec3, device=self.device)
        self.flag = wp.zeros(1, dtype=wp.int32, device=self.device)
        self.nbr = wp.zeros((n, settings.neighbor_capacity), dtype=wp.int32, device=self.device)
        self.nbr_count = wp.zeros(n, dtype=wp.int32, device=self.device)
        self.partner = wp.full((n, settings.slots), -1, dtype=wp.int32, device=self.device)
        self.offset = wp.zeros((n, settings.slots), dtype=float, device=self.device)  # pinned initial overlaps [m]
        self.delta0 = wp.zeros((n, settings.slots), dtype=float, device=self.device)
        self.xi = wp.zeros((n, settings.slots) if settings.friction else (1, 1), dtype=wp.vec3, device=self.device)
        self.is_tip = wp.array(_tip_flags(model), dtype=wp.int32, device=self.device)
        self.launched: dict[str, int] = {}

    def pin_initial_overlaps(self, model, state) -> dict:
        """Give every pair that overlaps in ``state`` a pinned slot with that overlap as offset (host
        call before running). Returns ``{"pinned_pairs", "unpinned_pairs", "pinned_max_overlap" [m]}``."""
        # the hash grid needs the hub-frame centres; before the first step they are still zero, which put
        # every element into one cell (an all-pairs search: minutes for the 81,880-element seed-1 tool)
        wp.launch(kc.hub_frame_check_kernel, dim=model.element_count,
                  inputs=[state.x, state.q, model.element_half_length, state.hub_angle, self.ref_a, self.ref_b,
                          0.5 * self.skin],
                  outputs=[self.centers_hub, self.flag], device=self.device)
        self._rebuild(model, state)
        counts = wp.zeros(2, dtype=wp.int32, device=self.device)
        worst = wp.zeros(1, dtype=float, device=self.device)
        wp.launch(kc.pin_initial_overlaps_kernel, dim=model.element_count,
                  inputs=[state.x, state.q, model.element_radius, model.element_half_length, self.is_tip,
                          self.nbr, self.nbr_count, self.params],
                  outputs=[self.partner, self.offset, counts, worst], device=self.device)
        c = counts.numpy()
        return {"pinned_pairs": int(c[0]), "unpinned_pairs": int(c[1]), "pinned_max_overlap": float(worst.numpy()[0])}

    def after_graph(self, model, state) -> None:
        """Between CUDA graph replays: rebuild the neighbour list if any substep flagged it (one
        host read per graph). Only graphs captured on CUDA defer the rebuild (see `eval`)."""
        if not wp.get_device(self.device).is_cuda:
            return
        if int(self.flag.numpy()[0]):
            self._rebuild(model, state)
            self.flag.zero_()

    def set_radius_scale(self, scale: float) -> None:
        """Element-element contact radius / element radius (before the first step)."""
        self.params.radius_scale = float(scale)

    def _count(self, name):
        self.launched[name] = self.launched.get(name, 0) + 1

    def _rebuild(self, model, state):
        self.grid.build(self.centers_hub, self.query_radius)
        wp.launch(kc.build_neighbors_kernel, dim=model.element_count,
                  inputs=[self.grid.id, state.x, state.q, model.element_radius, model.element_half_length,
                          model.element_filament, model.element_index, model.element_kinematic, state.hub_angle,
                          self.centers_hub,
                          float(self.query_radius), float(self.skin),
                          int(self.params.geometry), float(self.params.radius_scale), int(self.settings.pair_mask)],
                  outputs=[self.nbr, self.nbr_count, self.ref_a, self.ref_b, self.sensors.arrays.counters],
                  device=self.device)

    def eval(self, model, state, control, dt):
        # While a CUDA graph is captured the rebuild cannot be a conditional node: HashGrid.build
        # sorts with temporary device memory, and memory-allocation nodes are not allowed inside
        # conditional bodies (graph instantiation fails with "invalid argument"). There the flag
        # accumulates over the graph's substeps and `after_graph` rebuilds between replays, if
        # needed; the skin covers the lag (relative motion in the hub frame over one graph is far
        # below skin/2 at seed-1 speeds: 32 x 60 ns x 30 m/s = 58 um vs 100 um).
        deferred = wp.get_device(self.device).is_cuda and wp.get_device(self.device).is_capturing
        if not deferred:
            self.flag.zero_()
        wp.launch(kc.hub_frame_check_kernel, dim=model.element_count,
                  inputs=[state.x, state.q, model.element_half_length, state.hub_angle, self.ref_a, self.ref_b,
                          0.5 * self.skin],
                  outputs=[self.centers_hub, self.flag], device=self.device)
        self._count("hub_frame_check")
        if not deferred:
            wp.capture_if(self.flag, on_true=self._rebuild, model=model, state=state)
        self._count("neighbor_rebuild_branch")
        wp.launch(kc.element_contact_kernel, dim=model.element_count,
                  inputs=[state.x, state.q, state.v, state.w, model.element_radius, model.element_half_length,
                          model.element_mass, self.is_tip, self.nbr, self.nbr_count, self.params, float(dt),
                          self.partner, self.offset, self.delta0, self.xi, self.workpiece.pose, self.sensors.arrays],
                  outputs=[state.f, state.t], device=self.device)
        self._count("element_contact")
