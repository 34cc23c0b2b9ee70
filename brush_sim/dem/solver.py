"""`Solver`: one substep = force evaluators, then joints fused with the symplectic integration.

``step(state_in, state_out, control, dt)`` launches, in order:
1. every registered force evaluator ``ev.eval(model, state_in, control, dt)`` (gravity, air drag,
   contacts...), each adding into ``state_in.f`` / ``state_in.t`` with ``wp.atomic_add``;
2. ``step_filaments`` (kernels_rod): both joints of every element + the forces accumulated above
   + the control's tip loads (if it has them), integrated into ``state_out``; it zeroes ``state_in.f/t`` after reading them (so forces are
   clear at the start of every substep without a clearing launch);
3. ``ev.post_step(model, state_out)`` for evaluators that have one (contact history).
This is the contract's order (clear, joints, evaluators, integrate) with the joint forces moved
into the integration kernel: the sum of forces is the same, and it costs one launch per substep.

``simulate(state, control, steps)`` runs many substeps swapping an internal double buffer and
leaves the result in ``state``. On CUDA it captures ``graph_steps`` substeps once in a CUDA graph
(``wp.ScopedCapture``) per (state, control) pair and replays it; everything that changes between
replays (hub speed, damping, tip loads, evaluator inputs) must live in device arrays.
"""

from __future__ import annotations

from collections import Counter

import warp as wp

from brush_sim.dem import kernels_rod
from brush_sim.dem.effects import AirDrag, Gravity
from brush_sim.dem.timestep import check_time_step, resolve_time_step

__all__ = ["Solver"]


