"""Runtime health guard of a DEM run (host side; the reduction is kernels_health.health_kernel).

After every chunk of substeps :meth:`HealthGuard.check` launches one reduction over the elements
(one host read of 7 numbers) and compares, against bounds taken from the scene
(:func:`health_bounds`, all SI):

=================  ==========================================================================
check              bound
=================  ==========================================================================
non-finite state   any NaN/inf in x, q, v, w
element speed      |v - omega x r| (relative to the rigid hub rotation) <= 3 (omega r_tip +
                   v_workpiece) + 2 pi f1 sqrt(2 l_free max(a_e, d_f)): the kinematic speeds plus
                   the free vibration of a filament released from the deflection the infeed forces
energy             elastic + kinetic (relative to the rigid rotation) - centrifugal potential (the
                   energy in the rotating hub frame) <= E_0 + 2 W_in + N_f x 1 uJ,
                   with W_in = sum over steps of |F| (|v_workpiece| + omega r_tip) dt (the sensor
                   tick sums it on the device), an upper estimate of the work the workpiece and
                   the hub drive put in
slot overflow      element-element contacts that found no history slot <= 0.1 % of the
                   contact-steps (any at all is a warning)
stress             |sigma_axial| + sigma_bending at any joint <= the filament material's yield
                   strength (brush_sim.materials); a warning instead where that strength is an
                   assumption (Material.assumed), a stop where it is sourced
force              |F| on the workpiece <= N_f x sigma_y x A_f (every filament at its axial
                   yield load at once)
=================  ==========================================================================

A crossed bound raises :class:`HealthError` (a UserError: the CLIs print its one line and exit 2)
naming what crossed which bound, when (sim time), on which filament, and what to change. With
``keep_going`` it is recorded instead (``violations``) and the run goes on. :meth:`as_dict` is
the plain ``{status, bounds, maxima, warnings, violations, checks}`` that goes into summary.json
(``health``), ``Simulation.health`` and ``Twin.health``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from brush_sim.errors import UserError

__all__ = ["HealthError", "HealthBounds", "HealthGuard", "health_bounds"]

ENERGY_WORK_FACTOR = 2.0  #: [-] on the work estimate W_in
ENERGY_MARGIN_PER_FILAMENT = 1.0e-6  #: [J]
OVERFLOW_RATIO_MAX = 1.0e-3  #: [-] slot overflows per element-element contact-step
SPEED_KINEMATIC_FACTOR = 3.0  #: [-] on omega r_tip + v_workpiece


class HealthError(UserError):
    """A run crossed a health bound; ``report`` is the guard's ``as_dict()`` at that moment."""

    def __init__(self, message: str, report: dict | None = None):
        super().__init__(message)
        self.report = report or {}


@dataclass(frozen=True, kw_only=True)
class HealthBounds:
    """The guard's bounds (module doc), SI."""

    speed: float  #: [m/s] element speed relative to the rigid rotation
    stress: float | None  #: [Pa] yield strength of the filament material (None: unknown, not checked)
    stress_assumed: bool  #: the yield strength is an assumption: crossing it warns, it does not stop
    force: float  #: [N] workpiece force magnitude
    overflow_ratio: float  #: [-] slot overflows per element-element contact-step
    energy_margin: float  #: [J] added to E_0 + 2 W_in
    energy_work_factor: float  #: [-]
    workpiece_speed: float  #: [m/s] largest programmed workpiece speed used in the speed bound
    tip_speed: float  #: [m/s] omega r_tip
    release_speed: float  #: [m/s] 2 pi f1 sqrt(2 l_free max(a_e, d_f))

    def as_dict(self) -> dict:
        return asdict(self)


def health_bounds(scene, *, filament_count: int, omega: float, workpiece_speed: float = 0.0) -> HealthBounds:
    """Bounds of the module doc for ``scene`` with ``filament_count`` filaments, spindle speed
    ``omega`` [rad/s] and the largest workpiece speed ``workpiece_speed`` [m/s]."""
    from brush_sim import mechanics
    from brush_sim.materials import get_material

    tool, proc = scene.tool, scene.process
    mat = get_material(tool.material)
    n = scene.model.elements_per_filament
    fixed = getattr(tool, "fixed_root_elements", 0)
    l_free = tool.filament_length * (n - fixed) / n
    f1 = mechanics.cantilever_first_frequency(E=mat.E, density=mat.rho, length=l_free,
                                              diameter=tool.filament_diameter)
    deflection = math.sqrt(2.0 * l_free * max(proc.infeed, tool.filament_diameter))
    release = 2.0 * math.pi * f1 * deflection
    tip = abs(omega) * tool.tip_radius
    area = mechanics.section(tool.filament_diameter).area
    sigma_y = mat.yield_strength
    f_axial = (sigma_y if sigma_y else 0.01 * mat.E) * area
    return HealthBounds(speed=SPEED_KINEMATIC_FACTOR * (tip + workpiece_speed) + release, stress=sigma_y,
                        stress_assumed="yield_strength" in mat.assumed,
                        force=filament_count * f_axial, overflow_ratio=OVERFLOW_RATIO_MAX,
                        energy_margin=filament_count * ENERGY_MARGIN_PER_FILAMENT,
                        energy_work_factor=ENERGY_WORK_FACTOR, workpiece_speed=float(workpiece_speed),
                        tip_speed=tip, release_speed=release)


