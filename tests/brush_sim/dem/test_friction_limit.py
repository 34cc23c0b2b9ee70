"""The sliding friction limit F_t/F_n = mu (2 %) in steady sliding, for restitution 0.05-0.99 and
both contact laws (docs/contacts.md), on a contact whose normal force vibrates as a DEM contact's
does.

An element slides at a constant tangential speed over the plate while its overlap is driven
through a vibration on the contact's own unloading line (hysteretic: ``K_U = K_L / e^2``;
spring-dashpot: ``k_n``) at that line's natural frequency, with the normal force swinging by half
its peak. Coulomb's law says the contact slides throughout, so the tangential force equals mu times
the normal force at every step, and the ratio of their means is mu, whatever e is. Before the
tangential spring followed the unloading stiffness (kernels_contact.tangential_stiffness), the
hysteretic law gave 0.078 at e = 0.05: a spring of r_t K_L cannot follow pulses that come at the
stiff K_U line's frequency.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.brush_sim.dem._contact_harness import Bodies, sensors, settings

R, H, M = 0.55e-3, 1.25e-3, 3.0e-6
K_L, P, MU, R_T = 4.0e5, 10.0, 0.3, 0.5


def _sliding_ratio(law: str, e: float) -> float:
    from brush_sim.dem.contacts import ContactLaw, WorkpieceContacts
    from brush_sim.dem.workpieces import Workpiece
    from brush_sim.mechanics import unloading_stiffness

    k_line = unloading_stiffness(loading_stiffness=K_L, restitution=e) if law == "hysteretic" else K_L
    delta_m = P / K_L  # loaded to P along K_L first
    amp = 0.5 * P / k_line  # then the overlap vibrates so that F swings from P down to P / 2
    om = math.sqrt(k_line / M)
    dt = 0.02 / om
    # fast enough that a spring of r_t k_line follows the swing 3x over (Coulomb: sliding throughout)
    v_t = 3.0 * MU * 0.5 * P / (R_T * math.pi * math.sqrt(k_line * M))
    b = Bodies(x=[(0.0, R, 0.0)], directions=[(1, 0, 0)], radius=R, half_length=H, mass=M)
    wpc = Workpiece(kind="plate", size=(0.05, 0.05), thickness=0.01)
    sens = sensors()
    sens.pose = wpc.pose
    ev = WorkpieceContacts(b.model, settings(law=ContactLaw(law), restitution=e, mu_workpiece=MU, k_workpiece=K_L,
                                             tangential_ratio=R_T), wpc, sens)
    load_steps = 400
    fs = []
    t = 0.0
    periods = 6
    n_vib = int(periods * 2 * math.pi / om / dt)
    for k in range(load_steps + n_vib):
        if k < load_steps:  # slow loading ramp along K_L
            d, rate = delta_m * (k + 1) / load_steps, delta_m / (load_steps * dt)
        else:
            t += dt
            d = delta_m - amp * 0.5 * (1.0 - math.cos(om * t))
            rate = -amp * 0.5 * om * math.sin(om * t)
        b.set(x=[(0.0, R - d, 0.0)], v=[(v_t, -rate, 0.0)])
        f = b.forces([ev], dt)
        if k >= load_steps + n_vib // periods:  # the first period settles the tangential spring
            fs.append(f[0])
    fs = np.array(fs)
    assert fs[:, 1].min() > 0.05 * P  # in contact throughout, the normal force swinging
    assert fs[:, 1].max() - fs[:, 1].min() > 0.3 * P
    return float(-fs[:, 0].mean() / fs[:, 1].mean())


@pytest.mark.parametrize("law", ["hysteretic", "spring_dashpot"])
@pytest.mark.parametrize("e", [0.05, 0.1, 0.3, 0.6, 0.99])
def test_sliding_friction_limit_holds_for_every_restitution(law, e):
    assert _sliding_ratio(law, e) == pytest.approx(MU, rel=0.02)
