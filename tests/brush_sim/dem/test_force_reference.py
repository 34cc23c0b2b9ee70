"""Process-level check: plate force and tip position of one filament pressed on a frictionless
plate against an independent elastica (brush_sim.dem.references.elastica_on_plate, scipy only).

One PA 6.12 filament (l = 25 mm, d = 1.1 mm, n = 16 elements) clamped on a hub (r_h = 50 mm) held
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
so it sticks out r - h beyond the filament end (n = 32: force +8.7 % at e = 1 mm; the same
reference with the sphere centre at L - h agrees with that run to 0.3 %). The third test turns
the hub instead (clamp moving with it) into a fixed plate.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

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


def _cell(*, direction, plate_y: float, hub_angle: float = 0.0):
    """One filament clamped at (0, -HUB_RADIUS, 0) in the hub frame along ``direction`` (hub at
    ``hub_angle`` [rad]), a plate (normal +y) with its surface at ``plate_y`` [m], driver,
    frictionless contacts and the sensors; settling damping on (critical for the free first mode)."""
    import warp as wp

    from brush_sim.dem import FilamentBuilder, Solver
    from brush_sim.dem.contacts import ContactSettings, WorkpieceContacts
    from brush_sim.dem.sensors import Sensors, SensorSpec
    from brush_sim.dem.workpieces import Workpiece, WorkpieceDriver

    wp.config.quiet = True
    rod = _rod()
    b = FilamentBuilder(damping_ratio=0.0)
    b.add_filament(root=(0.0, -HUB_RADIUS, 0.0), direction=tuple(direction), length=LENGTH,
                   diameter=DIAMETER, element_count=N, material=rod.material)
    model = b.finalize("cpu")
    contact = ContactSettings(k_workpiece=K_L, k_filament=K_L, restitution=1.0, friction=False,
                              inter_filament=False)
    solver = Solver(model, safety_factor=0.4, contact_unloading_stiffness=contact.k_unload_max)
    f1 = rod.first_frequency()
    chunk = max(2, int(1.0 / (8.0 * f1 * solver.dt)) // 2 * 2)  # 1/8 of the free first period
    # one wrench sample per chunk (the last one is read)
    spec = SensorSpec(wrench_sample_rate=1.0 / (chunk * solver.dt), force_map=False, contact_frequency=False)
    sensors = Sensors(spec, dt=solver.dt, filament_count=1, series_capacity=64, device="cpu")
    wpc = Workpiece(kind="plate", size=(0.1, 0.02), thickness=0.005, position=(0.0, plate_y, 0.0))
    sensors.pose = wpc.pose
    driver = WorkpieceDriver(wpc, sensors.arrays.time)
    for ev in (driver, WorkpieceContacts(model, contact, wpc, sensors), sensors):
        solver.add_force_evaluator(ev)
    state, control = model.state(hub_angle=hub_angle), model.control(hub_speed=0.0)
    control.set_viscous_damping(2.0 * 2.0 * math.pi * f1)
    return SimpleNamespace(model=model, solver=solver, sensors=sensors, driver=driver, state=state,
                           control=control, chunk=chunk, f1=f1)


def _clamp_frame(cell, incidence):
    """Clamp frame of a filament at ``incidence`` from -y (tilted towards +x): root [m], axis, bending side."""
    a = float(cell.state.hub_angle.numpy()[0])
    root = np.array([HUB_RADIUS * math.sin(a), -HUB_RADIUS * math.cos(a), 0.0])
    d = np.array([math.sin(incidence), -math.cos(incidence), 0.0])
    ey = np.array([math.cos(incidence), math.sin(incidence), 0.0])
    return root, d, ey


def _settle(cell, incidence):
    """Run until the tip stops (1e-4 of its displacement per chunk, twice); returns the last
    dynamometer force (3,) [N] and the tip in the clamp frame (2,) [m]."""
    root, d, ey = _clamp_frame(cell, incidence)

    def tip():
        p = cell.state.tip_points(cell.model)[0] - root
        return np.array([p @ d, p @ ey])

    last, calm, steps = tip(), 0, 0
    while calm < 2:
        cell.solver.simulate(cell.state, cell.control, cell.chunk)
        steps += cell.chunk
        _, force, _ = cell.sensors.read_series()
        now = tip()
        calm = calm + 1 if np.linalg.norm(now - last) < 1e-4 * np.linalg.norm(now - (LENGTH, 0.0)) else 0
        last = now
        assert steps * cell.solver.dt < 60.0 / cell.f1, "did not settle in 60 free periods"
    return force[-1].copy(), now


def _plate_y(incidence, e, root_y=-HUB_RADIUS):
    """Plate surface height [m] for infeed ``e`` past first touch of the straight filament."""
    r = 0.5 * DIAMETER
    return root_y - ((LENGTH - r) * math.cos(incidence) + r - e)


def _press(incidence: float, infeeds):
    """Hub held still, filament at ``incidence``; the plate is driven (keyframes, 4 free periods
    per 3 mm) to each infeed in turn and held until settled. Returns [(force (3,), tip (2,))]."""
    d = (math.sin(incidence), -math.cos(incidence), 0.0)
    e_prev = -2e-4
    cell = _cell(direction=d, plate_y=_plate_y(incidence, e_prev))
    out, t = [], 0.0
    for e in infeeds:
        t_end = t + 4.0 / cell.f1 * (e - e_prev) / 3e-3
        cell.driver.set_keyframes([t, t_end], [(0.0, _plate_y(incidence, e_prev), 0.0),
                                               (0.0, _plate_y(incidence, e), 0.0)])
        while cell.sensors.time < t_end:
            cell.solver.simulate(cell.state, cell.control, cell.chunk)
            cell.sensors.read_series()
        out.append(_settle(cell, incidence))
        t, e_prev = cell.sensors.time, e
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


def test_hub_turned_into_a_fixed_plate_matches_the_elastica():
    """A radial filament on a hub turned slowly (10 rad/s, tip 0.75 m/s) from 50 deg to 35 deg
    into a fixed plate, then stopped and settled: the incidence is the hub angle, the clamp
    turned with the hub. Same reference and tolerances as above."""
    from brush_sim.dem.references import elastica_on_plate

    a0, a1, e = math.radians(50.0), math.radians(35.0), 2e-3
    root_y = -HUB_RADIUS * math.cos(a1)
    cell = _cell(direction=(0.0, -1.0, 0.0), plate_y=_plate_y(a1, e, root_y), hub_angle=a0)
    omega = -10.0
    steps = int(round((a1 - a0) / (omega * cell.solver.dt)))
    cell.control.set_hub_speed(omega)
    while steps > 0:
        k = min(cell.chunk, steps)
        cell.solver.simulate(cell.state, cell.control, k)
        cell.sensors.read_series()
        steps -= k
    cell.control.set_hub_speed(0.0)
    a = float(cell.state.hub_angle.numpy()[0])  # where the hub stopped (within one step of a1)
    assert a == pytest.approx(a1, abs=abs(omega) * cell.solver.dt * 2)
    force, tip = _settle(cell, a)
    # infeed at the stop angle: first touch of the straight radial filament vs the plate height
    r = 0.5 * DIAMETER
    e_stop = (HUB_RADIUS + LENGTH - r) * math.cos(a) + r + _plate_y(a1, e, root_y)
    ref = elastica_on_plate(_rod(), incidence=a, infeed=e_stop, contact_stiffness=K_L)
    assert -force[1] == pytest.approx(ref.force, rel=FORCE_TOL), (force, ref.force)
    assert np.hypot(force[0], force[2]) < 1e-3 * ref.force
    u_sim, u_ref = tip - (LENGTH, 0.0), ref.tip - (LENGTH, 0.0)
    assert np.linalg.norm(u_sim - u_ref) < TIP_TOL * np.linalg.norm(u_ref), (tip, ref.tip)
