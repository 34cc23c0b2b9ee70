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
from dataclasses import dataclass, field, fields

import numpy as np

from brush_sim.errors import ParameterError, UserError
from brush_sim.runs import RunResult, SectorPlan, check_max_time, sector_plan  # shared with the realtime level

__all__ = ["Simulation", "RunResult", "RunSummary", "run_process", "sector_plan", "check_max_time",
           "check_level_options", "window_sample_rate", "MIN_WINDOW_SAMPLES"]

CHUNK_STEPS = 20000
#: substeps between two health checks (brush_sim.dem.health): a run that goes wrong is stopped within
#: this many steps (0.25-0.5 ms of sim time at typical steps); one reduction and a few reads each
CHECK_STEPS = 5000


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
        friction=analysis.effects["friction"].on,
        inter_filament=analysis.effects["inter_filament_contact"].on or analysis.effects["self_contact"].on,
        pair_mask=(1 if analysis.effects["inter_filament_contact"].on else 0)
        | (2 if analysis.effects["self_contact"].on else 0),
        slots=min(m.contact_slots, 31), skin=max(m.verlet_skin, 1e-6), initial_overlaps=m.initial_overlaps,
        # collisions (f_cp): apart for a quarter period of the first bending mode (docs/contacts.md)
        separation_time=0.25 / mechanics.cantilever_first_frequency(
            E=f_mat.E, density=f_mat.rho, length=tool.filament_length, diameter=tool.filament_diameter))


