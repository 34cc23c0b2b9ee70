"""A scene assembled into a running DEM (tool, workpiece, contacts, sensors) and the process runner.

:class:`Simulation` builds, from a :class:`brush_sim.scene.Scene`: the filament `Model` of the
tool (optionally a sector of it), the scene analyzer's effect decisions, the contact settings,
the :class:`Solver` with the force evaluators in order (workpiece motion, workpiece contacts,
element-element contacts when on, sensor tick), the state in steady rigid rotation, and the
workpiece at the program's start pose. ``advance(duration)`` runs in chunks (the host reads the
wrench series between chunks; nothing inside a chunk returns to Python).

:func:`run_process` runs the scene's motion program (brush_sim.process) and returns a
:class:`RunResult` with the SI summary of docs/physics.md section 6, the wrench series and the maps.
Reduced tool (``sector_deg``): only the filaments of an angular sector of the full pattern
(density kept) are simulated, the plate sits at full infeed from t = 0 (the approach is skipped:
no sector filament is near the plate during it) and the means are taken while the sector covers
the whole contact zone. The summary says so under ``reduced``.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np

from brush_sim.errors import ParameterError, UserError

__all__ = ["Simulation", "RunResult", "run_process", "sector_plan", "check_max_time"]

CHUNK_STEPS = 20000


def _contact_settings(scene, analysis):
    from brush_sim import mechanics
    from brush_sim.derived import contact_stiffnesses
    from brush_sim.dem.contacts import ContactGeometry, ContactLaw, ContactSettings
    from brush_sim.materials import get_material

    m, tool = scene.model, scene.tool
    ks = contact_stiffnesses(scene)
    k_w, k_f = ks.workpiece, ks.filament
    f_mat = get_material(tool.material)
    return ContactSettings(
        law=ContactLaw(m.contact_law), geometry=ContactGeometry(m.contact_geometry), k_workpiece=k_w,
        k_filament=k_f, restitution=m.restitution, tangential_ratio=m.tangential_stiffness_ratio,
        mu_workpiece=analysis.mu_workpiece, mu_filament=analysis.mu_filament,
        friction=analysis.effects["friction"].on, inter_filament=analysis.effects["inter_filament_contact"].on,
        slots=min(m.contact_slots, 31), skin=max(m.verlet_skin, 1e-6),
        # collisions (f_cp): apart for a quarter period of the first bending mode (docs/contacts.md)
        separation_time=0.25 / mechanics.cantilever_first_frequency(
            E=f_mat.E, density=f_mat.rho, length=tool.filament_length, diameter=tool.filament_diameter))


class Simulation:
    """The assembled DEM of a scene (module doc). ``clamps`` = (positions, directions) overrides the
    scene's pattern; ``sector`` cuts a round brush; ``hub_angle`` [rad] at t = 0."""

    def __init__(self, scene, *, device="cpu", clamps=None, sector=None, hub_angle: float = 0.0,
                 program=None, base_dir=None):
        import warp as wp

        from brush_sim.dem.analyzer import analyze
        from brush_sim.dem.brush import build_model, tool_layout
        from brush_sim.dem.contacts import FilamentContacts, WorkpieceContacts
        from brush_sim.dem.sensors import MapGrid, Sensors, SensorSpec
        from brush_sim.dem.solver import Solver
        from brush_sim.dem.workpieces import WorkpieceDriver, workpiece_from_scene
        from brush_sim.process import program_from_scene

        from brush_sim.dem.model import warp_device

        warp_device(device)  # UserError naming the devices here for a bad or missing one
        self.scene, self.device = scene, str(device)
        self.layout = tool_layout(scene, clamps=clamps, sector=sector, base_dir=base_dir)
        self.model = build_model(scene, self.layout, device=device)
        self.analysis = analyze(scene, self.layout)
        self.contact = _contact_settings(scene, self.analysis)
        eff = self.analysis.effects
        self.solver = Solver(self.model, dt=scene.model.time_step, safety_factor=scene.model.safety_factor,
                             contact_unloading_stiffness=self.contact.k_unload_max,
                             gravity=True if eff["gravity"].on else None,
                             air_drag=True if eff["air_drag"].on else None)
        self.dt = self.solver.dt
        self.program = program or program_from_scene(scene)
        self.omega = float(self.program.spindle_speed_rad_s)
        wpc = scene.workpiece
        self.workpiece = workpiece_from_scene(scene, device=device, orientation_xyzw=self.program.orientation_xyzw,
                                              position=self.program.position(0.0), base_dir=base_dir)
        o = scene.outputs
        grid = MapGrid.covering(x_range=(-wpc.size[0] / 2, wpc.size[0] / 2),
                                z_range=(-wpc.size[1] / 2, wpc.size[1] / 2), pitch=scene.model.node_pitch)
        spec = SensorSpec(wrench_sample_rate=o.wrench_sample_rate, force_map=eff["sensor_force_map"].on,
                          contact_frequency=eff["sensor_contact_frequency"].on,
                          slipped_length=eff["sensor_slipped_length"].on and self.contact.friction,
                          total_contact_area=eff["sensor_total_contact_area"].on,
                          tip_forces=eff["sensor_tip_forces"].on, grid=grid,
                          dynamometer_origin=(0.0, -wpc.thickness, 0.0))
        self.sensors = Sensors(spec, dt=self.dt, filament_count=self.model.filament_count, device=device,
                               series_capacity=CHUNK_STEPS // max(1, round(1 / (o.wrench_sample_rate * self.dt))) + 4)
        self.sensors.pose = self.workpiece.pose
        self.driver = WorkpieceDriver(self.workpiece, self.sensors.arrays.time, clearance_check=self.check_clearance)
        self.state = self.model.state(hub_angle=hub_angle, hub_speed=self.omega)
        self.control = self.model.control(hub_speed=self.omega)
        self.pinned = {"pinned_pairs": 0, "unpinned_pairs": 0, "pinned_max_overlap": 0.0}
        self.evaluators = [self.driver, WorkpieceContacts(self.model, self.contact, self.workpiece, self.sensors)]
        if self.contact.inter_filament:
            self.evaluators.append(self._filament_contacts(FilamentContacts))
        self.evaluators.append(self.sensors)
        self.solver.add_driver(self.driver)
        for ev in self.evaluators[1:-1]:
            self.solver.add_force_evaluator(ev)
        self.solver.add_sensor(self.sensors)
        # on CUDA the neighbour rebuild runs between graph replays (FilamentContacts.after_graph),
        # so no conditional graph nodes are needed
        self.graph_note = "graphs as the solver decides"
        self.steps = 0
        self.wall_time = 0.0

    def _filament_contacts(self, cls):
        """Element-element contacts with the initial overlaps pinned.

        Clamped filaments that overlap at t = 0 (dense or published patterns do) would push each
        other for ever: each such pair gets a pinned history slot whose offset is its initial overlap,
        so it starts force-free and pushes only beyond it (reported under ``initial_overlaps``). If a
        slot table is too small to pin them all, the slots are doubled (up to 31) and it starts over.
        """
        import dataclasses

        while True:
            fc = cls(self.model, self.contact, self.sensors, self.workpiece)
            self.pinned = fc.pin_initial_overlaps(self.model, self.state)
            if self.pinned["unpinned_pairs"] == 0 or self.contact.slots >= 31:
                break
            self.contact = dataclasses.replace(self.contact, slots=min(31, 2 * self.contact.slots))
        self.sensors.arrays.counters.zero_()  # the pinning rebuild is not a run rebuild
        self.pinned["slots"] = self.contact.slots
        return fc

    # ------------------------------------------------------------ checks
    def check_clearance(self, position) -> None:
        """Refuse a workpiece position [m] whose plate plane would cut into the hub (round brush)."""
        from brush_sim.dem.workpieces import hub_clearance

        tool = self.scene.tool
        if tool.kind != "round":
            return
        c = hub_clearance(position=position, orientation_xyzw=self.program.orientation_xyzw,
                          hub_radius=tool.hub_radius, width=tool.width)
        if c < tool.filament_diameter:
            raise UserError(f"workpiece command {tuple(np.round(np.asarray(position, float), 6))} m would cut into "
                            f"the brush body: the plate plane comes {c * 1e3:.3f} mm from the hub (radius "
                            f"{tool.hub_radius * 1e3:.2f} mm), at least one filament diameter "
                            f"({tool.filament_diameter * 1e3:.2f} mm) is required")

    def initial_overlaps(self) -> dict:
        from brush_sim.dem.analyzer import initial_overlaps

        surface = None
        if self.scene.tool.kind == "round" and self.program.orientation_xyzw == (0.0, 0.0, 0.0, 1.0):
            surface = float(self.workpiece.position[1])
        rep = initial_overlaps(self.layout, self.scene.tool, surface_y=surface, state=self.state, model=self.model)
        rep.update({f"element_{k}": v for k, v in self.pinned.items()})
        return rep

    # ------------------------------------------------------------ stepping
    @property
    def sim_time(self) -> float:
        return self.sensors.time

    def launched(self) -> dict[str, int]:
        """Kernel launches by name over all evaluators and the solver."""
        return dict(self.solver.kernels_launched)  # the evaluators share the solver's record

    def advance_steps(self, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Run ``steps`` substeps; returns the wrench samples written meanwhile (times, force, torque)."""
        ts, fs, qs = [], [], []
        done = 0
        t0 = _time.perf_counter()
        while done < steps:
            n = min(CHUNK_STEPS, steps - done)
            self.solver.simulate(self.state, self.control, n)
            t, f, q = self.sensors.read_series()
            ts.append(t), fs.append(f), qs.append(q)
            done += n
        self.steps += steps
        self.wall_time += _time.perf_counter() - t0
        if not ts:
            return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
        return np.concatenate(ts), np.concatenate(fs), np.concatenate(qs)

    def steps_for(self, duration: float) -> int:
        return max(0, int(round(duration / self.dt)))


# ----------------------------------------------------------------------------- process runner


@dataclass(frozen=True, kw_only=True)
class SectorPlan:
    sector: object  #: brush.Sector
    window: tuple[float, float]  #: [s] averaging window
    end_time: float  #: [s]
    contact_half_angle: float  #: [rad]


def sector_plan(scene, sector_deg: float, *, entry_margin_deg: float = 3.0, exit_margin_deg: float = 12.0) -> SectorPlan:
    """Sector and timing of a reduced round-brush run (module doc). The sector's leading edge is at
    the contact-zone entry at t = 0; the window runs from its leaving the zone (plus a margin for the
    trailing deflected tips) until the trailing edge reaches the entry."""
    from brush_sim.dem.brush import Sector

    tool, proc = scene.tool, scene.process
    if tool.kind != "round":
        raise ParameterError("sector_deg", "applies to round brushes only")
    omega = proc.omega(tool.tip_radius)
    if omega <= 0:
        raise ParameterError("sector_deg", "needs a positive spindle speed")
    r = tool.tip_radius
    phi_c = math.acos(max(-1.0, (r - proc.infeed) / r))
    theta = math.radians(sector_deg)
    entry = -math.pi / 2 - phi_c - math.radians(entry_margin_deg)
    t1 = (2 * phi_c + math.radians(entry_margin_deg + exit_margin_deg)) / omega
    t2 = theta / omega
    if t2 <= t1 * 1.1:
        need = math.degrees(2 * phi_c) + entry_margin_deg + exit_margin_deg
        raise ParameterError("sector_deg", f"{sector_deg:g} deg is too small for infeed {proc.infeed * 1e3:g} mm: the "
                        f"contact zone and margins span {need:.1f} deg; use at least {1.2 * need:.0f} deg")
    return SectorPlan(sector=Sector(start=entry - theta, angle=theta), window=(t1, t2), end_time=t2,
                      contact_half_angle=phi_c)


def check_max_time(max_time: float | None) -> None:
    """`ParameterError` unless ``max_time`` [s] is None or a positive finite sim time."""
    if max_time is not None and not (math.isfinite(max_time) and max_time > 0):
        raise ParameterError("max_time", f"{max_time:g}: expected a positive sim time in seconds")


@dataclass(kw_only=True)
class RunResult:
    summary: dict
    times: np.ndarray  #: (n,) [s]
    force: np.ndarray  #: (n, 3) [N], dynamometer frame
    torque: np.ndarray  #: (n, 3) [N m]
    force_map: np.ndarray | None = None  #: (rows, cols) [N] mean normal force per node
    contact_frequency_map: np.ndarray | None = None  #: (rows, cols) [Hz]
    grid: object = None
    extra: dict = field(default_factory=dict)


def run_process(scene, *, device="cpu", sector_deg: float | None = None, progress: bool = True,
                base_dir=None, max_time: float | None = None, clamps=None) -> RunResult:
    """Run the scene's program (or the reduced sector pass) and measure (module doc)."""
    from brush_sim.dem.sensors import contact_metrics
    from brush_sim.process import MotionProgram

    check_max_time(max_time)
    plan = sector_plan(scene, sector_deg) if sector_deg else None
    if plan is not None:
        from brush_sim.process import program_from_scene

        full = program_from_scene(scene)
        t0, _ = full.dwell_window
        p = full.position(t0)
        prog = MotionProgram(name="sector_pass_at_full_infeed", times=(0.0, plan.end_time),
                             positions=(tuple(p), tuple(p)), phases=("dwell",),
                             spindle_speed_rad_s=full.spindle_speed_rad_s, surface_normal=full.surface_normal,
                             orientation_xyzw=full.orientation_xyzw, tip_envelope=full.tip_envelope,
                             analysis_windows=(("dwell",) + plan.window,))
        sim = Simulation(scene, device=device, sector=plan.sector, program=prog, base_dir=base_dir, clamps=clamps)
    else:
        sim = Simulation(scene, device=device, base_dir=base_dir, clamps=clamps)
        prog = sim.program
    for pos in prog.positions:
        sim.check_clearance(pos)
    overlaps = sim.initial_overlaps()
    sim.driver.set_keyframes(prog.times, prog.positions)
    w0, w1 = prog.dwell_window
    end = prog.duration if max_time is None else min(prog.duration, max_time)
    w1 = min(w1, end)
    edges = sorted({0.0, min(w0, end), w1, end})
    bar = None
    try:
        from tqdm import tqdm
    except ImportError:  # a bare GPU machine: no progress bar
        progress = False
    if progress:
        bar = tqdm(total=end, unit="s(sim)", bar_format="{l_bar}{bar}| {n:.4f}/{total:.4f} s sim "
                                                        "[{elapsed}<{remaining}{postfix}]")
    ts, fs, qs = [], [], []
    t_now = 0.0
    for a, b in zip(edges[:-1], edges[1:]):
        sim.sensors.set_window(w0 <= a < w1)
        steps_total = sim.steps_for(b - t_now)
        done = 0
        while done < steps_total:
            n = min(CHUNK_STEPS, steps_total - done)
            wall0 = _time.perf_counter()
            t, f, q = sim.advance_steps(n)
            ts.append(t), fs.append(f), qs.append(q)
            done += n
            if bar is not None:
                wall = _time.perf_counter() - wall0
                bar.update(min(n * sim.dt, bar.total - bar.n))
                bar.set_postfix_str(f"RTF {n * sim.dt / max(wall, 1e-9):.2e}")
        t_now += steps_total * sim.dt
    if bar is not None:
        bar.close()
    times, force, torque = np.concatenate(ts), np.concatenate(fs), np.concatenate(qs)
    in_win = (times > w0) & (times <= w1 + 1e-12)
    sign = 1.0 if sim.omega >= 0 else -1.0
    fn = -force[:, 1]
    ft = sign * force[:, 0]
    fmap = sim.sensors.force_map_mean()
    cfmap = sim.sensors.contact_frequency_map()
    cnt = sim.sensors.counters()
    metrics = contact_metrics(fmap, sim.sensors.spec.grid.node_area) if fmap is not None else {}
    summary = {
        "scene": scene.name,
        "mean_normal_force": float(fn[in_win].mean()) if in_win.any() else float("nan"),
        "mean_tangential_force": float(ft[in_win].mean()) if in_win.any() else float("nan"),
        "contact_area": metrics.get("contact_area"),
        "pressure_max": metrics.get("pressure_max"),
        "pressure_mean": metrics.get("pressure_mean"),
        "contact_frequency": sim.sensors.contact_frequency() if sim.contact.inter_filament else 0.0,
        "contact_frequency_rules": sim.sensors.contact_frequency_rules() if sim.contact.inter_filament else None,
        "slipped_length": sim.sensors.slipped_length(),
        "total_contact_area": sim.sensors.total_contact_area(),
        "total_contact_area_sample_rate": scene.outputs.wrench_sample_rate,
        "time_step": sim.dt,
        "dt_crit": sim.solver.dt_crit,
        "dt_binding_mode": sim.solver.limit.mode,
        "steps": sim.steps,
        "sim_time": sim.steps * sim.dt,
        "wall_time": sim.wall_time,
        "real_time_factor": sim.steps * sim.dt / max(sim.wall_time, 1e-12),
        "device": sim.device,
        "effects": sim.analysis.as_dict(),
        "contact_slot_overflow": cnt["slot_overflow"],
        "contact_slots": sim.contact.slots,
        "neighbor_overflow": cnt["neighbor_overflow"],
        "neighbor_rebuilds": cnt["neighbor_rebuilds"],
        "initial_overlaps": overlaps,
        "window": [w0, w1],
        "program": prog.name,
        "filament_count": sim.model.filament_count,
        "element_count": sim.model.element_count,
        "contact_stiffness_workpiece": sim.contact.k_workpiece,
        "contact_stiffness_filament": sim.contact.k_filament,
        "kernels_launched": sim.launched(),
        "graphs": sim.graph_note if sim.solver.use_graphs else "off",
        "reduced": None if plan is None else {
            "sector_deg": float(sector_deg), "filaments": sim.model.filament_count,
            "of_full_tool": sim.layout.full_count,
            "note": "sector of the full pattern (same density); plate at full infeed from t=0 (approach "
                    "skipped), means while the sector covers the whole contact zone"},
    }
    return RunResult(summary=summary, times=times, force=force, torque=torque, force_map=fmap,
                     contact_frequency_map=cfmap, grid=sim.sensors.spec.grid, extra={"simulation": sim})
