"""Warp DEM of brush filaments (Model / State / Control / Solver, Warp-Newton style).

Quick use::

    from brush_sim.dem import FilamentBuilder, Solver
    b = FilamentBuilder(damping_ratio=0.05)
    b.add_filament(root=(0.05, 0, 0), direction=(1, 0, 0), length=0.025, diameter=1.1e-3,
                   element_count=20, material="pa612_sic")
    model = b.finalize("cpu")                 # or "cuda"
    solver = Solver(model, safety_factor=0.2)  # dt = 0.2 dt_crit (docs/physics.md section 4)
    state, control = model.state(), model.control(hub_speed=0.0, tip_loads=True)
    control.set_tip_loads(force=(0, 0.01, 0))
    solver.simulate(state, control, steps=1000)

API (stable; the contacts code plugs into it):
- `FilamentBuilder(damping_ratio=zeta)`: ``add_filament(*, root, direction, length, diameter,
  element_count, material, fixed_root_elements=0, damping_ratio=None)`` and the vectorized
  ``add_filaments(*, roots (N,3), directions (N,3), ...)``; roots/directions in the hub frame
  [m]; ``finalize(device) -> Model``.
- `Model` (model.py): immutable; per element ``element_filament``, ``element_index`` (0 = root),
  ``element_mass`` [kg], ``element_inertia`` (vec3 body diagonal perp, perp, axial [kg m^2]),
  ``element_radius`` [m], ``element_half_length`` [m], ``element_kinematic`` (fixed root elements),
  ``element_rest_x``/``element_rest_q`` (hub frame), ``joint_stiffness``/``joint_damping`` (vec4:
  axial, shear, bending, torsion) of the joint at the element's root end; per filament
  ``filament_start``, ``filament_element_count``, ``filament_root``, ``filament_root_q``,
  ``filament_direction``, ``filament_length``; ``element_count``, ``filament_count``, ``device``,
  ``specs`` (per add call), ``host`` (numpy copies); ``model.state(hub_angle=, hub_speed=)``
  (rest pose, rigid rotation), ``model.control(hub_speed=, tip_loads=)``.
  Element body frame: local z along the element axis (root -> tip); element i spans
  ``x -+ half_length * axis``. World frame = brush_tool frame; the hub turns about z.
- `State` (state.py): ``x`` vec3 [m], ``x_residual`` vec3 [m] (rounding excess of x from the
  compensated update: the position is ``x - x_residual``; contacts may read ``x`` alone), ``q``
  quat body->world, ``v`` [m/s], ``w`` world [rad/s], ``f`` [N], ``t`` [N m] accumulators (shape
  (element_count,)), ``hub_angle`` float64 (1,) [rad] (a state variable, not a Control field as
  first sketched: advanced on the device by ``hub_speed * dt``, double-buffered with the rest).
  Evaluators ADD into ``f``/``t`` with ``wp.atomic_add``; the rod kernel zeroes ``state_in.f/t``
  after use. ``state.numpy()``, ``set_numpy(x=, q=, v=, w=)``, ``tip_points(model)``,
  ``tip_rotations(model)``, ``bend_filament(model, f, angles, axis=)``, ``clone()``, ``assign()``.
- `Control` (state.py): ``hub_speed`` float32 (1,) [rad/s], ``viscous_damping`` float32 (1,) [1/s]
  (settling aid, 0 = off), optional ``tip_force``/``tip_torque`` vec3 (filament_count,) [N, N m].
  Setters ``set_hub_speed``, ``set_viscous_damping``, ``set_tip_loads`` write the device arrays,
  so CUDA graphs replayed later see the new values.
- `Solver(model, *, dt=None, safety_factor=0.2, contact_unloading_stiffness=None, gravity=None,
  air_drag=None, graph_steps=32, plan=None, use_graphs=True)` (solver.py):
  ``step(state_in, state_out, control, dt=None)`` = evaluators, then the rod kernel (joints +
  integration; plans "fused" (CUDA default), "walk" (CPU default), "split");
  ``simulate(state, control, steps)`` (2 warm-up substeps, then a captured graph of
  ``graph_steps`` substeps replayed: CUDA graphs, Warp CPU graphs on CPU; result left in
  ``state``); ``add_force_evaluator(ev)`` with ``ev.eval(model, state_in, control, dt)`` (launch
  kernels that atomic_add into state_in.f/t; no host reads: must be graph-capturable) and
  optional ``ev.post_step(model, state_out)``; ``dt``, ``dt_crit``, ``limit`` (`TimeStepLimit`:
  binding mode, damping, ``dt_max``), ``effects``, ``kernels_launched`` (Counter of launches by
  name: a switched-off effect has no entry; a term folded into the rod kernels is recorded under
  its name), ``use_graphs`` and ``block_dim`` (settable); ``fold_terms()`` hands every evaluator
  with ``fold_into(terms, model)`` to the rod kernels (kernels_terms: gravity, air drag, workpiece
  contact, the pair list's rebuild check; what brush_sim.dem.run.Simulation does by default),
  ``begin(state)`` runs the evaluators' once-per-run hooks (``simulate`` does).
  ``solver.count_launches()``: a context manager counting kernel launches from the outside.
  ``solver.mechanical_energy(model, state)``: kinetic + joint elastic energy [J] (host).
- timestep.py: ``critical_time_step(model, contact_unloading_stiffness=None) -> TimeStepLimit``,
  ``resolve_time_step(model, time_step=None, safety_factor=0.2, ...) -> (dt, limit)``; a step
  above the limit (dt_crit, lowered by joint damping: ``dt_crit * damping_factor(zeta)``) raises
  `brush_sim.errors.UnstableTimeStepError` naming the mode and the limit; ``dt > 0.5 dt_crit``
  warns with `StabilityWarning`.
- references.py: engine-independent references (cantilever formulas, scipy elastica).
- docs/mechanics.md: the model, numerics, validation and figures.
- effects.py: `Gravity`, `AirDrag` force evaluators (registered only when on).

Warp is imported lazily: importing this package does not load it.
"""

from __future__ import annotations

import importlib

__all__ = ["FilamentBuilder", "Model", "State", "Control", "Solver", "Gravity", "AirDrag",
           "critical_time_step", "resolve_time_step", "StabilityWarning", "TimeStepLimit"]

_WHERE = {
    "FilamentBuilder": "builder", "Model": "model", "State": "state", "Control": "state",
    "Solver": "solver", "Gravity": "effects", "AirDrag": "effects",
    "critical_time_step": "timestep", "resolve_time_step": "timestep",
    "StabilityWarning": "timestep", "TimeStepLimit": "timestep",
}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"{__name__}.{_WHERE[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