class Simulation:
    """The assembled DEM of a scene (module doc). ``clamps`` = (positions, directions) overrides the
    scene's pattern; ``sector`` cuts a round brush; ``hub_angle`` [rad] at t = 0.

    ``fold``: the folded substep (default; docs/gpu.md): gravity, air drag, the workpiece contact
    and the pair list's rebuild check run inside the rod kernels, the workpiece moves in the
    sensor tick; False keeps one kernel per term (the sequence before, for comparisons).
    ``plan``: the rod kernels' launch plan (brush_sim.dem.solver.PLANS; None: the solver's default)."""

    def __init__(self, scene, *, device="cpu", clamps=None, sector=None, hub_angle: float = 0.0,
                 program=None, base_dir=None, keep_going: bool = False, wrench_sample_rate: float | None = None,
                 fold: bool = True, plan: str | None = None):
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
        self.program = program or program_from_scene(scene)
        gravity = None
        if eff["gravity"].on:
            from brush_sim.dem.effects import Gravity, gravity_towards

            gv = scene.effects.gravity_vector
            gravity = Gravity(acceleration=tuple(gv) if gv is not None else gravity_towards(self.program.surface_normal))
        self.solver = Solver(self.model, dt=scene.model.time_step, safety_factor=scene.model.safety_factor,
                             contact_unloading_stiffness=self.contact.k_unload_max,
                             gravity=gravity,
                             air_drag=True if eff["air_drag"].on else None, plan=plan)
        self.dt = self.solver.dt
        self.omega = float(self.program.spindle_speed_rad_s)
        wpc = scene.workpiece
        self.workpiece = workpiece_from_scene(scene, device=device, orientation_xyzw=self.program.orientation_xyzw,
                                              position=self.program.position(0.0), base_dir=base_dir)
        o = scene.outputs
        grid = MapGrid.covering(x_range=(-wpc.size[0] / 2, wpc.size[0] / 2),
                                z_range=(-wpc.size[1] / 2, wpc.size[1] / 2), pitch=scene.model.node_pitch)
        rate = float(wrench_sample_rate or o.wrench_sample_rate)
        spec = SensorSpec(wrench_sample_rate=rate, force_map=eff["sensor_force_map"].on,
                          contact_frequency=eff["sensor_contact_frequency"].on,
                          slipped_length=eff["sensor_slipped_length"].on and self.contact.friction,
                          total_contact_area=eff["sensor_total_contact_area"].on,
                          tip_forces=eff["sensor_tip_forces"].on, grid=grid,
                          dynamometer_origin=(0.0, -wpc.thickness, 0.0))
        self.sensors = Sensors(spec, dt=self.dt, filament_count=self.model.filament_count, device=device,
                               series_capacity=CHUNK_STEPS // max(1, round(1 / (rate * self.dt))) + 4)
        self.sensors.pose = self.workpiece.pose
        self.sensors.pose_velocity = self.workpiece.velocity
        self.driver = WorkpieceDriver(self.workpiece, self.sensors.arrays.time, clearance_check=self.check_clearance)
        self.state = self.model.state(hub_angle=hub_angle, hub_speed=self.omega)
        self.control = self.model.control(hub_speed=self.omega)
        self.pinned = {"pinned_pairs": 0, "unpinned_pairs": 0, "pinned_max_overlap": 0.0}
        self.evaluators = [self.driver, WorkpieceContacts(self.model, self.contact, self.workpiece, self.sensors)]
        self.filament_contacts = None
        if self.contact.inter_filament:
            self.filament_contacts = self._filament_contacts(FilamentContacts)
            self.evaluators.append(self.filament_contacts)
        self.evaluators.append(self.sensors)
        self.solver.add_driver(self.driver)
        for ev in self.evaluators[1:-1]:
            self.solver.add_force_evaluator(ev)
        self.solver.add_sensor(self.sensors)
        self.fold = bool(fold)
        if self.fold:  # one one-thread kernel closes a step; per-element terms inside the rod kernels
            self.sensors.drive(self.driver)
            self.solver.fold_terms()
        # on CUDA the neighbour rebuild runs between graph replays (FilamentContacts.after_graph),
        # so no conditional graph nodes are needed
        self.graph_note = "graphs as the solver decides"
        self.steps = 0
        self.wall_time = 0.0
        from brush_sim.dem.health import HealthGuard

        self.guard = HealthGuard(self, keep_going=keep_going)
        fc = self.filament_contacts
        if fc is not None:  # the rebuild waits for the graph's end: bound that lag
            from brush_sim.dem.contacts import lag_graph_steps

            b = self.guard.bounds
            self.solver.graph_steps = lag_graph_steps(getattr(fc, "trigger", 0.25 * fc.skin),
                                                      b.tip_speed + b.workpiece_speed, self.dt,
                                                      release=b.release_speed, most=self.solver.graph_steps)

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
        out = dict(self.solver.kernels_launched)  # the evaluators share the solver's record
        if self.guard.launched:
            out["health"] = self.guard.launched
        return out

    @property
    def health(self) -> dict:
        """The health guard's report (brush_sim.dem.health): ``{status: ok|warn|stopped, bounds,
        maxima, warnings, violations, ...}``, plain data."""
        return self.guard.as_dict()

    def advance(self, steps: int, *, on_chunk=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Run ``steps`` substeps in chunks of at most ``CHECK_STEPS``; after every chunk the wrench
        samples are read, the health guard checks the state (HealthError on a crossed bound unless
        the simulation keeps going) and ``on_chunk(steps, wall_s, times, force, torque)`` is called.
        Returns the wrench samples written meanwhile (times (n,) [s], force (n, 3) [N], torque
        (n, 3) [N m]). The one stepping loop of run_process, the Twin facade and the twin node."""
        ts, fs, qs = [], [], []
        done = 0
        self.guard.start()
        while done < steps:
            n = min(CHECK_STEPS, steps - done)
            t0 = _time.perf_counter()
            self.solver.simulate(self.state, self.control, n)
            t, f, q = self.sensors.read_series()
            ts.append(t), fs.append(f), qs.append(q)
            self.steps += n
            done += n
            try:
                self.guard.check(t, f)
            finally:  # the check is part of the cost of a chunk (also when it stops the run)
                wall = _time.perf_counter() - t0
                self.wall_time += wall
            if on_chunk is not None:
                on_chunk(n, wall, t, f, q)
        if not ts:
            return np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3))
        return np.concatenate(ts), np.concatenate(fs), np.concatenate(qs)

    def advance_steps(self, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``advance(steps)`` (the name callers used before the chunk hook existed)."""
        return self.advance(steps)

    def steps_for(self, duration: float) -> int:
        return max(0, int(round(duration / self.dt)))


# ----------------------------------------------------------------------------- process runner


def check_level_options(scene, *, device="cpu", keep_going: bool = False) -> None:
    """`UserError` naming each run option that the scene's fidelity level cannot do (nothing for the DEM):
    the realtime level runs on the CPU (numpy) and has no DEM health guard to keep going past."""
    if scene.model.fidelity != "realtime":
        return
    bad = []
    if str(device) != "cpu":
        bad.append(f"--device {device}: the realtime level runs on the CPU only (numpy, no Warp kernels)")
    if keep_going:
        bad.append("--keep-going: the realtime level has no DEM health guard to keep going past (it stops only "
                   "on a non-finite result)")
    if bad:
        raise UserError("model.fidelity = realtime: " + "; ".join(bad) + "; drop the option, or run the DEM with "
                        "--set model.fidelity=dem")


MIN_WINDOW_SAMPLES = 20  #: wrench samples every averaging window must hold


def window_sample_rate(requested: float, window: float, dt: float) -> tuple[float, str | None]:
    """The wrench sample rate [Hz] to use so that a ``window`` [s] holds at least
    ``MIN_WINDOW_SAMPLES`` samples: ``requested`` if it does, else raised (with a note); a
    `UserError` if even one sample per step ``dt`` [s] is not enough."""
    need = MIN_WINDOW_SAMPLES / window if window > 0 else math.inf
    if requested >= need:
        return float(requested), None
    if need > 1.0 / dt:
        raise UserError(f"the averaging window of {window:.4g} s holds {window / dt:.0f} steps of {dt:.3g} s: fewer "
                        f"than the {MIN_WINDOW_SAMPLES} wrench samples a mean needs; run longer (process.dwell, "
                        f"--sector) or lower the spindle speed")
    # whole steps per sample, so that the rate is exact
    steps = max(1, int(1.0 / (need * dt)))
    rate = 1.0 / (steps * dt)
    return rate, (f"outputs.wrench_sample_rate {requested:g} Hz would give {requested * window:.1f} samples in the "
                  f"{window:.4g} s averaging window; raised to {rate:.6g} Hz ({steps} steps per sample) for at "
                  f"least {MIN_WINDOW_SAMPLES}")


#: summary keys of the sensors (outputs.*): absent from the summary when their sensor is off
_SENSOR_KEYS = ("contact_area", "pressure_max", "pressure_mean", "contact_frequency", "contact_frequency_rules",
                "slipped_length",
                "total_contact_area", "total_contact_area_sample_rate", "tip_force_max")


@dataclass(frozen=True, kw_only=True)
class RunSummary:
    """The SI summary of a process run (docs/physics.md section 6); ``as_dict()`` is summary.json.

    Means are over the averaging ``window`` [s]; a value that cannot be measured is NaN and
    ``undefined`` says why (summary.json writes it as null next to that reason)."""

    scene: str
    mean_normal_force: float  #: F_n,mu [N]
    mean_tangential_force: float  #: F_t,mu [N]
    contact_area: float | None  #: A_c [m^2] (force map on)
    pressure_max: float | None  #: [Pa]
    pressure_mean: float | None  #: [Pa]
    contact_frequency: float | None  #: element-element onsets [Hz] (None: sensor off)
    contact_frequency_rules: dict | None  #: collisions per second under the four onset rules (docs/contacts.md)
    slipped_length: float | None  #: [m]
    total_contact_area: float | None  #: [m^2] sum over wrench samples
    total_contact_area_sample_rate: float | None  #: [Hz]
    time_step: float  #: [s]
    dt_crit: float  #: [s]
    dt_binding_mode: str
    steps: int
    sim_time: float  #: [s]
    wall_time: float  #: [s]
    real_time_factor: float  #: [-]
    device: str
    effects: dict
    contact_slot_overflow: int
    contact_slots: int
    neighbor_overflow: int
    neighbor_rebuilds: int
    initial_overlaps: dict
    window: tuple[float, float]  #: [s]
    program: str
    filament_count: int
    element_count: int
    contact_stiffness_workpiece: float  #: [N/m]
    contact_stiffness_filament: float  #: [N/m]
    kernels_launched: dict
    graphs: str
    reduced: dict | None
    wrench_sample_rate: float  #: [Hz] used (raised from outputs.wrench_sample_rate when the window needs it)
    window_samples: int  #: wrench samples inside the averaging window
    health: dict  #: brush_sim.dem.health report
    notes: tuple[str, ...] = ()
    undefined: dict = field(default_factory=dict)  #: key -> why it is NaN/None
    #: analysis windows of the program: start/end [s] and the cumulative sensors (slipped length [m],
    #: total contact area [m^2]) read at those times
    windows: dict = field(default_factory=dict)
    tip_force_max: dict | None = None  #: largest tip normal/tangential force [N] (tip_forces sensor on)
    spindle_speed: float | None = None  #: [rad/s] of the program
    fidelity: str = "dem"  #: the level that ran (model.fidelity): the DEM here; run_realtime writes "realtime"

    def as_dict(self) -> dict:
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d["window"] = list(self.window)
        d["notes"] = list(self.notes)
        for key in _SENSOR_KEYS:  # a sensor that is off is neither computed nor reported
            if d[key] is None:
                del d[key]
        return d

    # mapping access, for callers that read the summary as the dict it used to be
    def __getitem__(self, key):
        return self.as_dict()[key]

    def get(self, key, default=None):
        return self.as_dict().get(key, default)


def run_process(scene, *, device="cpu", sector_deg: float | None = None, progress: bool = True,
                base_dir=None, max_time: float | None = None, clamps=None, keep_going: bool = False,
                on_simulation=None) -> RunResult:
    """Run the scene's program (or the reduced sector pass) and measure (module doc).

    The scene's ``model.fidelity`` picks the level: ``dem`` runs this DEM, ``realtime`` runs the same
    program on the realtime level (:func:`brush_sim.realtime.run_realtime`, same summary keys and
    outputs, ``summary['fidelity'] = 'realtime'``); options that level cannot do are refused
    (:func:`check_level_options`).

    The health guard checks every chunk (brush_sim.dem.health): a crossed bound raises
    `HealthError` unless ``keep_going``, which records it in the summary's ``health`` instead.
    ``on_simulation(sim)`` is called once the `Simulation` is built, before it steps (a
    measurement can attach an observer there, e.g. brush_sim.bench.fcp)."""
    from brush_sim.dem.sensors import contact_metrics
    from brush_sim.process import MotionProgram, program_from_scene

    check_max_time(max_time)
    if scene.model.fidelity == "realtime":
        check_level_options(scene, device=device, keep_going=keep_going)
        if on_simulation is not None:
            raise UserError("model.fidelity = realtime: on_simulation observes a DEM Simulation, which the "
                            "realtime level does not build; run the DEM with model.fidelity=dem")
        from brush_sim.realtime.runner import run_realtime

        return run_realtime(scene, sector_deg=sector_deg, clamps=clamps, base_dir=base_dir, progress=progress,
                            max_time=max_time)
    plan = sector_plan(scene, sector_deg) if sector_deg else None
    sector = None
    if plan is not None:
        full = program_from_scene(scene)
        t0, _ = full.dwell_window
        p = full.position(t0)
        prog = MotionProgram(name="sector_pass_at_full_infeed", times=(0.0, plan.end_time),
                             positions=(tuple(p), tuple(p)), phases=("dwell",),
                             spindle_speed_rad_s=full.spindle_speed_rad_s, surface_normal=full.surface_normal,
                             orientation_xyzw=full.orientation_xyzw, tip_envelope=full.tip_envelope,
                             analysis_windows=(("dwell",) + plan.window,))
        sector = plan.sector
    else:
        prog = program_from_scene(scene)
    w0, w1, end, notes, early = prog.run_window(max_time)
    from brush_sim.derived import derive

    rate, note = scene.outputs.wrench_sample_rate, None
    if early is None:
        rate, note = window_sample_rate(rate, w1 - w0, derive(scene).time_step)
    if note:
        notes.append(note)
    sim = Simulation(scene, device=device, sector=sector, program=prog, base_dir=base_dir, clamps=clamps,
                     keep_going=keep_going, wrench_sample_rate=rate)
    for pos in prog.positions:
        sim.check_clearance(pos)
    overlaps = sim.initial_overlaps()
    sim.driver.set_keyframes(prog.times, prog.positions)
    if on_simulation is not None:
        on_simulation(sim)
    # every analysis window's ends are chunk edges too: the cumulative sensors are read there
    marks = {float(t) for _, a, b in prog.analysis_windows for t in (a, b) if 0.0 < t < end}
    edges = sorted({0.0, min(w0, end), w1, end} | marks)
    bar = None
    try:
        from tqdm import tqdm
    except ImportError:  # a bare GPU machine: no progress bar
        progress = False
    if progress:
        bar = tqdm(total=end, unit="s(sim)", bar_format="{l_bar}{bar}| {n:.4f}/{total:.4f} s sim "
                                                        "[{elapsed}<{remaining}{postfix}]")

    tips = sim.sensors.spec.tip_forces
    tip_max = np.zeros(2)

    def on_chunk(n, wall, t, f, q):
        if tips:  # tip forces are a snapshot: the largest over the chunk ends
            np.maximum(tip_max, sim.sensors.tip_forces().max(axis=0), out=tip_max)
        if bar is not None:
            bar.update(min(n * sim.dt, bar.total - bar.n))
            bar.set_postfix_str(f"RTF {n * sim.dt / max(wall, 1e-9):.2e}")

    ts, fs, qs = [], [], []
    t_now = 0.0
    at_marks = {}
    try:
        for a, b in zip(edges[:-1], edges[1:]):
            sim.sensors.set_window(w0 <= a < w1)
            steps_total = sim.steps_for(b - t_now)
            t, f, q = sim.advance(steps_total, on_chunk=on_chunk)
            ts.append(t), fs.append(f), qs.append(q)
            t_now += steps_total * sim.dt
            if b in marks:
                at_marks[b] = {"time": sim.sim_time, "slipped_length": sim.sensors.slipped_length(),
                               "total_contact_area": sim.sensors.total_contact_area()}
    finally:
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
    undefined = {}
    n_win = int(in_win.sum())
    if not n_win:
        why = early or f"no wrench sample fell in the averaging window [{w0:.6g}, {w1:.6g}] s"
        undefined.update(mean_normal_force=why, mean_tangential_force=why)
    mean_fn = float(fn[in_win].mean()) if n_win else float("nan")
    mean_ft = float(ft[in_win].mean()) if n_win else float("nan")
    for key, val in (("mean_normal_force", mean_fn), ("mean_tangential_force", mean_ft)):
        if n_win and not math.isfinite(val):
            undefined[key] = "non-finite wrench samples in the window (see health)"
    cf_on = sim.sensors.spec.contact_frequency
    summary = RunSummary(
        scene=scene.name, mean_normal_force=mean_fn, mean_tangential_force=mean_ft,
        contact_area=metrics.get("contact_area"), pressure_max=metrics.get("pressure_max"),
        pressure_mean=metrics.get("pressure_mean"),
        contact_frequency=sim.sensors.contact_frequency() if cf_on else None,
        contact_frequency_rules=sim.sensors.contact_frequency_rules() if cf_on else None,
        slipped_length=sim.sensors.slipped_length(), total_contact_area=sim.sensors.total_contact_area(),
        total_contact_area_sample_rate=sim.sensors.spec.wrench_sample_rate if sim.sensors.spec.total_contact_area else None,
        time_step=sim.dt, dt_crit=sim.solver.dt_crit, dt_binding_mode=sim.solver.limit.mode, steps=sim.steps,
        sim_time=sim.steps * sim.dt, wall_time=sim.wall_time,
        real_time_factor=sim.steps * sim.dt / max(sim.wall_time, 1e-12), device=sim.device,
        effects=sim.analysis.as_dict(), contact_slot_overflow=cnt["slot_overflow"], contact_slots=sim.contact.slots,
        neighbor_overflow=cnt["neighbor_overflow"], neighbor_rebuilds=cnt["neighbor_rebuilds"],
        initial_overlaps=overlaps, window=(w0, w1), program=prog.name, filament_count=sim.model.filament_count,
        element_count=sim.model.element_count, contact_stiffness_workpiece=sim.contact.k_workpiece,
        contact_stiffness_filament=sim.contact.k_filament, kernels_launched=sim.launched(),
        graphs=sim.graph_note if sim.solver.use_graphs else "off",
        reduced=None if plan is None else {
            "sector_deg": float(sector_deg), "filaments": sim.model.filament_count,
            "of_full_tool": sim.layout.full_count,
            "note": "sector of the full pattern (same density); plate at full infeed from t=0 (approach "
                    "skipped), means while the sector covers the whole contact zone"},
        wrench_sample_rate=sim.sensors.spec.wrench_sample_rate, window_samples=n_win, health=sim.health,
        notes=tuple(notes), undefined=undefined,
        windows={name: {"start": a, "end": b, "at_start": at_marks.get(a), "at_end": at_marks.get(b)}
                 for name, a, b in prog.analysis_windows},
        spindle_speed=float(prog.spindle_speed_rad_s),
        tip_force_max=None if not tips else {"normal": float(tip_max[0]), "tangential": float(tip_max[1]),
                                             "note": "largest of the per-tip snapshots at the chunk ends"})
    return RunResult(summary=summary, times=times, force=force, torque=torque, force_map=fmap,
                     contact_frequency_map=cfmap, grid=sim.sensors.spec.grid, extra={"simulation": sim})
