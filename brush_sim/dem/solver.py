"""`Solver`: one substep = force evaluators, then joints fused with the symplectic integration.

``step(state_in, state_out, control, dt)`` launches, in order:
1. the registered `ForceEvaluator` s by role: *drivers* (``add_driver``: what moves the scene before
   forces are taken, e.g. the workpiece driver), then *force terms* (``add_force_evaluator``:
   gravity, air drag, contacts..., each adding into ``state_in.f`` / ``state_in.t`` with
   ``wp.atomic_add``); each ``ev.eval(model, state_in, control, dt)``;
2. the rod kernels (kernels_rod: ``step_filaments`` fused, ``walk_filaments``, or
   ``joint_wrenches`` + ``integrate_filaments``): both joints of every element + the folded terms
   (below) + the forces accumulated above + the control's tip loads (if it has them), integrated
   into ``state_out``; it zeroes ``state_in.f/t`` after reading them (so forces are clear at the
   start of every substep without a clearing launch), and leaves them alone when no registered
   evaluator adds into them (``terms.accumulate``; drivers and sensors say ``adds_forces = False``);
3. *sensors* (``add_sensor``: read what the terms summed into their arrays, e.g. the sensor tick),
   ``ev.eval`` likewise;
4. ``ev.post_step(model, state_out)`` for evaluators that have one (contact history).
This is the contract's order (clear, joints, evaluators, integrate) with the joint forces moved
into the integration kernel: the sum of forces is the same, and it costs one launch per substep.

Folded terms (``fold_terms``, what brush_sim.dem.run.Simulation does by default): evaluators with
``fold_into(terms, model)`` hand their per-element work to the rod kernels (kernels_terms:
gravity, air drag, the workpiece contact, the pair list's rebuild rule), which evaluate it from the
element state they load anyway; ``fold_into`` returns True when the evaluator's ``eval`` has
nothing left to launch (the solver then skips it and only records its name). Evaluators with
``begin(model, state)`` get it once before every run of substeps (``simulate``, or each direct
``step``): the folded sequence prepares there what a step would otherwise prepare at its start
(the workpiece pose, a rebuild check after host changes).

``simulate(state, control, steps)`` runs many substeps swapping an internal double buffer and
leaves the result in ``state``. It captures ``graph_steps`` substeps once in a graph
(``wp.ScopedCapture``: a CUDA graph on CUDA, Warp's CPU graph on CPU) per (state, control) pair
and replays it; everything that changes between replays (hub speed, damping, tip loads,
evaluator inputs) must live in device arrays.
"""

from __future__ import annotations

import warnings
from collections import Counter
from contextlib import contextmanager
from typing import Protocol, runtime_checkable

import warp as wp

from brush_sim.dem import kernels_rod, kernels_terms
from brush_sim.dem.effects import AirDrag, Gravity
from brush_sim.dem.timestep import check_time_step, resolve_time_step

__all__ = ["Solver", "ForceEvaluator", "mechanical_energy", "PLANS", "count_launches"]

#: Launch plans of the rod kernels and the kernels each launches per substep (kernels_rod doc).
PLANS = {"fused": ("step_filaments",), "split": ("joint_wrenches", "integrate_filaments"),
         "walk": ("walk_filaments",)}


@runtime_checkable
class ForceEvaluator(Protocol):
    """What the solver calls every substep (driver, force term or sensor).

    ``eval`` only launches kernels (graph capturable, no host reads). Optional members: ``name``
    (the record's key for the evaluator itself, default the class name), ``launched`` (a dict of
    kernel name -> launches: on registration the solver replaces it by its own shared counter
    ``Solver.kernels_launched``, which graph replays advance too), ``post_step(model, state_out)``,
    ``after_graph(model, state)`` (host work deferred to between graph replays),
    ``fold_into(terms, model)`` and ``begin(model, state)`` (folded terms, module doc).
    """

    def eval(self, model, state, control, dt: float) -> None: ...