def _program_speed(program) -> float:
    """Largest segment speed [m/s] of a motion program's keyframes."""
    t = np.asarray(program.times, float)
    if len(t) < 2:
        return 0.0
    p = np.asarray(program.positions, float)
    return float(np.max(np.linalg.norm(np.diff(p, axis=0), axis=1) / np.diff(t)))


class HealthGuard:
    """Checks a :class:`brush_sim.dem.run.Simulation` after every chunk (module doc)."""

    def __init__(self, sim, *, keep_going: bool = False):
        import warp as wp

        self.sim = sim
        self.keep_going = bool(keep_going)
        m = sim.model
        self.bounds = health_bounds(sim.scene, filament_count=m.filament_count, omega=sim.omega,
                                    workpiece_speed=_program_speed(sim.program))
        from brush_sim.dem.kernels_health import ACC_COUNT

        self._acc = wp.zeros(ACC_COUNT, dtype=float, device=m.device)
        self._speed = wp.zeros(m.element_count, dtype=float, device=m.device)
        self._stress = wp.zeros(m.element_count, dtype=float, device=m.device)
        self._total_mass = float(m.host["element_mass"].sum())
        self.energy0: float | None = None
        self.work_in = 0.0  #: [J] W_in so far
        self.checks = 0
        self.launched = 0
        self.warnings: list[str] = []
        self.violations: list[str] = []
        self.stopped = False
        self.maxima = {"speed": 0.0, "stress": 0.0, "axial_stress": 0.0, "bending_stress": 0.0, "force": 0.0,
                       "energy": 0.0, "energy_allowed": 0.0, "slot_overflow_ratio": 0.0, "nonfinite_elements": 0}
        self._last_counters = {"slot_overflow": 0, "element_contact_steps": 0, "neighbor_overflow": 0,
                               "pair_list_late": 0}
        self._speed_work = 0.0  #: [J] from spindle-speed changes
        self._omega_max = abs(float(sim.omega))
        self._last_omega = None
        self._warned: set[str] = set()

    # ------------------------------------------------------------ device reduction
    def reduce(self) -> dict:
        """One reduction over the current state: nonfinite, speed, stress [Pa], energy [J]."""
        import warp as wp

        from brush_sim.dem import kernels_health as kh

        sim, m = self.sim, self.sim.model
        st = sim.state
        self._acc.zero_()
        wp.launch(kh.health_kernel, dim=m.element_count,
                  inputs=[st.x, st.q, st.v, st.w, st.hub_angle, sim.control.hub_speed, m.element_mass,
                          m.element_inertia, m.element_radius, m.element_half_length, m.element_kinematic,
                          m.element_index, m.element_filament, m.filament_root, m.filament_root_q,
                          m.joint_stiffness, m.element_rest_x],
                  outputs=[self._acc, self._speed, self._stress], device=m.device)
        self.launched += 1
        a = self._acc.numpy().astype(np.float64)
        return {"nonfinite": int(round(a[kh.ACC_NONFINITE])), "speed": a[kh.ACC_SPEED], "stress": a[kh.ACC_STRESS],
                "axial_stress": a[kh.ACC_AXIAL], "bending_stress": a[kh.ACC_BENDING],
                "kinetic": a[kh.ACC_KINETIC], "elastic": a[kh.ACC_ELASTIC], "centrifugal": a[kh.ACC_CENTRIFUGAL],
                "energy": a[kh.ACC_KINETIC] + a[kh.ACC_ELASTIC] - a[kh.ACC_CENTRIFUGAL]}

    def start(self) -> None:
        """Record the initial energy E_0 (before the first step; later calls do nothing)."""
        if self.energy0 is None:
            r = self.reduce()
            self.energy0 = float(r["energy"]) if math.isfinite(r["energy"]) else 0.0
            self._last_omega = float(self.sim.control.hub_speed.numpy()[0])
            self._set_work_speed(self._last_omega)

    def _set_work_speed(self, omega: float) -> None:
        self.sim.sensors.arrays.work_speed.fill_(float(abs(omega) * self.sim.scene.tool.tip_radius))

    def _where(self, per_element) -> str:
        m = self.sim.model
        vals = per_element.numpy()
        k = int(np.nanargmax(vals))
        fil = int(m.host["element_filament"][k])
        idx = int(m.host["element_index"][k])
        return f"filament {fil}, element {idx} of {int(m.host['filament_element_count'][fil])}"

    def _nonfinite_where(self) -> str:
        st = self.sim.state
        bad = np.zeros(self.sim.model.element_count, bool)
        for name in ("x", "q", "v", "w"):
            bad |= ~np.isfinite(getattr(st, name).numpy()).all(axis=1)
        if not bad.any():
            return "no element located"
        k = int(np.argmax(bad))
        return f"first at filament {int(self.sim.model.host['element_filament'][k])}, element {int(self.sim.model.host['element_index'][k])}"

    # ------------------------------------------------------------ per chunk
    def check(self, times: np.ndarray, force: np.ndarray) -> None:
        """Check the state after a chunk whose wrench samples are ``times`` (n,) [s] and ``force``
        (n, 3) [N]; raise HealthError (or record it with keep_going)."""
        sim = self.sim
        self.start()
        self.checks += 1
        t_now = sim.sim_time
        omega = float(sim.control.hub_speed.numpy()[0])
        if self._last_omega is not None and omega != self._last_omega:
            # a spindle-speed change turns rigid-rotation energy into relative kinetic energy
            r_tip = sim.scene.tool.tip_radius
            self._speed_work += 0.5 * self._total_mass * ((omega - self._last_omega) * r_tip) ** 2
            self._set_work_speed(omega)
            if abs(omega) > self._omega_max:  # a faster spindle (twin commands): the speed bound follows
                self._omega_max = abs(omega)
                self.bounds = health_bounds(sim.scene, filament_count=sim.model.filament_count, omega=omega,
                                            workpiece_speed=self.bounds.workpiece_speed)
        self._last_omega = omega
        b = self.bounds
        w = float(sim.sensors.arrays.work_acc.numpy()[0])
        self.work_in = (w if math.isfinite(w) else self.work_in) + self._speed_work
        fmag = np.linalg.norm(force, axis=1) if len(force) else np.zeros(0)
        r = self.reduce()
        problems: list[tuple[str, str]] = []  # (message, where-kind)
        mx = self.maxima
        mx["nonfinite_elements"] = max(mx["nonfinite_elements"], r["nonfinite"])
        if r["nonfinite"] or (len(fmag) and not np.all(np.isfinite(fmag))):
            what = f"{r['nonfinite']} elements" if r["nonfinite"] else "the workpiece force"
            problems.append((f"non-finite state ({what} NaN/inf; {self._nonfinite_where()})",
                             "lower model.safety_factor (or model.time_step)"))
        else:
            for key in ("speed", "stress", "axial_stress", "bending_stress"):
                mx[key] = max(mx[key], float(r[key]))
            if r["speed"] > b.speed:
                problems.append((f"element speed {r['speed']:.4g} m/s (relative to the rigid rotation) crossed its "
                                 f"bound {b.speed:.4g} m/s ({self._where(self._speed)})",
                                 "lower model.safety_factor or model.time_step, raise model.damping_ratio, or "
                                 "check model.contact_stiffness_factor"))
            if b.stress is not None and r["stress"] > b.stress and b.stress_assumed:
                self._warn("stress", f"rod stress {r['stress'] / 1e6:.4g} MPa by t = {t_now:.6g} s passed the assumed "
                                     f"yield strength {b.stress / 1e6:.4g} MPa of {sim.scene.tool.material} "
                                     f"({self._where(self._stress)}); an assumption, so a warning, not a stop "
                                     f"(maxima.stress has the largest)")
            elif b.stress is not None and r["stress"] > b.stress:
                problems.append((f"rod stress {r['stress'] / 1e6:.4g} MPa (axial {r['axial_stress'] / 1e6:.4g} + "
                                 f"bending {r['bending_stress'] / 1e6:.4g} MPa at most) crossed the yield strength "
                                 f"{b.stress / 1e6:.4g} MPa of {sim.scene.tool.material} ({self._where(self._stress)})",
                                 "the filaments would yield: lower process.infeed or process.feed_rate, or use a "
                                 "material with a higher yield strength"))
            energy = float(r["energy"])
            allowed = (self.energy0 or 0.0) + b.energy_work_factor * self.work_in + b.energy_margin
            mx["energy"] = max(mx["energy"], energy)
            mx["energy_allowed"] = allowed
            if energy > allowed:
                problems.append((f"mechanical energy {energy:.4g} J (elastic {r['elastic']:.4g} + kinetic "
                                 f"{r['kinetic']:.4g} - centrifugal {r['centrifugal']:.4g}, hub frame) crossed "
                                 f"E_0 + {b.energy_work_factor:g} W_in + margin = "
                                 f"{allowed:.4g} J (W_in = {self.work_in:.4g} J put in)",
                                 "lower model.safety_factor or model.time_step; check initial_overlaps in the summary"))
        if len(fmag) and np.all(np.isfinite(fmag)):
            f_max = float(fmag.max())
            mx["force"] = max(mx["force"], f_max)
            if f_max > b.force:
                k = int(np.argmax(fmag))
                problems.append((f"workpiece force {f_max:.4g} N at t = {times[k]:.6g} s crossed its plausibility "
                                 f"bound {b.force:.4g} N ({sim.model.filament_count} filaments at their axial yield "
                                 f"load)", "lower process.infeed or model.contact_stiffness_factor"))
        c = sim.sensors.counters()
        d_ovf = c["slot_overflow"] - self._last_counters["slot_overflow"]
        d_ee = c["element_contact_steps"] - self._last_counters["element_contact_steps"]
        d_nbr = c["neighbor_overflow"] - self._last_counters["neighbor_overflow"]
        d_late = c["pair_list_late"] - self._last_counters["pair_list_late"]
        self._last_counters = {k: c[k] for k in self._last_counters}
        if d_ovf > 0:
            ratio = d_ovf / max(d_ee + d_ovf, 1)
            mx["slot_overflow_ratio"] = max(mx["slot_overflow_ratio"], ratio)
            what, change = _overflow_words(sim)
            if ratio > b.overflow_ratio:
                problems.append((f"{d_ovf} element-element contacts {what} in the last chunk "
                                 f"({ratio:.3%} of contact-steps, bound {b.overflow_ratio:.1%})", change))
            else:
                self._warn("slot_overflow", f"{d_ovf} element-element contacts {what} by t = "
                                            f"{t_now:.6g} s ({ratio:.3%} of contact-steps)")
        if d_nbr > 0:
            self._warn("neighbor_overflow", f"{d_nbr} neighbour-list entries dropped by t = {t_now:.6g} s")
        if d_late > 0:  # the pair list's no-miss rule broken (brush_sim.dem.contacts.FilamentContacts)
            self._warn("pair_list_late", f"{d_late} element rebuilds found an element more than skin / 2 "
                                         f"({0.5e3 * sim.contact.skin:.3g} mm) from its pair-list reference by "
                                         f"t = {t_now:.6g} s: pairs may have been missed; raise model.verlet_skin")
        if b.stress is None:
            self._warn("stress", f"{sim.scene.tool.material} has no yield strength in brush_sim.materials: "
                                 "stresses are reported, not checked")
        for what, advice in problems:
            line = f"health: {what} by t = {t_now:.6g} s; {advice}"
            if self.keep_going:
                self.violations.append(line)
            else:
                self.stopped = True
                raise HealthError(line + " (--keep-going records this instead of stopping)", self.as_dict())

    def _warn(self, key: str, line: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.warnings.append(line)

    @property
    def status(self) -> str:
        if self.stopped:
            return "stopped"
        return "warn" if (self.warnings or self.violations) else "ok"

    def as_dict(self) -> dict:
        """``{status: ok|warn|stopped, bounds, maxima, warnings, violations, checks, ...}`` (plain data)."""
        return {"status": self.status, "bounds": self.bounds.as_dict(), "maxima": dict(self.maxima),
                "warnings": list(self.warnings), "violations": list(self.violations), "checks": self.checks,
                "energy_initial": self.energy0, "work_in": self.work_in, "keep_going": self.keep_going,
                "sim_time": self.sim.sim_time}


def _overflow_words(sim) -> tuple[str, str]:
    """What an element-element contact "without room" (counter C_SLOT_OVERFLOW) was, and what to
    change, for the evaluator the run uses: the pair list's touch list (brush_sim.dem.contacts
    FilamentContacts: such a contact gets no force that step) or the slot table it replaced."""
    fc = getattr(sim, "filament_contacts", None)
    room = getattr(fc, "touch_pair", None)
    if room is not None:
        return (f"found no room in the touch list ({room.shape[0]} pairs touching at once) and got no force",
                "the filaments press together more densely than the list was sized for (every pinned pair "
                "plus a quarter of the elements): lower process.infeed, or model.initial_overlaps=exclude "
                "for a tool whose clamped filaments overlap")
    return (f"found no history slot ({sim.contact.slots} slots)",
            f"raise model.contact_slots (now {sim.contact.slots}, at most 31)")
