"""Stable time step (docs/physics.md section 4): computed per model, refused above the limit, warned
about above half of it; and the limit holds in practice."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from brush_sim.dem import FilamentBuilder, Solver, StabilityWarning, critical_time_step
from brush_sim.dem.solver import mechanical_energy
from brush_sim.dem.timestep import damping_factor
from brush_sim.errors import UnstableTimeStepError
from brush_sim.materials import get_material


def _model(zeta=0.0, *, brass=False):
    b = FilamentBuilder(damping_ratio=zeta)
    b.add_filament(root=(0, 0, 0), direction=(1, 0, 0), length=0.025, diameter=1.1e-3,
                   element_count=20, material="pa612_sic")
    if brass:
        b.add_filaments(roots=[(0, 0.01, 0), (0, 0.02, 0)], directions=[(0, 0, 1), (0, 0, 1)],
                        length=8.9e-3, diameter=0.89e-3, element_count=10, material="brass_c2600",
                        fixed_root_elements=2)
    return b.finalize("cpu")


def test_dt_crit_is_the_minimum_over_modes_and_filament_kinds():
    # independent evaluation of docs/physics.md section 4 for both filament kinds
    def modes(mat, l, d, n, clamp_bending=2.0):
        r = d / 2
        A, I, J = math.pi * r**2, math.pi * r**4 / 4, math.pi * r**4 / 2
        L = l / n
        m = mat.rho * A * L
        G = mat.E / (2 * (1 + mat.nu))
        return {"axial": math.sqrt(m / (mat.E * A / L)), "shear": math.sqrt(m / (0.9 * G * A / L)),
                "bending": math.sqrt(m * (3 * r**2 + L**2) / 12 / (clamp_bending * mat.E * I / L)),
                "torsion": math.sqrt(m * r**2 / 2 / (G * J / L))}

    pa = modes(get_material("pa612_sic"), 0.025, 1.1e-3, 20)
    br = modes(get_material("brass_c2600"), 8.9e-3, 0.89e-3, 10)
    lim = critical_time_step(_model(brass=True))
    best = min((v, k, kind) for kind, d in enumerate((pa, br)) for k, v in d.items())
    assert lim.dt_crit == pytest.approx(best[0], rel=1e-12)
    assert (lim.mode, lim.filament_kind) == (best[1], best[2])
    # a stiff contact binds instead, and is named
    lim_c = critical_time_step(_model(), contact_unloading_stiffness=1e9)
    assert lim_c.mode == "contact (K_U)"
    assert lim_c.dt_crit == pytest.approx(math.sqrt(get_material("pa612_sic").rho * math.pi
                                                    * 0.55e-3**2 * 0.025 / 20 / 1e9), rel=1e-12)


def test_unstable_step_is_refused_naming_mode_and_limit():
    model = _model()
    lim = critical_time_step(model)
    with pytest.raises(UnstableTimeStepError, match=r"axial mode") as err:
        Solver(model, dt=1.01 * lim.dt_crit)
    assert f"{lim.dt_crit:.4g}" in str(err.value)
    solver = Solver(model)
    state, ctl = model.state(), model.control()
    with pytest.raises(UnstableTimeStepError):
        solver.step(state, model.state(), ctl, dt=2.0 * lim.dt_crit)


def test_large_safety_factor_warns_and_default_does_not():
    model = _model()
    with pytest.warns(StabilityWarning, match="0.60 x dt_crit"):
        Solver(model, safety_factor=0.6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Solver(model, safety_factor=0.5)
        Solver(model)


def test_damping_lowers_the_limit_and_the_limit_holds():
    # undamped: stable right up to dt_crit; zeta = 0.3: refused above dt_crit * damping_factor
    assert damping_factor(0.0) == 1.0
    for zeta, s in ((0.0, 0.97), (0.3, 0.97 * damping_factor(0.3)), (1.0, 0.97 * damping_factor(1.0))):
        model = _model(zeta)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", StabilityWarning)
            solver = Solver(model, safety_factor=s)
        state, ctl = model.state(), model.control()
        rng = np.random.default_rng(1)
        sl = (np.arange(20) + 0.5) * 0.025 / 20
        state.bend_filament(model, 0, np.arctan(0.03 * sl * (0.05 - sl) / 0.025**2), axis=(0, 0, 1))
        state.set_numpy(v=rng.normal(0, 1e-2, (20, 3)), w=rng.normal(0, 10.0, (20, 3)))
        e0 = mechanical_energy(model, state)["total"]
        solver.simulate(state, ctl, 1500)
        e1 = mechanical_energy(model, state)["total"]
        # a bent shape plus random velocities excite all modes; an unstable step grows the highest
        # by orders of magnitude within these steps, a stable one keeps (zeta = 0) or dissipates
        # the energy (bisection put the limits at 0.985, 0.587 and 0.256 dt_crit)
        assert np.isfinite(e1) and e1 < 1.05 * e0
    with pytest.raises(UnstableTimeStepError, match="zeta = 0.3"):
        Solver(_model(0.3), safety_factor=1.02 * damping_factor(0.3))
