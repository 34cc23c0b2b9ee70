"""Process-level check: plate force and tip position of one filament pressed on a frictionless
plate against an independent elastica (brush_sim.dem.references.elastica_on_plate, scipy only).

One PA 6.12 filament (l = 25 mm, d = 1.1 mm, n = 16 elements) clamped on a hub that is held
still, its axis at an incidence beta from the plate normal; the plate (analytic plane, friction
off, K_U = K_L) is driven in by the workpiece driver (keyframes) to an infeed e past first touch
and held while the solver's viscous settling aid damps the motion out. The plate force is what
the dynamometer sensor reports (wrench series, dynamometer frame = workpiece axes).

Tolerances: force 1 %, tip position 1 % of the tip displacement. Expected error sources: the
chain's O(1/n^2) discretization (joint rule 2EI/L at the clamp; measured here at beta = 30 deg,
e = 1 / 3 mm: force -3.2 / -2.4 % at n = 4, +0.43 / -0.74 % at n = 8, +0.01 / -0.21 % at n = 16);
the contact overlap F / K_L (< 0.5 um, put into the reference exactly); the settling residue (stop
at 1e-4 relative tip motion per 1/8 period) and float32 state (~1e-6). The load point of the
DEM is the centre of the distal sphere of the tip capsule, arc length L - r, which the reference
uses too (putting it at L instead changes the force by 6 %, so the test sees that). This holds
while the tip element is longer than the filament diameter (here 1.56 mm > 1.1 mm): for shorter
tip elements (n > l / d = 22.7) the contact kernel centres the tip sphere on the element centre,
so it sticks out r - h beyond the filament end (n = 32: force +8.7 % at e = 1 mm).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

LENGTH, DIAMETER, N = 0.025, 1.1e-3, 16
HUB_RADIUS = 0.05  #: clamp 50 mm below the spindle axis [m]
K_L = 1.0e6  #: contact stiffness [N/m] (overlap F / K_L < 0.5 um)
FORCE_TOL = 0.01
TIP_TOL = 0.01


def _rod():
    from brush_sim.dem.references import Cantilever
    from brush_sim.materials import get_material

    return Cantilever(length=LENGTH, diameter=DIAMETER, material=get_material("pa612_sic"))


def _press(incidence: float, infeeds):
    """Build the cell, drive the plate to each infeed in turn, settle; returns, per infeed, the
    dynamometer force (3,) [N] (workpiece axes) and the tip point in the clamp frame (2,) [m]."""
    import warp as wp

    from brush_sim.dem import FilamentBuilder, Solver
    from brush_sim.dem.contacts import ContactSettings, WorkpieceContacts
    from brush_sim.dem.sensors import Sensors, SensorSpec
    from brush_sim.dem.workpieces import Workpiece, WorkpieceDriver

    wp.config.quiet = True
    rod = _rod()
    r = 0.5 * DIAMETER
    # world = brush_tool frame; plate below the hub, normal +y; filament down, tilted towards +x
    d = np.array([math.sin(incidence), -math.cos(incidence), 0.0])
    ey = np.array([math.cos(incidence), math.sin(incidence), 0.0])  # clamp-frame y (bending side)
    root = np.array([0.0, -HUB_RADIUS, 0.0])
    b = FilamentBuilder(damping_ratio=0.0)
    b.add_filament(root=tuple(root), direction=tuple(d), length=LENGTH, diameter=DIAMETER,
                   element_count=N, material=rod.material)
    model = b.finalize("cpu")
    contact = ContactSettings(k_workpiece=K_L, k_filament=K_L, restitution=1.0, friction=False,
                              inter_filament=False)
    solver = Solver(model, safety_factor=0.4, contact_unloading_stiffness=contact.k_unload_max)
    dt = solver.dt
    f1 = rod.first_frequency()
    chunk = max(2, int(1.0 / (8.0 * f1 * dt)) // 2 * 2)  # 1/8 of the free first period
    # one wrench sample per chunk (the last one is read)
    spec = SensorSpec(wrench_sample_rate=1.0 / (chunk * dt), force_map=False, contact_frequency=False)
    sensors = Sensors(spec, dt=dt, filament_count=1, series_capacity=64, device="cpu")

    def plate_y(e):  # plate surface height for infeed e past first touch of the straight filament
        return root[1] - ((LENGTH - r) * math.cos(incidence) + r - e)

    wpc = Workpiece(kind="plate", size=(0.1, 0.02), thickness=0.005, position=(0.0, plate_y(-2e-4), 0.0))
    sensors.pose = wpc.pose
    driver = WorkpieceDriver(wpc, sensors.arrays.time)
    for ev in (driver, WorkpieceContacts(model, contact, wpc, sensors), sensors):
        solver.add_force_evaluator(ev)
    state, control = model.state(), model.control(hub_speed=0.0)
    control.set_viscous_damping(2.0 * 2.0 * math.pi * f1)  # critical for the free first mode

    def tip_clamp():
        p = state.tip_points(model)[0] - root
        return np.array([p @ d, p @ ey])

    out = []
    t, e_prev = 0.0, -2e-4
    ramp = 4.0 / f1  # 4 free periods per 3 mm: far below any wave speed
    for e in infeeds:
        t_end = t + ramp * (e - e_prev) / 3e-3
        driver.set_keyframes([t, t_end], [(0.0, plate_y(e_prev), 0.0), (0.0, plate_y(e), 0.0)])
        while sensors.time < t_end:
            solver.simulate(state, control, chunk)
            sensors.read_series()
        last, calm, steps = tip_clamp(), 0, 0
        while calm < 2:
            solver.simulate(state, control, chunk)
            steps += chunk
            _, force, _ = sensors.read_series()
            now = tip_clamp()
            calm = calm + 1 if np.linalg.norm(now - last) < 1e-4 * np.linalg.norm(now - (LENGTH, 0.0)) else 0
            last = now
            assert steps * dt < 60.0 / f1, "did not settle in 60 free periods"
        out.append((force[-1].copy(), now))
        t, e_prev = sensors.time, e
    return out


def test_plate_reference_small_infeed_is_the_linear_cantilever():
    """The reference itself: at a tiny infeed, F = e / (n_y^2 (s^3/3EI + s/kGA) + n_x^2 s/EA + 1/K_L)."""
    from brush_sim.dem.references import elastica_on_plate

    rod = _rod()
    s = LENGTH - 0.5 * DIAMETER
    for beta in (math.radians(20.0), math.radians(45.0)):
        e = 1e-7
        ref = elastica_on_plate(rod, incidence=beta, infeed=e, contact_stiffness=K_L)
        ny2, nx2 = math.sin(beta) ** 2, math.cos(beta) ** 2
        c = ny2 * (s**3 / (3.0 * rod.EI) + s / rod.kGA) + nx2 * s / rod.EA + 1.0 / K_L
        assert ref.force == pytest.approx(e / c, rel=1e-4)
        assert ref.overlap == pytest.approx(ref.force / K_L, rel=1e-12)


@pytest.mark.parametrize("incidence_deg", [30.0, 50.0])
def test_plate_force_and_tip_match_the_elastica(incidence_deg):
    from brush_sim.dem.references import elastica_on_plate

    beta = math.radians(incidence_deg)
    infeeds = (1e-3, 3e-3)
    results = _press(beta, infeeds)
    for e, (force, tip) in zip(infeeds, results):
        ref = elastica_on_plate(_rod(), incidence=beta, infeed=e, contact_stiffness=K_L)
        # the plate gets -F along its normal (+y of the workpiece frame); frictionless: no shear
        assert -force[1] == pytest.approx(ref.force, rel=FORCE_TOL), (e, force, ref.force)
        assert np.hypot(force[0], force[2]) < 1e-3 * ref.force
        u_sim, u_ref = tip - (LENGTH, 0.0), ref.tip - (LENGTH, 0.0)
        assert np.linalg.norm(u_sim - u_ref) < TIP_TOL * np.linalg.norm(u_ref), (e, tip, ref.tip)
