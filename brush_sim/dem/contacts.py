"""Contact laws, their coefficients and the contact force evaluators (docs/physics.md section 3).

Two evaluators plug into the solver (``solver.add_force_evaluator``):

- :class:`WorkpieceContacts`: every element against the workpiece (plane fast path or triangle
  mesh); history ``delta0``/``xi`` per element (one workpiece contact per element).
- :class:`FilamentContacts`: element-element contacts between filaments and within a filament more
  than one joint apart, from a CSR pair list with a Verlet skin, searched with ``wp.HashGrid`` in
  the hub (rotating) frame and refreshed on the device only around the elements whose ends moved
  more than ``skin / 4`` there (between CUDA graph replays, or ``wp.capture_if`` on CPU); history
  with each pair. (:class:`SlotFilamentContacts`: the slot table it replaced, for the benchmark.)

Both only launch kernels in ``eval`` (graph capturable, no host reads) and record what they launch
in ``launched`` (kernel name -> count) so tests can check that a switched-off effect ran nothing.
Both can fold per-element work into the rod kernels (``fold_into``, brush_sim.dem.kernels_terms):
the workpiece contact entirely, the pair list its rebuild check (and contact clock); a folded
term is still recorded under its name in ``launched``, as evaluated inside the rod kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
import warp as wp

from brush_sim.dem import flags
from brush_sim.dem import kernels_contact as kc
from brush_sim.dem import kernels_fpairs as kfp
from brush_sim.dem import kernels_sensor as ks
from brush_sim.dem import kernels_workpiece as kw
from brush_sim.errors import ParameterError, UserError
from brush_sim.mechanics import unloading_stiffness

__all__ = [
    "ContactLaw",
    "ContactGeometry",
    "ContactSettings",
    "restitution_damping_ratio",
    "make_params",
    "WorkpieceContacts",
    "FilamentContacts",
    "SlotFilamentContacts",
    "ScanFilamentContacts",
    "GatherFilamentContacts",
    "lag_graph_steps",
]


#: how filaments that overlap at t = 0 interact (ContactSettings.initial_overlaps, model.initial_overlaps)
INITIAL_OVERLAP_RULES = ("pin", "exclude")
#: offset [m] of an excluded pair in the fixed prefix of the pair list: its overlap minus this is
#: never positive, so it never touches, and being in the prefix keeps it out of every rebuild's search
EXCLUDED_OFFSET = 1.0e3
#: "exclude": pairs closer than (r_i + r_j) x (1 + this) at t = 0 count as touching [-]
EXCLUDE_TOUCH_TOLERANCE = 1.0e-3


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
    neighbor_capacity: int = 48  #: neighbour-list entries (j > i) per element (slot path)
    pair_capacity: int | None = None  #: searched pairs the CSR list holds (None: 2x the initial list + 2 per element)
    skin: float = 0.2e-3  #: Verlet skin [m]
    separation_gap: float = 0.1  #: a pair has separated once its gap exceeds this x the element radius [-]
    separation_time: float = 0.625e-3  #: ... for longer than this [s] (a quarter period of f1 = 400 Hz, seed 1)
    filament_radius_scale: float = 1.0  #: element-element contact radius / element radius [-]
    #: filaments that overlap at t = 0: "pin" (each overlapping element pair keeps its initial overlap
    #: as a force-free offset) or "exclude" (the two filaments never contact each other: one bundle)
    initial_overlaps: str = "pin"

    def __post_init__(self):
        if self.initial_overlaps not in INITIAL_OVERLAP_RULES:
            raise UserError(f"model.initial_overlaps = {self.initial_overlaps!r}: allowed: "
                            f"{', '.join(INITIAL_OVERLAP_RULES)}")
        if not 0.0 < self.restitution <= 1.0:
            raise UserError(f"model.restitution = {self.restitution}: expected 0 < e <= 1")
        if not self.separation_gap > 0.0 or not self.separation_time >= 0.0:
            raise UserError(f"contact separation gap {self.separation_gap} (x r) and time {self.separation_time} s: "
                            "expected gap > 0 and time >= 0")
        if not self.skin > 0.0:
            raise UserError(f"model.verlet_skin = {self.skin}: expected > 0 m")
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
    """1 for the last element of each filament (``flags.TIP``), else 0."""
    if getattr(model, "element_flags", None) is not None:
        return ((model.element_flags.numpy() & flags.TIP) != 0).astype(np.int32)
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
        self.folded = False  #: the rod kernels evaluate the contact (fold_into); eval launches nothing

    @property
    def adds_forces(self) -> bool:
        """Adds into state.f/t (the solver's accumulator flag): not once folded."""
        return not self.folded

    def fold_into(self, terms, model) -> bool:
        """Hand the contact to the rod kernels (brush_sim.dem.kernels_terms): same law
        (kernels_workpiece.workpiece_term), history and sensors, no launch of its own."""
        wpc = self.workpiece
        terms.workpiece_on = 1
        terms.geometry = wpc.geometry
        terms.params = self.params
        terms.pose = wpc.pose
        terms.pose_velocity = wpc.velocity
        terms.active, terms.delta0, terms.xi = self.active, self.delta0, self.xi
        terms.sensors = self.sensors.arrays
        terms.mass, terms.radius = model.element_mass, model.element_radius
        self.folded = True
        return False  # eval still records the term

    def eval(self, model, state, control, dt):
        if self.folded:
            self.launched["workpiece_contact"] = self.launched.get("workpiece_contact", 0) + 1
            return
        wpc = self.workpiece
        wp.launch(kw.workpiece_contact_kernel, dim=model.element_count,
                  inputs=[state.x, state.q, state.v, state.w, model.element_radius, model.element_half_length,
                          model.element_mass, model.element_filament, self.is_tip, wpc.pose, wpc.velocity,
                          wpc.geometry, self.params, float(dt), self.active, self.delta0, self.xi,
                          self.sensors.arrays],
                  outputs=[state.f, state.t], device=self.device)
        self.launched["workpiece_contact"] = self.launched.get("workpiece_contact", 0) + 1


class SlotFilamentContacts:
    """Element-element contacts with per-element neighbour rows and a slot table (the path before the
    CSR pair list, kept for the before/after benchmark ``brush-sim bench contacts``)."""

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
        if self.settings.initial_overlaps != "pin":
            raise UserError(f"model.initial_overlaps = {self.settings.initial_overlaps!r} needs the CSR pair list "
                            "(FilamentContacts); the slot path pins initial overlaps only; allowed here: pin")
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


ROW_CAPACITY = 32  #: searched pairs (j > i) per element the one-pass rebuild holds at least (kernels_contact)
#: refresh route: walk threads for n / this moved elements at a time (27 each); more moved elements
#: are walked in turns by the same threads
REFRESH_SLOTS_DIVISOR = 16


#: margin on the kinematic hub-frame speed (omega r_tip + workpiece speed) in `lag_graph_steps`: a tip
#: held on the workpiece moves at that speed in the hub frame; measured on the seed-1 tool at 30 m/s,
#: 57.6 um per 32-substep graph (30.2 m/s), so 1.25 leaves a quarter for tips thrown off faster. The
#: filaments that leave the zone add their free vibration (the health guard's release speed,
#: brush_sim.dem.health): the largest hub-frame speed on the full seed-1 tool at 30 m/s, 1 mm over
#: 0.114 s was 49.5 m/s (H100), 30.5 kinematic + 18.6 release = 49.1. The refresh rebuild counts any
#: element it finds past skin / 2 (``pair_list_late``, a health warning)
LAG_SPEED_FACTOR = 1.25


def lag_graph_steps(trigger: float, speed: float, dt: float, *, release: float = 0.0, most: int = 32) -> int:
    """Substeps per CUDA graph for a pair list whose rebuild waits for the graph's end: the largest
    even count n <= ``most`` (at least 2) such that an element at ``LAG_SPEED_FACTOR * speed +
    release`` [m/s] (``speed`` the kinematic hub-frame speed, ``release`` the free vibration of
    released filaments) moves at most ``trigger`` [m] (the quarter of the skin kept for that lag) in
    n + 1 substeps (the separate sequence checks the state a substep reads, so a graph's last state
    is checked one substep later), so that no element is more than skin / 2 from its reference when
    the list is rebuilt."""
    v = LAG_SPEED_FACTOR * max(float(speed), 0.0) + max(float(release), 0.0)
    if v <= 0.0:
        return int(most)
    n = int(trigger / (v * dt)) - 1
    return int(max(2, min(most, n - n % 2)))


class FilamentContacts:
    """Element-element contact force evaluator on a CSR pair list (kernels_contact "CSR pair list").

    - The list holds the pairs whose shapes were closer than the skin at the last rebuild, sorted
      by the lower element index, after a fixed prefix of *pinned* pairs (clamped neighbours that
      overlap at t = 0; their initial overlap is an offset, so they start force-free). One thread per
      pair computes its force; history lives with the pair and is carried across rebuilds.
    - The first list comes from the host (`pin_initial_overlaps`: k-d tree, brush_sim.dem.pairlist),
      later ones from the device (`rebuild_route`): by default a refresh that re-references and
      searches around only the elements that moved (hash grid in the hub frame), keeps the pairs
      of the others and compacts the rows with their history. A rebuild is flagged when an element
      end moved more than ``skin / 4`` in the hub frame since its reference: the other quarter of
      the skin covers the lag of a rebuild
      deferred to the end of a CUDA graph (`lag_graph_steps` sets the substeps per graph), so the
      list misses no pair while every end moved less than ``skin / 2`` (counted if not: ``C_LIST_LATE``).
    - Collision onsets (f_cp) follow the separation rule: a touch is a new collision only if the
      pair's gap exceeded ``separation_gap * r`` since its last touch and that touch is more than
      ``separation_time`` ago (docs/contacts.md); the rules "gap only" and "any touch" are counted
      beside it.
    """

    #: how a device rebuild finds the pairs: "refresh" (the elements that moved get new references
    #: and a search around them, the pairs of the others are kept: kernels_contact "refresh"),
    #: "gather" (every element re-referenced, one walk of the hash grid over half shells into
    #: per-element rows, a scan over the n rows: `GatherFilamentContacts`) or "scan" (count, scan
    #: over 27 n, fill: the route before, `ScanFilamentContacts`); the last two for the benchmark
    rebuild_route = "refresh"
    #: refresh route: a rebuild re-references the elements whose ends moved more than this
    #: fraction of the trigger since their own reference (the others keep theirs and their pairs)
    refresh_fraction = 0.25

    def __init__(self, model, settings: ContactSettings, sensors, workpiece, *, device=None):
        if not settings.inter_filament:
            raise ValueError("FilamentContacts built with inter_filament off: do not register it")
        self.device = device or model.element_radius.device
        self.settings = settings
        self.sensors = sensors
        self.workpiece = workpiece
        self.params = make_params(settings, workpiece=False)
        self.n = n = model.element_count
        self._r_max = float(model.element_radius.numpy().max())
        self._h_max = float(model.element_half_length.numpy().max())
        self.skin = float(settings.skin)
        self.trigger = 0.25 * self.skin
        self.grid = wp.HashGrid(*(3 * (128 if n > 20000 else 64,)), device=self.device)
        self.grid.reserve(n)
        d = self.device
        self.centers_hub = wp.zeros(n, dtype=wp.vec3, device=d)
        big = np.full((n, 3), 1.0e6, dtype=np.float32)
        self.ref_a = wp.array(big, dtype=wp.vec3, device=d)
        self.ref_b = wp.array(big, dtype=wp.vec3, device=d)
        self.flag = wp.zeros(1, dtype=wp.int32, device=d)
        self.clock = wp.zeros(1, dtype=wp.int32, device=d)
        self.touch_count = wp.zeros(1, dtype=wp.int32, device=d)
        self.touch_last = wp.zeros(1, dtype=wp.int32, device=d)  # folded: the last step's touch_count
        if self.rebuild_route == "scan":  # per (element, neighbour cell)
            self.counts = wp.zeros(27 * n, dtype=wp.int32, device=d)
            self.cell_end = wp.zeros(27 * n, dtype=wp.int32, device=d)
        else:  # per element; the rows' table comes with the list (_allocate)
            self.row_count = wp.zeros(n, dtype=wp.int32, device=d)
            self.row_scan = wp.zeros(n, dtype=wp.int32, device=d)
            self.moved = wp.zeros(n, dtype=wp.int32, device=d)  # refresh: re-referenced in this rebuild
            self.moved_list = wp.zeros(n + 1, dtype=wp.int32, device=d)  # ... their ids, the count last
            self.overflow_seen = wp.zeros(1, dtype=wp.int32, device=d)  # C_NBR_OVERFLOW at the last rebuild
            #: refresh walk threads: 27 per list slot, for this many slots at a time
            self.moved_stride = max(1, min(n, -(-n // REFRESH_SLOTS_DIVISOR)))
        self.row_j = None
        self.is_tip = wp.array(_tip_flags(model), dtype=wp.int32, device=d)
        # f_cp's filament-pair collision table (kernels_fpairs): keys lo * F + hi in int32
        self.filament_count = F = int(model.filament_count)
        if F > 46340:
            raise ParameterError("tool.filament_count", f"{F} filaments: inter-filament contact counts f_cp in a "
                                 "table keyed by filament pairs in 32 bits, at most 46340 filaments")
        size = kfp.table_size(F)
        self.fp_keys = wp.full(size, kfp.EMPTY_KEY, dtype=wp.int32, device=d)
        self.fp_last = wp.full(size, kfp.NEVER_TOUCHED, dtype=wp.int32, device=d)
        self._no_counters = wp.zeros(ks.COUNTER_COUNT, dtype=wp.int32, device=d)  # host-built list: no rebuild counted
        self.pinned = 0
        self.capacity = 0
        self.launched: dict[str, int] = {}
        self._touch_stale = False  # touching() after a rebuild between replays: indexes the list before
        #: the rod kernels run the rebuild check (on the state they write) and advance the clock
        #: (fold_into); the clock then holds the number of the coming step, one ahead
        self.folded = False
        self._clock_lead = 0
        self._allocate(0, max(64, 8 * n) if settings.pair_capacity is None else int(settings.pair_capacity),
                       pin_offset=np.zeros(1, np.float32), pin_row_end=np.zeros(n, np.int32))

    # ------------------------------------------------------------ list storage
    def _allocate(self, pinned: int, capacity: int, *, pin_offset, pin_row_end, row_capacity: int = ROW_CAPACITY):
        d, n = self.device, self.n
        if self.rebuild_route != "scan":  # the per-element rows of the one-pass routes (searched pairs)
            self.row_capacity = int(row_capacity)
            self.row_j = wp.zeros((n, self.row_capacity), dtype=wp.int32, device=d)
        fr = self.settings.friction
        self.pinned = int(pinned)
        self.capacity = cap = int(max(capacity, pinned + 1))
        # pairs touching this step (one force thread each): pinned pairs can all press at once (a
        # cup brush's locked tufts: 752 for 360 elements), so room for them and a quarter of n more
        self.touch_pair = wp.zeros(max(n, 64, self.pinned + n // 4), dtype=wp.int32, device=d)
        self.pin_offset = wp.array(np.asarray(pin_offset, np.float32).reshape(-1) if len(pin_offset) else
                                   np.zeros(1, np.float32), dtype=float, device=d)
        self.pin_row_end = wp.array(np.asarray(pin_row_end, np.int32), dtype=wp.int32, device=d)
        self.row_end = wp.zeros(n, dtype=wp.int32, device=d)
        self.new_row_end = wp.zeros(n, dtype=wp.int32, device=d)

        def block():
            return dict(i=wp.zeros(cap, dtype=wp.int32, device=d), j=wp.zeros(cap, dtype=wp.int32, device=d),
                        delta0=wp.zeros(cap, dtype=float, device=d),
                        xi=wp.zeros(cap if fr else 1, dtype=wp.vec3, device=d),
                        touch=wp.full(cap, kc.NEVER, dtype=wp.int32, device=d),
                        far=wp.ones(cap, dtype=wp.int32, device=d))
        self.live, self.scratch = block(), block()

    def pin_initial_overlaps(self, model, state) -> dict:
        """Build the first pair list on the host from ``state`` (brush_sim.dem.pairlist): pairs that
        overlap get pinned with that overlap as offset. Returns ``{"pinned_pairs", "unpinned_pairs",
        "pinned_max_overlap" [m], "listed_pairs", "pair_capacity"}``."""
        from brush_sim.dem.pairlist import host_pairs

        h = {k: getattr(model, k).numpy() for k in ("element_radius", "element_half_length", "element_filament",
                                                   "element_index", "element_kinematic")}
        hp = host_pairs(x=state.x.numpy(), q=state.q.numpy(), radius=h["element_radius"],
                        half_length=h["element_half_length"], filament=h["element_filament"],
                        index=h["element_index"], kinematic=h["element_kinematic"], is_tip=self.is_tip.numpy(),
                        skin=self.skin, radius_scale=self.params.radius_scale,
                        sphere=self.settings.geometry == ContactGeometry.SPHERE, pair_mask=self.settings.pair_mask)
        pin = hp.overlap > 0.0
        n = self.n
        pi_, pj_, po = hp.i[pin], hp.j[pin], hp.overlap[pin]
        fi, fj = hp.i[~pin], hp.j[~pin]
        excluded = np.zeros(len(pi_), bool)
        self.excluded_filament_pairs = np.zeros((0, 2), np.int32)
        if self.settings.initial_overlaps == "exclude":
            pi_, pj_, po, fi, fj, excluded = self._exclude(hp, h)
        P = len(pi_)
        free = len(fi)
        want = self.settings.pair_capacity
        cap = P + (max(2 * free + 2 * n, 64) if want is None else int(want))
        rows = np.bincount(fi, minlength=n)
        self._allocate(P, cap, pin_offset=po, pin_row_end=np.cumsum(np.bincount(pi_, minlength=n)).astype(np.int32),
                       row_capacity=max(ROW_CAPACITY, 2 * int(rows.max(initial=0))))
        keep = min(free, cap - P)
        ii = np.concatenate([pi_, fi[:keep]]).astype(np.int32)
        jj = np.concatenate([pj_, fj[:keep]]).astype(np.int32)
        for name, arr in (("i", ii), ("j", jj)):
            host = self.live[name].numpy()
            host[:len(arr)] = arr
            self.live[name].assign(host)
        touch = self.live["touch"].numpy()
        far = self.live["far"].numpy()
        # pinned pairs are in contact now: no onset on their next push (excluded ones never touch)
        touch[:P] = np.where(excluded, int(kc.NEVER), int(self.clock.numpy()[0]) - self._clock_lead)
        far[:P] = excluded.astype(np.int32)
        self.live["touch"].assign(touch)
        self.live["far"].assign(far)
        self.row_end.assign(np.cumsum(np.bincount(fi[:keep], minlength=n)).astype(np.int32))
        if P:  # their filament pairs touch now too (f_cp: no collision on their next push)
            if not excluded.all():
                wp.launch(kfp.mark_touching_kernel, dim=P,
                          inputs=[self.live["i"], self.live["j"], model.element_filament, self.fp_keys,
                                  self.fp_last, self.filament_count, int(self.clock.numpy()[0])], device=self.device)
            wp.launch(kc.pair_pin_offset_kernel, dim=P,
                      inputs=[state.x, state.q, model.element_radius, model.element_half_length, self.is_tip,
                              self.live["i"], self.live["j"], self.params], outputs=[self.pin_offset],
                      device=self.device)
            po = self.pin_offset.numpy()
            if excluded.any():
                po[excluded] = EXCLUDED_OFFSET
                self.pin_offset.assign(po)
        self._prepare(model, state, count=False)
        if free > keep:  # the initial list did not fit: counted like a device overflow
            c = self.sensors.arrays.counters.numpy()
            c[ks.C_NBR_OVERFLOW] += free - keep
            self.sensors.arrays.counters.assign(c)
        held = po[~excluded] if P else po[:0]
        return {"pinned_pairs": int(P - excluded.sum()), "unpinned_pairs": 0,
                "pinned_max_overlap": float(held.max()) if len(held) else 0.0, "listed_pairs": int(P + keep),
                "pair_capacity": int(cap), "rule": self.settings.initial_overlaps,
                "excluded_filament_pairs": int(len(self.excluded_filament_pairs)),
                "excluded_element_pairs": int(excluded.sum())}

    def _exclude(self, hp, h):
        """``initial_overlaps = "exclude"``: element pairs that touch now (overlap above
        -`EXCLUDE_TOUCH_TOLERANCE` x (r_i + r_j)) never contact: for two filaments, every element pair
        of the two (but kinematic-kinematic ones, one bundle); within one filament, those element pairs
        (capsules as long as they are thick touch end to end two joints apart at rest: a chain of
        spheres would not). They go into the fixed prefix with the offset `EXCLUDED_OFFSET`, where the
        narrow phase never finds them touching and `kernels_contact.listed_pair` keeps them out of
        every rebuild; they leave the free list. Returns the prefix (sorted by i, then j; nothing is
        pinned), the free list and the prefix's excluded flags."""
        fil, kin, r = h["element_filament"], h["element_kinematic"], h["element_radius"]
        touch = hp.overlap > -EXCLUDE_TOUCH_TOLERANCE * (r[hp.i] + r[hp.j]) * self.params.radius_scale
        a, b = fil[hp.i], fil[hp.j]
        cross = touch & (a != b)
        fp = np.unique(np.stack([np.minimum(a[cross], b[cross]), np.maximum(a[cross], b[cross])], axis=1), axis=0)
        self.excluded_filament_pairs = fp.astype(np.int32)
        members = [np.nonzero(fil == f)[0] for f in range(int(fil.max()) + 1)] if len(fil) else []
        ei, ej = [hp.i[touch & (a == b)].astype(np.int64)], [hp.j[touch & (a == b)].astype(np.int64)]
        for fa, fb in fp:
            ii, jj = np.meshgrid(members[fa], members[fb], indexing="ij")
            ii, jj = ii.ravel(), jj.ravel()
            keep = ~((kin[ii] != 0) & (kin[jj] != 0))
            ei.append(np.minimum(ii, jj)[keep])
            ej.append(np.maximum(ii, jj)[keep])
        ei, ej = np.concatenate(ei), np.concatenate(ej)
        n = max(self.n, 1)
        drop = np.isin(hp.i.astype(np.int64) * n + hp.j, ei * n + ej)
        fi, fj = hp.i[~drop], hp.j[~drop]
        order = np.lexsort((ej, ei))
        return (ei[order].astype(np.int32), ej[order].astype(np.int32), np.full(len(ei), EXCLUDED_OFFSET),
                fi, fj, np.ones(len(ei), bool))

    def pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """The listed pairs (i, j) now (host read; pinned prefix first)."""
        m = self.pinned + int(self.row_end.numpy()[-1])
        m = min(m, self.capacity)
        return self.live["i"].numpy()[:m].copy(), self.live["j"].numpy()[:m].copy()

    def touching(self) -> np.ndarray:
        """Indices into the list of the pairs that touched in the last step done (host read, e.g.
        from a ``post_step`` hook; folded, the rod kernel has emptied the touch list by then and
        kept its length in ``touch_last``)."""
        if self._touch_stale:
            raise RuntimeError("FilamentContacts.touching(): the list was rebuilt between graph replays after the "
                               "last step, so the touch list indexes the list before; read it after a step (graphs "
                               "off, or a post_step hook)")
        count = self.touch_last if self.folded else self.touch_count
        n = min(int(count.numpy()[0]), self.touch_pair.shape[0])
        return self.touch_pair.numpy()[:n].copy()

    def pair_history(self, i: int, j: int) -> dict | None:
        """History of pair (i, j) (host read): delta0 [m], xi [m], last touch step, separated since, offset [m]."""
        pi, pj = self.pairs()
        hit = np.nonzero((pi == min(i, j)) & (pj == max(i, j)))[0]
        if not len(hit):
            return None
        p = int(hit[0])
        lv = self.live
        return {"delta0": float(lv["delta0"].numpy()[p]),
                "xi": lv["xi"].numpy()[p].copy() if self.settings.friction else np.zeros(3),
                "touch": int(lv["touch"].numpy()[p]), "separated": bool(lv["far"].numpy()[p]),
                "offset": float(self.pin_offset.numpy()[p]) if p < self.pinned else 0.0, "pinned": p < self.pinned}

    # ------------------------------------------------------------ rebuild
    def set_radius_scale(self, scale: float) -> None:
        """Element-element contact radius / element radius (before the first step)."""
        self.params.radius_scale = float(scale)

    def _count(self, name):
        self.launched[name] = self.launched.get(name, 0) + 1

    @property
    def query_radius(self) -> float:
        return 2.0 * self._h_max + 2.0 * self._r_max * self.params.radius_scale + self.skin

    @property
    def cell_inv(self) -> float:
        """1 / the hash grid's cell width as the grid holds it (float32 of the width, then float32
        division): the one-pass rebuild bins candidates with the grid's own arithmetic."""
        return float(np.float32(1.0) / np.float32(self.query_radius))

    def _prepare(self, model, state, *, count=True):
        wp.launch(kc.pair_prepare_kernel, dim=self.n,
                  inputs=[state.x, state.q, model.element_half_length, state.hub_angle],
                  outputs=[self.centers_hub, self.ref_a, self.ref_b,
                           self.sensors.arrays.counters if count else self._no_counters],
                  device=self.device)

    def _rebuild(self, model, state):
        if self.rebuild_route == "refresh":
            self.moved_list.zero_()
            wp.launch(kc.pair_mark_kernel, dim=self.n,
                      inputs=[state.x, state.q, model.element_half_length, state.hub_angle,
                              float(self.refresh_fraction * self.trigger), float(0.5 * self.skin)],
                      outputs=[self.centers_hub, self.ref_a, self.ref_b, self.moved, self.moved_list, self.overflow_seen,
                               self.sensors.arrays.counters],
                      device=self.device)
            wp.launch(kc.overflow_seen_kernel, dim=1, inputs=[self.sensors.arrays.counters],
                      outputs=[self.overflow_seen], device=self.device)
        else:
            self._prepare(model, state)
        self.grid.build(self.centers_hub, self.query_radius)
        if self.rebuild_route == "refresh":
            self._refresh(model)
        elif self.rebuild_route == "gather":
            self._gather(model)
        else:
            self._scan_fill(model, state)
        lv, sc = self.live, self.scratch
        fr = int(self.settings.friction)
        wp.launch(kc.pair_commit_kernel, dim=max(self.capacity, self.n),
                  inputs=[self.pinned, fr, sc["i"], sc["j"], sc["delta0"], sc["xi"], sc["touch"], sc["far"],
                          self.new_row_end],
                  outputs=[lv["i"], lv["j"], lv["delta0"], lv["xi"], lv["touch"], lv["far"], self.row_end],
                  device=self.device)
        self.flag.zero_()  # the list is fresh (the folded check sets the flag only between rebuilds)

    def _refresh(self, model):
        """The refresh route after the marking and the grid: keep the pairs of unmoved elements,
        search around the moved ones, scan the rows, compact with the history (into ``scratch``)."""
        lv = self.live
        wp.launch(kc.pair_keep_kernel, dim=self.n,
                  inputs=[self.pinned, self.moved, lv["j"], self.row_end],
                  outputs=[self.row_count, self.row_j, self.sensors.arrays.counters], device=self.device)
        wp.launch(kc.pair_refresh_kernel, dim=27 * self.moved_stride,
                  inputs=[self.grid.id, self.moved, self.moved_list, self.moved_stride, model.element_radius, model.element_filament, model.element_index,
                          model.element_kinematic, self.centers_hub, self.ref_a, self.ref_b, self.pin_row_end,
                          lv["j"], float(self.query_radius), self.cell_inv, float(self.skin),
                          int(self.params.geometry), float(self.params.radius_scale), int(self.settings.pair_mask)],
                  outputs=[self.row_count, self.row_j, self.sensors.arrays.counters], device=self.device)
        self._compact()

    def _compact(self):
        lv, sc = self.live, self.scratch
        wp.utils.array_scan(self.row_count, self.row_scan, inclusive=True)
        wp.launch(kc.pair_compact_kernel, dim=self.n,
                  inputs=[self.pinned, int(self.settings.friction), self.row_count, self.row_j, self.row_scan,
                          lv["i"], lv["j"], self.row_end, lv["delta0"], lv["xi"], lv["touch"], lv["far"]],
                  outputs=[sc["i"], sc["j"], sc["delta0"], sc["xi"], sc["touch"], sc["far"], self.new_row_end,
                           self.sensors.arrays.counters], device=self.device)

    def _gather(self, model):
        """One walk of the grid into per-element rows, a scan over the rows, a sorted compaction
        with the history (kernels_contact "one-pass rebuild"); the new list lands in ``scratch``."""
        lv = self.live
        wp.launch(kc.pair_gather_kernel, dim=14 * self.n,
                  inputs=[self.grid.id, model.element_radius, model.element_filament, model.element_index,
                          model.element_kinematic, self.centers_hub, self.ref_a, self.ref_b, self.pin_row_end,
                          lv["j"], float(self.query_radius), self.cell_inv, float(self.skin),
                          int(self.params.geometry), float(self.params.radius_scale), int(self.settings.pair_mask)],
                  outputs=[self.row_count, self.row_j, self.sensors.arrays.counters], device=self.device)
        self._compact()

    def _scan_fill(self, model, state):
        """The two-pass rebuild (``rebuild_route = "scan"``): count per (element, cell), scan over
        27 n, fill with the history; the new list lands in ``scratch``."""
        common = [self.grid.id, state.x, state.q, model.element_radius, model.element_half_length,
                  model.element_filament, model.element_index, model.element_kinematic, self.centers_hub,
                  self.ref_a, self.ref_b, self.pin_row_end]
        geo = [float(self.query_radius), float(self.skin), int(self.params.geometry), float(self.params.radius_scale),
               int(self.settings.pair_mask)]
        wp.launch(kc.pair_count_kernel, dim=27 * self.n, inputs=common + [self.live["j"]] + geo,
                  outputs=[self.counts], device=self.device)
        wp.utils.array_scan(self.counts, self.cell_end, inclusive=True)
        lv, sc = self.live, self.scratch
        fr = int(self.settings.friction)
        wp.launch(kc.pair_fill_kernel, dim=27 * self.n,
                  inputs=common + geo + [self.pinned, fr, self.counts, self.cell_end, lv["j"], self.row_end,
                                         lv["delta0"], lv["xi"], lv["touch"], lv["far"]],
                  outputs=[sc["i"], sc["j"], sc["delta0"], sc["xi"], sc["touch"], sc["far"], self.new_row_end,
                           self.sensors.arrays.counters], device=self.device)

    #: defer the rebuild of a captured graph to `after_graph`: None for CUDA graphs only (they must);
    #: True also for Warp's CPU graphs, so that a CPU test runs the path a CUDA run takes
    defer_rebuild: bool | None = None

    def _defers(self) -> bool:
        return wp.get_device(self.device).is_cuda if self.defer_rebuild is None else bool(self.defer_rebuild)

    def after_graph(self, model, state) -> None:
        """Between graph replays: rebuild the list if any substep flagged it (one host read per
        graph), where captured graphs defer the rebuild (CUDA; see `eval` and ``defer_rebuild``)."""
        if not self._defers():
            return
        if int(self.flag.numpy()[0]):
            self._rebuild(model, state)
            self.flag.zero_()
            self._touch_stale = True  # the next step's narrow phase fills the touch list for the new list

    def fold_into(self, terms, model) -> bool:
        """Hand the rebuild check and the contact clock to the rod kernels (kernels_terms): the
        check then runs on the state each step writes (the one the next step starts from, which
        `pair_clock_check_kernel` would check), one launch fewer per substep. Call after
        `pin_initial_overlaps`."""
        terms.check_on = 1
        terms.trigger = float(self.trigger)
        terms.ref_a, terms.ref_b, terms.flag = self.ref_a, self.ref_b, self.flag
        terms.clock, terms.touch_count, terms.touch_last = self.clock, self.touch_count, self.touch_last
        if not self.folded:
            # the clock now advances at the end of the step before: hold the first step's number
            self.clock.assign(self.clock.numpy() + 1)
            self.touch_count.zero_()
            self.folded, self._clock_lead = True, 1
        return False  # eval still launches the narrow phase and the forces

    def begin(self, model, state) -> None:
        """Folded: before a run of substeps, check the state as it is (the host may have changed it
        since the last step) and rebuild now if needed; the rod kernels check every step after."""
        if not self.folded:
            return
        wp.launch(kc.pair_check_kernel, dim=self.n,
                  inputs=[state.x, state.q, model.element_half_length, state.hub_angle, self.ref_a, self.ref_b,
                          float(self.trigger)],
                  outputs=[self.flag], device=self.device)
        wp.capture_if(self.flag, on_true=self._rebuild, model=model, state=state)

    def steps_apart(self, dt: float) -> int:
        """``separation_time`` in steps of ``dt`` [s] (at least 1)."""
        return max(1, int(math.ceil(self.settings.separation_time / float(dt))))

    def eval(self, model, state, control, dt):
        # HashGrid.build and the scan use temporary device memory, which CUDA graph conditional
        # bodies do not allow: while a CUDA graph is captured the flag accumulates over its substeps
        # and `after_graph` rebuilds between replays (the trigger at skin / 4 covers that lag).
        # Folded (fold_into): the rod kernels of the step before checked this state and set the flag
        # (and advanced the clock); a rebuild clears it.
        deferred = self._defers() and wp.get_device(self.device).is_capturing
        self._touch_stale = False
        if not self.folded:
            if not deferred:
                self.flag.zero_()
            wp.launch(kc.pair_clock_check_kernel, dim=self.n,
                      inputs=[state.x, state.q, model.element_half_length, state.hub_angle, self.ref_a, self.ref_b,
                              float(self.trigger)],
                      outputs=[self.flag, self.clock, self.touch_count], device=self.device)
        self._count("pair_clock_check")  # folded: run inside the rod kernels
        if not deferred:
            wp.capture_if(self.flag, on_true=self._rebuild, model=model, state=state)
        self._count("pair_rebuild_branch")
        lv = self.live
        gap = float(self.settings.separation_gap * self._r_max * self.params.radius_scale)
        wp.launch(kc.pair_narrow_kernel, dim=self.capacity,
                  inputs=[state.x, state.q, model.element_radius, model.element_half_length, self.is_tip, lv["i"],
                          lv["j"], self.row_end, self.pinned, self.pin_offset, self.params, gap],
                  outputs=[lv["far"], self.touch_count, self.touch_pair, self.sensors.arrays.counters],
                  device=self.device)
        self._count("pair_narrow")
        wp.launch(kc.pair_force_kernel, dim=self.touch_pair.shape[0],
                  inputs=[state.x, state.q, state.v, state.w, model.element_radius, model.element_half_length,
                          model.element_mass, self.is_tip, lv["i"], lv["j"], self.pinned, self.pin_offset,
                          self.params, float(dt), self.steps_apart(dt), self.clock, self.touch_count,
                          self.touch_pair, lv["delta0"], lv["xi"], lv["touch"], lv["far"],
                          self.workpiece.pose, self.sensors.arrays, model.element_filament, self.fp_keys,
                          self.fp_last, self.filament_count],
                  outputs=[state.f, state.t], device=self.device)
        self._count("pair_contact")  # narrow phase + forces: one contact step


class ScanFilamentContacts(FilamentContacts):
    """`FilamentContacts` with the two-pass rebuild it had before (count per (element, neighbour
    cell), a scan over the 27 n counts, a second walk that fills): the same list, kept for the
    before/after benchmark (`brush-sim bench contacts`, variant ``csr-scan``)."""

    rebuild_route = "scan"


class GatherFilamentContacts(FilamentContacts):
    """`FilamentContacts` re-referencing every element at each rebuild, with the one-pass search
    over half shells (kernels_contact "one-pass rebuild"): the refresh route's full-rebuild
    counterpart, kept for the benchmark (variant ``csr-gather``)."""

    rebuild_route = "gather"