class Solver:
    """Explicit filament solver for a `Model` (see module doc).

    ``dt`` [s] (refused above dt_crit) or ``safety_factor`` x dt_crit; ``contact_unloading_stiffness``
    K_U [N/m] enters dt_crit when contacts are on. ``gravity``: None (off), True (standard, -z) or a
    `Gravity`; ``air_drag``: None (off), True (defaults) or an `AirDrag`.
    """

    def __init__(self, model, *, dt: float | None = None, safety_factor: float = 0.2,
                 contact_unloading_stiffness: float | None = None, gravity=None, air_drag=None,
                 graph_steps: int = 32) -> None:
        self.model = model
        self.dt, self.limit = resolve_time_step(model, time_step=dt, safety_factor=safety_factor,
                                                contact_unloading_stiffness=contact_unloading_stiffness)
        self.force_evaluators: list = []
        self.kernels_launched: Counter = Counter()  #: launches (host calls + graph replays) by name
        if graph_steps < 2 or graph_steps % 2:
            raise ValueError(f"graph_steps {graph_steps} must be an even number >= 2")
        self.graph_steps = int(graph_steps)
        self._graphs: dict = {}
        self._scratch = None
        self._cmd_cache: dict = {}
        self._no_tip_load = wp.zeros(1, dtype=wp.vec3, device=model.device)
        if gravity:
            self.add_force_evaluator(gravity if isinstance(gravity, Gravity) else Gravity())
        if air_drag:
            self.add_force_evaluator(air_drag if isinstance(air_drag, AirDrag) else AirDrag())

    @property
    def dt_crit(self) -> float:
        return self.limit.dt_crit

    @property
    def effects(self) -> list[str]:
        """Names of the registered force evaluators, in launch order."""
        return [getattr(ev, "name", type(ev).__name__) for ev in self.force_evaluators]

    def add_force_evaluator(self, evaluator) -> None:
        """Register ``evaluator`` (``eval(model, state, control, dt)``, optional ``post_step``)."""
        if not callable(getattr(evaluator, "eval", None)):
            raise TypeError(f"{evaluator!r} has no eval(model, state, control, dt) method")
        self.force_evaluators.append(evaluator)
        self._graphs.clear()

    # ------------------------------------------------------------ one substep
    def step(self, state_in, state_out, control, dt: float | None = None) -> None:
        """Advance ``state_in`` by ``dt`` [s] (default the solver's) into ``state_out``."""
        if dt is None:
            dt = self.dt
        elif dt != self.dt:
            check_time_step(dt, self.limit, where="dt")
        cmd = self._command(state_in, state_out, control, dt)
        m = self.model
        for ev in self.force_evaluators:
            ev.eval(m, state_in, control, dt)
            self.kernels_launched[getattr(ev, "name", type(ev).__name__)] += 1
        cmd.launch()
        self.kernels_launched["step_filaments"] += 1
        for ev in self.force_evaluators:
            post = getattr(ev, "post_step", None)
            if post is not None:
                post(m, state_out)

    def _command(self, state_in, state_out, control, dt):
        """The pre-packed ``step_filaments`` launch (``wp.launch(record_cmd=True)``) for this
        buffer pair: the Python cost of a launch drops from ~120 us to ~20 us, which decides small
        models on CPU."""
        key = (id(state_in), id(state_out), id(control), float(dt))
        hit = self._cmd_cache.get(key)
        if hit is not None:
            return hit[0]
        if len(self._cmd_cache) > 16:
            self._cmd_cache.clear()
        m = self.model
        tips = control.tip_force is not None
        tip_force = control.tip_force if tips else self._no_tip_load
        tip_torque = control.tip_torque if tips else self._no_tip_load
        cmd = wp.launch(
            kernels_rod.step_filaments, dim=m.element_count,
            inputs=[m.element_filament, m.element_index, m.element_mass, m.element_inertia,
                    m.element_half_length, m.element_kinematic, m.element_rest_x, m.element_rest_q,
                    m.filament_element_count, m.filament_root, m.filament_root_q, m.joint_stiffness,
                    m.joint_damping, state_in.x, state_in.q, state_in.v, state_in.w, state_in.f,
                    state_in.t, state_in.hub_angle, control.hub_speed, control.viscous_damping,
                    int(tips), tip_force, tip_torque, float(dt)],
            outputs=[state_out.x, state_out.q, state_out.v, state_out.w, state_out.hub_angle],
            device=m.device, record_cmd=True)
        # the cache entry keeps the objects alive, so their ids cannot be reused meanwhile
        self._cmd_cache[key] = (cmd, (state_in, state_out, control))
        return cmd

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
        if wp.get_device(self.model.device).is_cuda and steps >= self.graph_steps:
            graph, delta = self._graph(state, control)
            while steps - done >= self.graph_steps:
                wp.capture_launch(graph)
                self.kernels_launched.update(delta)
                done += self.graph_steps
                if bar is not None:
                    bar.update(self.graph_steps)
        if not self.force_evaluators and steps - done >= 2:
            # no evaluators: just the two pre-packed launches, alternating
            pair = (self._command(a, b, control, self.dt), self._command(b, a, control, self.dt))
            chunk = max(2, min(steps - done, 256) // 2 * 2)
            while steps - done >= 2:
                n = min(chunk, (steps - done) // 2 * 2)
                for k in range(n):
                    pair[k & 1].launch()
                done += n
                self.kernels_launched["step_filaments"] += n
                if bar is not None:
                    bar.update(n)
        while done < steps:
            self.step(a, b, control)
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
        """The captured graph of ``graph_steps`` substeps state -> scratch -> state (cached)."""
        key = (id(state), id(control))
        if key not in self._graphs:
            before = Counter(self.kernels_launched)
            with wp.ScopedCapture(device=self.model.device) as capture:
                for _ in range(self.graph_steps // 2):
                    self.step(state, self._scratch, control)
                    self.step(self._scratch, state, control)
            delta = self.kernels_launched - before
            self.kernels_launched = before  # captured, not run
            self._graphs[key] = (capture.graph, delta, state, control)  # keep arrays alive
        graph, delta, _, _ = self._graphs[key]
        return graph, delta
