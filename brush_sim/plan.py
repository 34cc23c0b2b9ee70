"""What a process run will cost, said before it starts, and the cheaper ways to run it.

:func:`plan_run` counts the steps (the program's sim time over the scene's time step) and the
elements, and estimates the wall time from measured costs per element-step (:data:`COSTS`, from the
runs in docs/benchmarks.md). A scene at ``model.fidelity: realtime`` runs the realtime level
(brush_sim.realtime): its plan counts the model's internal steps and estimates the wall time from
its measured real-time factors (:data:`REALTIME_COSTS`, docs/fidelity.md). The estimate is an order
of magnitude for planning: the progress bar of the run itself shows the measured rate.
:func:`refused_with_sector` names overrides that a sector run ignores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from brush_sim.errors import ParameterError, UserError

__all__ = ["Cost", "COSTS", "REALTIME_COSTS", "RunPlan", "plan_run", "realtime_path", "refused_with_sector",
           "SECTOR_IGNORES"]


@dataclass(frozen=True)
class Cost:
    """Measured wall time per element-step [s] (with and without inter-filament contact) and the
    fixed cost per step [s] (launches, sensors, host work) on one kind of device: a step costs
    ``per_step_floor + elements * per element-step``."""

    with_contact: float
    without_contact: float
    per_step_floor: float
    source: str


#: Costs measured with the project's benchmarks (docs/benchmarks.md). Warp's CPU kernels run on one
#: thread, so the CPU figure does not scale with the core count.
COSTS: dict[str, Cost] = {
    "cpu": Cost(with_contact=1.95e-7, without_contact=8.0e-8, per_step_floor=1.0e-4,
                source="vm (2-core): 16 ms per step for the 81,880-element seed-1 tool with inter-filament "
                       "contact, 0.41x that without (bench fidelity), 0.1 ms per step for 80 elements; up to 4x "
                       "more on a loaded machine"),
    "cuda": Cost(with_contact=2.1e-9, without_contact=2.9e-10, per_step_floor=6e-6,
                 source="H100: 174.7 us per step for the 81,880-element tool with inter-filament contact, "
                        "23.4 us plate only, 6 us for one filament (GPU sections of docs/benchmarks.md)"),
}

#: Wall time per second of sim time of the realtime level [s/s] by evaluation path (docs/fidelity.md:
#: "Realtime level: speed on the full tool" and the cup brush comparison), and where it was measured.
REALTIME_COSTS: dict[str, tuple[float, str]] = {
    "planar": (0.72, "fast path of a round brush over a plate: RTF 1.4 or more for the full 4094-filament "
                     "seed-1 tool, vm (2-core, shared)"),
    "general": (1.35, "general path (cup brushes, tilted plates): every filament near the plate at every step; "
                      "RTF 0.74-1.13 for the 36-rod cup brush with its force map, vm (2-core, shared)"),
}
REALTIME_STEP = 25e-6  #: [s] default internal step of the realtime level (Calibration.evaluation_step)

#: process keys whose value a sector run does not use (it starts at full infeed and runs one pass)
SECTOR_IGNORES = ("process.dwell", "process.feed_rate", "process.start_gap", "process.settle_revolutions")


def _device_kind(device: str) -> str:
    return "cuda" if str(device).startswith("cuda") else "cpu"


def format_duration(s: float) -> str:
    """A wall time [s] in the unit a person reads best."""
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    if s < 3 * 86400:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"


@dataclass(frozen=True, kw_only=True)
class RunPlan:
    """Steps, elements and the estimated wall time of one run (SI units)."""

    scene: str
    device: str
    filaments: int
    elements: int
    time_step: float  #: dt [s]
    sim_time: float  #: simulated time [s]
    steps: int
    inter_filament: bool
    seconds_per_step: float  #: estimated wall time per step [s]
    estimated_wall_time: float  #: [s]
    sector_deg: float | None = None
    cheaper: tuple[str, ...] = ()
    fidelity: str = "dem"  #: the level that will run (model.fidelity)
    path: str | None = None  #: realtime level: planar (fast path) or general

    def lines(self) -> list[str]:
        """The plan as console lines (units included); the first names the level that runs."""
        what = f"a {self.sector_deg:g} deg sector" if self.sector_deg else "the whole tool"
        if self.fidelity == "realtime":
            per, src = REALTIME_COSTS[self.path or "general"]
            return [f"plan: {self.scene} on the realtime level (model.fidelity = realtime, brush_sim.realtime) on "
                    f"cpu, {what}: {self.filaments} filaments, {self.steps:,} steps of {self.time_step * 1e6:.3g} us "
                    f"= {self.sim_time * 1e3:.3g} ms sim time",
                    f"plan: estimated wall time {format_duration(self.estimated_wall_time)} ({self.path} path, about "
                    f"{per:.2g} s per s of sim time: {src}) plus the build: seconds with the elastica tables "
                    f"cached or shipped, about a minute to tabulate them otherwise"]
        out = [f"plan: {self.scene} on {self.device}, {what}, DEM level: {self.filaments} filaments, "
               f"{self.elements} elements, "
               f"{self.steps:,} steps of {self.time_step * 1e9:.1f} ns = {self.sim_time * 1e3:.3g} ms sim time",
               f"plan: estimated wall time {format_duration(self.estimated_wall_time)} (about "
               f"{self.seconds_per_step * 1e3:.3g} ms per step; inter-filament contact "
               f"{'on' if self.inter_filament else 'off'}; {COSTS[_device_kind(self.device)].source})"]
        if self.cheaper:
            out.append("plan: cheaper ways:")
            out += [f"  {c}" for c in self.cheaper]
        return out


def _estimate(device: str, elements: int, inter_filament: bool) -> float:
    c = COSTS[_device_kind(device)]
    per = c.with_contact if inter_filament else c.without_contact
    return c.per_step_floor + elements * per


def _counts(scene, sector_deg: float | None, max_time: float | None) -> tuple[int, int, float, float]:
    """(filaments, elements, dt [s], sim time [s]) of a run."""
    from brush_sim.derived import derive
    from brush_sim.process import program_from_scene

    filaments = int(scene.tool.filament_count)
    if sector_deg:
        from brush_sim.dem.run import sector_plan

        sim_time = sector_plan(scene, sector_deg).end_time
        filaments = max(1, round(filaments * min(sector_deg, 360.0) / 360.0))
    else:
        sim_time = program_from_scene(scene).duration
    if max_time is not None:
        sim_time = min(sim_time, max_time)
    return filaments, filaments * int(scene.model.elements_per_filament), derive(scene).time_step, sim_time


def plan_run(scene, *, device: str = "cpu", sector_deg: float | None = None,
             max_time: float | None = None) -> RunPlan:
    """The plan of ``brush-sim run`` for ``scene`` (module doc); ``cheaper`` lists the cheaper ways with
    their estimates (a sector, a GPU, fewer elements per filament, the realtime level) when the run would
    take over a minute."""
    if scene.model.fidelity == "realtime":
        return _plan_realtime(scene, sector_deg=sector_deg, max_time=max_time)
    inter = scene.effects.inter_filament_contact.value != "off"
    filaments, elements, dt, sim_time = _counts(scene, sector_deg, max_time)
    steps = max(1, int(round(sim_time / dt)))
    per_step = _estimate(device, elements, inter)
    wall = steps * per_step
    cheaper: list[str] = []
    if wall > 60.0:
        cheaper = _cheaper(scene, device=device, sector_deg=sector_deg, max_time=max_time, inter=inter)
    return RunPlan(scene=scene.name, device=str(device), filaments=filaments, elements=elements, time_step=dt,
                   sim_time=sim_time, steps=steps, inter_filament=inter, seconds_per_step=per_step,
                   estimated_wall_time=wall, sector_deg=sector_deg, cheaper=tuple(cheaper))


def realtime_path(scene) -> str:
    """The realtime level's evaluation path for ``scene``: ``planar`` (the fast path: a round brush over
    a plate in the program's default orientation) or ``general`` (brush_sim.realtime.model)."""
    from brush_sim.process import program_from_scene

    q = tuple(float(v) for v in program_from_scene(scene, program="live").orientation_xyzw)
    return "planar" if scene.tool.kind == "round" and q == (0.0, 0.0, 0.0, 1.0) else "general"


