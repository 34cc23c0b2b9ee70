"""Contact laws against analytic references (docs/physics.md sections 3 and 7), CPU, free elements."""

from __future__ import annotations

import math

import numpy as np
import pytest
import warp as wp

from brush_sim.dem import kernels_contact as kc

from tests.brush_sim.dem._contact_harness import Bodies, sensors, settings

R, H, M = 0.55e-3, 1.25e-3, 3.0e-6


def _plate(**kw):
    from brush_sim.dem.workpieces import Workpiece

    return Workpiece(kind="plate", size=(0.05, 0.05), thickness=0.01, **kw)


def _impact(law="hysteretic", e=0.5, k=4.0e6, v0=0.5):
    from brush_sim.dem.contacts import ContactLaw, WorkpieceContacts

    b = Bodies(x=[(0.0, R + H + 1e-6, 0.0)], directions=[(0, 1, 0)], radius=R, half_length=H, mass=M)
    wpc = _plate()
    sens = sensors()
    sens.pose = wpc.pose
    ev = WorkpieceContacts(b.model, settings(law=ContactLaw(law), restitution=e, k_workpiece=k, friction=False),
                           wpc, sens)
    b.set(v=[(0.0, -v0, 0.0)])
    t_ref = 0.5 * math.pi * math.sqrt(M / k) * (1 + e)
    dt = t_ref / 1000
    t, t_on, t_off = 0.0, None, None
    for _ in range(20000):
        f = b.integrate([ev], dt)
        t += dt
        if f[0, 1] > 0 and t_on is None:
            t_on = t - dt
        if t_on is not None and f[0, 1] <= 0:
            t_off = t - dt
            break
    return b.vh[0, 1] / v0, t_off - t_on, t_ref, dt


def test_normal_impact_hysteretic_restitution_and_contact_time():
    """Walton-Braun: rebound/impact speed = e (1 %), contact time (pi/2) sqrt(m/K_L)(1+e) (2 %)."""
    for e in (0.5, 0.8):
        ratio, t_c, t_ref, dt = _impact(e=e)
        assert ratio == pytest.approx(e, rel=0.01)
        assert t_c == pytest.approx(t_ref, rel=0.02)


def test_spring_dashpot_impact_dissipates_as_the_damping_ratio_says():
    """Linear spring-dashpot: e_eff between exp(-pi zeta/sqrt(1-zeta^2)) (= e) and 1 (separation at F = 0
    comes slightly before delta = 0, so the measured rebound may exceed e by a few per cent)."""
    ratio, _, _, _ = _impact(law="spring_dashpot", e=0.6)
    assert 0.6 * 0.99 <= ratio <= 0.6 * 1.15


def _loaded_element(mu=0.3, k=4.0e6, r_t=0.5, law="hysteretic"):
    """An element lying flat on the plate with a fixed overlap: F_n = K_L delta."""
    from brush_sim.dem.contacts import ContactLaw, WorkpieceContacts

    delta = 2.0e-6
    b = Bodies(x=[(0.0, R - delta, 0.0)], directions=[(1, 0, 0)], radius=R, half_length=H, mass=M)
    wpc = _plate()
    sens = sensors(slipped_length=True)
    sens.pose = wpc.pose
    ev = WorkpieceContacts(b.model, settings(law=ContactLaw(law), mu_workpiece=mu, k_workpiece=k,
                                             tangential_ratio=r_t), wpc, sens)
    return b, ev, k * delta, sens