class Solver:
    """Explicit filament solver for a `Model` (see module doc).

    ``dt`` [s] (refused above dt_crit) or ``safety_factor`` x dt_crit; ``contact_unloading_stiffness``
    K_U [N/m] enters dt_crit when contacts are on. ``gravity``: None (off), True (standard, -z) or a
    `Gravity`; ``air_drag``: None (off), True (defaults) or an `AirDrag`. ``plan``: launch plan of
    the rod kernels, "fused", "split" or "walk" (kernels_rod doc); None = fused on CUDA, walk on
    CPU. ``use_graphs``: `simulate` replays captured graphs of ``graph_steps``
    substeps (CUDA graphs; Warp's CPU graphs on CPU, which cut the Python cost per step ~3x).
    """

    def __init__(self, model, *, dt: float | None = None, safety_factor: float = 0.2,
                 contact_unloading_stiffness: float | None = None, gravity=None, air_drag=None,
                 graph_steps: int = 32, plan: str | None = None, use_graphs: bool = True) -> None:
        self.model = model
        self.dt, self.limit = resolve_time_step(model, time_step=dt, safety_factor=safety_factor,
                                                contact_unloading_stiffness=contact_unloading_stiffness)
        self.drivers: list = []  #: evaluators run first (scene motion)
        self.force_evaluators: list = []  #: force terms
        self.sensors: list = []  #: evaluators run after the force terms (read-out)
        self.kernels_launched: Counter = Counter()  #: launches (host calls + graph replays) by name
        if graph_steps < 2 or graph_steps % 2:
            raise ValueError(f"graph_steps {graph_steps} must be an even number >= 2")
        self.graph_steps = int(graph_steps)
        self.use_graphs = bool(use_graphs)
        #: threads per block of the rod kernels on CUDA (settable before stepping): the folded
        #: step_filaments_plane holds 93 registers on sm_90 (77 without the terms), 16 resident warps
        #: per SM in blocks of 256, 20 in blocks of 128 (docs/gpu.md)
        self.block_dim = 256
        self._graphs: dict = {}
        self._scratch = None
        self._cmd_cache: dict = {}
        self._no_tip_load = wp.zeros(1, dtype=wp.vec3, device=model.device)
        self.terms = kernels_terms.ElementTerms()  #: the folded per-element terms (all off until fold_terms)
        self.terms.on = 0
        self.terms.accumulate = 0  #: set by _accumulators: any evaluator adding into state f/t
        self.folded: list[str] = []  #: names of the evaluators folded into the rod kernels
        self._skip: set[int] = set()  #: ids of folded evaluators whose eval launches nothing
        if plan is None:
            plan = "fused" if wp.get_device(model.device).is_cuda else "walk"
        if plan not in PLANS:
            raise ValueError(f"plan {plan!r} is not one of {', '.join(PLANS)}")
        self.plan = plan
        self._plan_names = PLANS[plan]
        self._rod = _rod(model)
        if plan == "split":
            j = kernels_rod.JointArrays()
            j.force = wp.zeros(model.element_count, dtype=wp.vec3, device=model.device)
            j.moment = wp.zeros(model.element_count, dtype=wp.vec3, device=model.device)
            j.parent_moment = wp.zeros(model.element_count, dtype=wp.vec3, device=model.device)
            self._joints = j
        if gravity:
            self.add_force_evaluator(gravity if isinstance(gravity, Gravity) else Gravity())
        if air_drag:
            self.add_force_evaluator(air_drag if isinstance(air_drag, AirDrag) else AirDrag())

    @property
    def dt_crit(self) -> float:
        return self.limit.dt_crit

    @property
    def effects(self) -> list[str]:
        """Names of the registered force terms, in launch order."""
        return [getattr(ev, "name", type(ev).__name__) for ev in self.force_evaluators]

    @property
    def evaluators(self) -> list:
        """Every registered evaluator in launch order: drivers, force terms, sensors."""
        return [*self.drivers, *self.force_evaluators, *self.sensors]

    def _register(self, evaluator, role: list) -> None:
        if not isinstance(evaluator, ForceEvaluator):
            raise TypeError(f"{evaluator!r} has no eval(model, state, control, dt) method")
        if isinstance(getattr(evaluator, "launched", None), dict):
            for k, v in evaluator.launched.items():
                self.kernels_launched[k] += v
            evaluator.launched = self.kernels_launched  # one shared launch record
        role.append(evaluator)
        self._accumulators()

    def _accumulators(self) -> None:
        """Whether the rod kernels must read and clear ``state.f/t``: some driver or force term
        that is not folded away and does not say ``adds_forces = False`` (sensors run after the
        rod kernels and add none). Launch records and graphs are rebuilt (the flag is a kernel
        argument)."""
        self.terms.accumulate = int(any(getattr(ev, "adds_forces", True) and id(ev) not in self._skip
                                        for ev in (*self.drivers, *self.force_evaluators)))
        self._cmd_cache.clear()
        self._graphs.clear()

    def fold_terms(self) -> list[str]:
        """Fold every registered evaluator that can (``fold_into``) into the rod kernels (module
        doc); returns the names folded so far. Call after registering, before stepping."""
        for ev in self.evaluators:
            fold = getattr(ev, "fold_into", None)
            name = getattr(ev, "name", type(ev).__name__)
            if fold is None or name in self.folded:
                continue
            if fold(self.terms, self.model):
                self._skip.add(id(ev))
            self.folded.append(name)
        self.terms.on = int(bool(self.folded))
        self._accumulators()
        return list(self.folded)

    def begin(self, state, control=None) -> None:
        """Evaluators' ``begin(model, state)`` hooks (module doc): once before a run of substeps."""
        for ev in self.evaluators:
            hook = getattr(ev, "begin", None)
            if hook is not None:
                hook(self.model, state)

    def add_force_evaluator(self, evaluator) -> None:
        """Register a force term (`ForceEvaluator`)."""
        self._register(evaluator, self.force_evaluators)

    def add_driver(self, evaluator) -> None:
        """Register an evaluator that runs before the force terms (e.g. the workpiece driver)."""
        self._register(evaluator, self.drivers)

    def add_sensor(self, evaluator) -> None:
        """Register an evaluator that runs after the force terms (e.g. the sensor tick)."""
        self._register(evaluator, self.sensors)

    # ------------------------------------------------------------ one substep
    def step(self, state_in, state_out, control, dt: float | None = None, *, begin: bool = True) -> None:
        """Advance ``state_in`` by ``dt`` [s] (default the solver's) into ``state_out``; ``begin``
        runs the evaluators' ``begin`` hooks first (`simulate` runs them once per call instead)."""
        if dt is None:
            dt = self.dt
        elif dt != self.dt:
            check_time_step(dt, self.limit, where="dt")
        cmds = self._command(state_in, state_out, control, dt)
        m = self.model
        if begin:
            self.begin(state_in, control)
        for ev in (*self.drivers, *self.force_evaluators):
            if id(ev) not in self._skip:
                ev.eval(m, state_in, control, dt)
            self.kernels_launched[getattr(ev, "name", type(ev).__name__)] += 1
        for cmd in cmds:
            cmd.launch()
        self.kernels_launched.update(self._plan_names)
        for ev in self.sensors:
            if id(ev) not in self._skip:
                ev.eval(m, state_in, control, dt)
            self.kernels_launched[getattr(ev, "name", type(ev).__name__)] += 1
        for ev in self.evaluators:
            post = getattr(ev, "post_step", None)
            if post is not None:
                post(m, state_out)

    def _command(self, state_in, state_out, control, dt):
        """Pre-packed launches (``wp.launch(record_cmd=True)``) of the rod kernels for this buffer
        pair: the Python cost of a launch drops from ~120 us to ~20 us, which decides small models
        on CPU."""
        key = (id(state_in), id(state_out), id(control), float(dt), int(self.block_dim))
        hit = self._cmd_cache.get(key)
        if hit is not None:
            return hit[0]
        if len(self._cmd_cache) > 16:
            self._cmd_cache.clear()
        m = self.model
        s_in, s_out, ctl = _body(state_in), _body(state_out), self._control_struct(control)
        terms = self.terms
        rk = self.rod_kernels
        if self.plan == "fused":
            cmds = (wp.launch(rk.step, dim=m.element_count,
                              inputs=[self._rod, s_in, ctl, terms, float(dt)], outputs=[s_out],
                              device=m.device, record_cmd=True, block_dim=self.block_dim),)
        elif self.plan == "walk":
            cmds = (wp.launch(rk.walk, dim=m.filament_count,
                              inputs=[self._rod, s_in, ctl, terms, float(dt)], outputs=[s_out],
                              device=m.device, record_cmd=True, block_dim=self.block_dim),)
        else:
            cmds = (wp.launch(kernels_rod.joint_wrenches, dim=m.element_count,
                              inputs=[self._rod, s_in, ctl], outputs=[self._joints],
                              device=m.device, record_cmd=True, block_dim=self.block_dim),
                    wp.launch(rk.integrate, dim=m.element_count,
                              inputs=[self._rod, s_in, ctl, terms, self._joints, float(dt)], outputs=[s_out],
                              device=m.device, record_cmd=True, block_dim=self.block_dim))
        # the cache entry keeps the objects alive, so their ids cannot be reused meanwhile
        self._cmd_cache[key] = (cmds, (state_in, state_out, control))
        return cmds

    @property
    def rod_kernels(self) -> kernels_rod.RodKernels:
        """The rod kernel variant (kernels_rod.ROD_KERNELS) for the folded terms: none without
        any, the mesh variant only when a folded workpiece contact meets a mesh (its query's
        registers would slow every other step), else the plane one."""
        t = self.terms
        if not t.on:
            return kernels_rod.ROD_KERNELS["none"]
        return kernels_rod.ROD_KERNELS["mesh" if t.workpiece_on and t.geometry.kind != 0 else "plane"]

    def _control_struct(self, control):
        c = kernels_rod.ControlArrays()
        c.hub_speed = control.hub_speed
        c.viscous_damping = control.viscous_damping
        c.tip_loads = int(control.tip_force is not None)
        c.tip_force = control.tip_force if c.tip_loads else self._no_tip_load
        c.tip_torque = control.tip_torque if c.tip_loads else self._no_tip_load
        return c

    # ------------------------------------------------------------ many substeps
    def simulate(self, state, control, steps: int, *, progress: bool = False):
        """Run ``steps`` substeps from ``state``; the result is written back into ``state``."""
        steps = int(steps)
        if steps <= 0:
            return state
        if self._scratch is None:
            self._scratch = state.clone()
        a, b = state, self._scratch
        done = 0
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=steps, unit="step", leave=False)
        graph = None
        self.begin(state, control)
        if self.use_graphs and steps >= self.graph_steps + 2:
            if (id(state), id(control)) not in self._graphs:
                # two plain substeps first: they load (compile) every module the step launches,
                # which must not happen while a CUDA stream is being captured
                for _ in range(2):
                    self.step(a, b, control, begin=False)
                    a, b = b, a
                done = 2
            graph = self._graph(state, control)
        if graph is not None:
            graph, delta = graph
            hooks = [h for h in (getattr(ev, "after_graph", None) for ev in self.evaluators) if h]
            while steps - done >= self.graph_steps:
                wp.capture_launch(graph)
                self.kernels_launched.update(delta)
                for hook in hooks:  # host work an evaluator defers out of the graph (e.g. a rebuild)
                    hook(self.model, state)
                done += self.graph_steps
                if bar is not None:
                    bar.update(self.graph_steps)
        while done < steps:
            self.step(a, b, control, begin=False)
            a, b = b, a
            done += 1
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        if a is not state:
            state.assign(a)
        return state

    def _graph(self, state, control):
        """The captured graph of ``graph_steps`` substeps state -> scratch -> state (cached), or
        None if this device/evaluator set cannot be captured (then steps run one by one)."""
        key = (id(state), id(control))
        if key not in self._graphs:
            before = Counter(self.kernels_launched)
            try:
                with wp.ScopedCapture(device=self.model.device, force_module_load=False) as capture:
                    for _ in range(self.graph_steps // 2):
                        self.step(state, self._scratch, control, begin=False)
                        self.step(self._scratch, state, control, begin=False)
            except Exception as exc:  # a non-capturable evaluator: fall back, say so once
                if wp.get_device(self.model.device).is_cuda:
                    raise
                warnings.warn(f"graph capture on {self.model.device} failed ({exc}); stepping "
                              "without graphs", RuntimeWarning, stacklevel=3)
                self.use_graphs = False
                self._restore_record(before)
                return None
            delta = self.kernels_launched - before
            self._restore_record(before)  # captured, not run
            self._graphs[key] = (capture.graph, delta, state, control)  # keep arrays alive
        graph, delta, _, _ = self._graphs[key]
        return graph, delta


    def _restore_record(self, before: Counter) -> None:
        """Set the shared launch record back in place (evaluators hold the same object)."""
        self.kernels_launched.clear()
        self.kernels_launched.update(before)


def _rod(model):
    r = kernels_rod.RodArrays()
    for name in ("element_filament", "element_flags", "element_inv_mass", "element_inertia",
                 "element_inv_inertia", "element_half_length", "element_rest_x", "element_rest_q",
                 "filament_start", "filament_element_count", "filament_root", "filament_root_q",
                 "joint_stiffness", "joint_damping"):
        setattr(r, name, getattr(model, name))
    return r


def _body(state):
    b = kernels_rod.BodyArrays()
    for name in ("x", "x_residual", "q", "v", "w", "f", "t", "hub_angle"):
        setattr(b, name, getattr(state, name))
    return b


def mechanical_energy(model, state) -> dict[str, float]:
    """Kinetic and joint elastic energy [J] of ``state`` (host computation, for diagnostics).

    Elastic energy uses the joint potentials of kernels_rod exactly:
    ``k_sh |g|^2 / 2 + (k_ax - k_sh)(g.e_a)^2 / 2 + 2 (k_b u_x^2 + k_b u_y^2 + k_t u_z^2)``.
    With the leapfrog integrator the stored velocities lag positions by half a step, so the sum
    oscillates by O(dt) about a conserved value; compare averages over periods.
    """
    import numpy as np

    from brush_sim.dem.quat import quat_conjugate, quat_from_axis_angle, quat_multiply, quat_rotate

    h = model.host
    st = state.numpy()
    x, q, v, w = st["x"], st["q"], st["v"], st["w"]
    z = np.array([0.0, 0.0, 1.0])
    wb = quat_rotate(quat_conjugate(q), w)
    kinetic = 0.5 * np.sum(h["element_mass"] * np.sum(v * v, axis=1)) + 0.5 * np.sum(
        h["element_inertia"] * wb * wb)
    qh = quat_from_axis_angle(z, float(st["hub_angle"][0]))
    n = len(x)
    xa = np.empty_like(x)
    qa = np.empty_like(q)
    ha = np.zeros(n)
    root = h["element_index"] == 0
    fil = h["element_filament"]
    xa[root] = quat_rotate(qh, h["filament_root"][fil[root]])
    qa[root] = quat_multiply(np.broadcast_to(qh, (root.sum(), 4)), h["filament_root_q"][fil[root]])
    xa[~root] = x[np.nonzero(~root)[0] - 1]
    qa[~root] = q[np.nonzero(~root)[0] - 1]
    ha[~root] = h["element_half_length"][np.nonzero(~root)[0] - 1]
    ea = quat_rotate(qa, z)
    eb = quat_rotate(q, z)
    g = (x - h["element_half_length"][:, None] * eb) - (xa + ha[:, None] * ea)
    k = h["joint_stiffness"]
    gax = np.sum(g * ea, axis=1)
    trans = 0.5 * k[:, 1] * np.sum(g * g, axis=1) + 0.5 * (k[:, 0] - k[:, 1]) * gax**2
    qr = quat_multiply(quat_conjugate(qa), q)
    u = qr[:, :3]
    rot = 2.0 * (k[:, 2] * (u[:, 0] ** 2 + u[:, 1] ** 2) + k[:, 3] * u[:, 2] ** 2)
    free = h["element_kinematic"] == 0
    # joints whose child is kinematic do no work
    elastic = float(np.sum((trans + rot)[free]))
    kinetic_free = 0.5 * np.sum((h["element_mass"] * np.sum(v * v, axis=1))[free]) + 0.5 * np.sum(
        (h["element_inertia"] * wb * wb)[free])
    return {"kinetic": float(kinetic_free), "elastic": elastic, "total": float(kinetic_free) + elastic,
            "kinetic_all": float(kinetic)}


@contextmanager
def count_launches():
    """Count what Python issues to the device meanwhile (a measuring aid for tests and benchmarks;
    it patches ``wp.launch``, ``wp.Launch.launch``, ``wp.capture_if`` and ``wp.array.zero_/fill_``
    for the duration, so use it around single steps or a graph capture, not in a running service).

    Yields a Counter: kernel name -> launches, ``"memset"`` (array fills), ``"capture_if"``
    (conditional branches; the kernels of a branch body are not counted: they run only when it is
    taken, e.g. a pair-list rebuild). Launches of Warp's own native routines (hash grid, scan)
    are not seen.
    """
    import warp as wp

    counts: Counter = Counter()
    quiet = [0]  # > 0 inside a branch body
    launch, cmd_launch, capture_if = wp.launch, wp.Launch.launch, wp.capture_if
    zero, fill = wp.array.zero_, wp.array.fill_

    def _launch(kernel, *args, **kwargs):
        if not kwargs.get("record_cmd") and not quiet[0]:
            counts[getattr(kernel, "key", str(kernel))] += 1
        return launch(kernel, *args, **kwargs)

    def _cmd_launch(self, *args, **kwargs):
        if not quiet[0]:
            counts[getattr(self.kernel, "key", str(self.kernel))] += 1
        return cmd_launch(self, *args, **kwargs)

    def _capture_if(condition, *args, **kwargs):
        if not quiet[0]:
            counts["capture_if"] += 1
        quiet[0] += 1
        try:
            return capture_if(condition, *args, **kwargs)
        finally:
            quiet[0] -= 1

    def _zero(self):
        if not quiet[0]:
            counts["memset"] += 1
        return zero(self)

    def _fill(self, value):
        if not quiet[0]:
            counts["memset"] += 1
        return fill(self, value)

    wp.launch, wp.Launch.launch, wp.capture_if = _launch, _cmd_launch, _capture_if
    wp.array.zero_, wp.array.fill_ = _zero, _fill
    try:
        yield counts
    finally:
        wp.launch, wp.Launch.launch, wp.capture_if = launch, cmd_launch, capture_if
        wp.array.zero_, wp.array.fill_ = zero, fill