def _plan_realtime(scene, *, sector_deg, max_time) -> RunPlan:
    from brush_sim.process import program_from_scene

    filaments = int(scene.tool.filament_count) if scene.tool.kind == "round" else None
    if sector_deg:
        from brush_sim.dem.run import sector_plan

        sim_time = sector_plan(scene, sector_deg).end_time
        filaments = max(1, round(filaments * min(sector_deg, 360.0) / 360.0))
    else:
        sim_time = program_from_scene(scene).duration
    if filaments is None:
        from brush_sim.dem.brush import tool_layout

        filaments = tool_layout(scene).count
    if max_time is not None:
        sim_time = min(sim_time, max_time)
    rate = float(scene.outputs.wrench_sample_rate)
    interval = 1.0 / rate
    dt = interval / max(1, math.ceil(interval / REALTIME_STEP - 1e-9))
    path = realtime_path(scene)
    per = REALTIME_COSTS[path][0]
    return RunPlan(scene=scene.name, device="cpu", filaments=filaments, elements=0, time_step=dt, sim_time=sim_time,
                   steps=max(1, int(round(sim_time / dt))), inter_filament=False, seconds_per_step=per * dt,
                   estimated_wall_time=per * sim_time, sector_deg=sector_deg, fidelity="realtime", path=path)