def test_stick_below_and_slide_above_coulomb_limit():
    mu, k, r_t = 0.3, 4.0e6, 0.5
    k_t = r_t * k
    fixed = np.array([[False, True, True]])  # normal held: constant F_n
    period = 2 * math.pi * math.sqrt(M / k_t)
    dt = period / 400
    for frac, sticks in ((0.45, True), (1.4, False)):  # undamped: the spring peaks at 2 x the load
        b, ev, fn, sens = _loaded_element(mu=mu, k=k, r_t=r_t)
        f_ext = np.array([[frac * mu * fn, 0.0, 0.0]])
        for _ in range(1600):  # 4 periods of the tangential spring
            f = b.integrate([ev], dt, external=f_ext, fixed=fixed)
        assert f[0, 1] == pytest.approx(fn, rel=1e-3)
        x = b.xh[0, 0]
        if sticks:
            # undamped spring: displacement oscillates in [0, 2 F/K_t]; friction holds it
            assert 0.0 <= x <= 2.0 * f_ext[0, 0] / k_t * 1.01
            assert sens.slipped_length() == pytest.approx(0.0, abs=1e-12)
        else:
            # closed form: spring phase x = F/K_t (1 - cos wt) until K_t x = mu F_n, then sliding at
            # the limit with acceleration (F - mu F_n)/m
            F, t = f_ext[0, 0], 1600 * dt
            om = math.sqrt(k_t / M)
            t1 = math.acos(1.0 - mu * fn / F) / om
            x1, v1 = mu * fn / k_t, F / (M * om) * math.sin(om * t1)
            expected = x1 + v1 * (t - t1) + 0.5 * (F - mu * fn) / M * (t - t1) ** 2
            assert f[0, 0] - f_ext[0, 0] == pytest.approx(-mu * fn, rel=1e-3)  # contact part only
            assert x == pytest.approx(expected, rel=0.01)
            assert sens.slipped_length() > 0.5 * expected


def test_slipped_length_keeps_adding_once_it_is_metres():
    """A step's slip (~1e-8 m a tip) into a sum of metres: below float32's resolution there (at 4 m
    the half ulp is 2.4e-7 m), so the sum is kept in float64; a float32 sum stayed at 4.0 m (seed 2's
    900 rpm run). An element slid at 1 m/s for 400 steps of 10 ns after the sum was set to 4 m."""
    b, ev, fn, sens = _loaded_element(mu=0.3)
    dt, v = 1.0e-8, 1.0
    b.set(v=[(v, 0.0, 0.0)])
    for _ in range(300):  # the tangential spring reaches mu F_n / K_t = 1.2 um in 120 steps, then slides at v
        b.forces([ev], dt)
    sens.arrays.slip_acc.assign(np.array([4.0]))
    for _ in range(400):
        b.forces([ev], dt)
    assert sens.slipped_length() - 4.0 == pytest.approx(400 * v * dt, rel=0.02)


def test_friction_off_keeps_no_tangential_history():
    from brush_sim.dem.contacts import WorkpieceContacts

    b = Bodies(x=[(0.0, R - 1e-6, 0.0)], directions=[(1, 0, 0)])
    wpc = _plate()
    sens = sensors()
    sens.pose = wpc.pose
    ev = WorkpieceContacts(b.model, settings(friction=False), wpc, sens)
    assert ev.xi.shape == (1,)  # a 1-element dummy, not one per element
    b.set(v=[(0.1, 0.0, 0.0)])
    f = b.forces([ev], 1e-8)
    assert f[0, 0] == 0.0 and f[0, 1] > 0.0


@wp.kernel
def _cycle(d: wp.array(dtype=float), out: wp.array(dtype=float)):
    d0 = float(0.0)
    for k in range(d.shape[0]):
        fn, d0 = kc.normal_force(kc.LAW_HYSTERETIC, d[k], 0.0, d0, 1000.0, 4000.0, 0.0)
        out[k] = fn


def test_hysteretic_normal_force_unloads_along_k_u():
    """Kernel-level check of F_n(delta) over a load-unload-reload cycle vs the closed form."""
    deltas = np.array([0.0, 1e-3, 2e-3, 1.5e-3, 1.0e-3, 1.6e-3, 2e-3, 2.5e-3], np.float32)
    out = wp.zeros(len(deltas), dtype=float, device="cpu")
    wp.launch(_cycle, dim=1, inputs=[wp.array(deltas, dtype=float, device="cpu")], outputs=[out], device="cpu")
    d0 = 2e-3 * (1 - 1000 / 4000)  # unloading line through (2 mm, 2 N) with slope 4000 N/m
    ref = [0.0, 1.0, 2.0, 4000 * (1.5e-3 - d0), 0.0, 4000 * (1.6e-3 - d0), 2.0, 2.5]
    assert out.numpy() == pytest.approx(ref, abs=1e-5)