def _cost(scene, device, sector_deg, max_time, inter) -> float:
    filaments, elements, dt, sim_time = _counts(scene, sector_deg, max_time)
    return max(1, round(sim_time / dt)) * _estimate(device, elements, inter)


def _cheaper(scene, *, device, sector_deg, max_time, inter) -> list[str]:
    out = []
    if scene.tool.kind == "round" and not sector_deg:
        for deg in (60.0, 120.0):
            try:
                out.append(f"--sector {deg:g}: one pass of a {deg:g} deg sector at full infeed, about "
                           f"{format_duration(_cost(scene, device, deg, max_time, inter))}")
                break
            except UserError:  # too small for this infeed: try the larger one
                continue
    if _device_kind(device) == "cpu":
        out.append(f"--device cuda (a GPU, docs/gpu.md): about "
                   f"{format_duration(_cost(scene, 'cuda', sector_deg, max_time, inter))}")
    n = int(scene.model.elements_per_filament)
    if n > 5:
        coarse = max(5, n // 2)
        model = scene.model.model_copy(update={"elements_per_filament": coarse})
        lighter = scene.model_copy(update={"model": model})
        out.append(f"--set model.elements_per_filament={coarse} (coarser level, see the fidelity table in "
                   f"docs/benchmarks.md): about {format_duration(_cost(lighter, device, sector_deg, max_time, inter))}")
    if scene.workpiece.kind == "plate":
        rt = scene.model_copy(update={"model": scene.model.model_copy(update={"fidelity": "realtime"})})
        out.append(f"--set model.fidelity=realtime (the reduced-order realtime level, docs/fidelity.md, its "
                   f"accuracy against the DEM there): about "
                   f"{format_duration(_plan_realtime(rt, sector_deg=sector_deg, max_time=max_time).estimated_wall_time)} "
                   f"plus its build")
    out.append("--max-time S: stop after S seconds of sim time")
    return out


def refused_with_sector(overrides: list[str] | tuple[str, ...], sector_deg: float | None) -> None:
    """`ParameterError` ("overrides") for an override that a sector run would silently ignore."""
    if not sector_deg:
        return
    keys = [o.split("=", 1)[0].strip() for o in overrides]
    ignored = [k for k in keys if k in SECTOR_IGNORES]
    if ignored:
        raise ParameterError("overrides", f"{', '.join(ignored)}: not used by a sector run (it starts at full "
                                          "infeed and averages over one pass of the sector, whose angle sets the "
                                          "time); drop the override or the sector")
