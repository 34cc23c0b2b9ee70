"""Solver plumbing: layout, launch plans, graphs, evaluator protocol, effects that cost nothing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.dem import AirDrag, FilamentBuilder, Gravity, Solver


def _brush(zeta=0.1, **kw):
    b = FilamentBuilder(damping_ratio=zeta)
    ang = np.array([0.0, 2.0, 4.0])
    dirs = np.stack([np.cos(ang), np.sin(ang), 0 * ang], 1)
    b.add_filaments(roots=0.05 * dirs, directions=dirs, length=0.025, diameter=1.1e-3, element_count=8,
                    material="pa612_sic")
    b.add_filament(root=(0.0, 0.0, 0.01), direction=(0.2, 0.0, 1.0), length=8.9e-3, diameter=0.89e-3,
                   element_count=10, material="brass_c2600", fixed_root_elements=2)
    return b.finalize("cpu")


def test_builder_packs_filaments_contiguously_with_rest_geometry():
    model = _brush()
    h = model.host
    assert model.element_count == 34 and model.filament_count == 4
    assert list(h["filament_start"]) == [0, 8, 16, 24]
    assert list(h["element_index"][24:]) == list(range(10))
    assert list(h["element_kinematic"][24:]) == [1, 1] + [0] * 8
    # element centers along the direction at (k + 1/2) L, body z = direction
    d = np.array([0.2, 0.0, 1.0]) / math.hypot(0.2, 1.0)
    L = 8.9e-3 / 10
    expect = np.array([0.0, 0.0, 0.01]) + np.outer((np.arange(10) + 0.5) * L, d)
    assert np.allclose(h["element_rest_x"][24:], expect, atol=1e-9)
    st = model.state()
    assert np.allclose(st.tip_points(model)[3], [0, 0, 0.01] + 8.9e-3 * d, atol=1e-7)
    # joint rule: the clamp (first free) joint bends with 2EI/L, the others EI/L; axial plain
    k = h["joint_stiffness"]
    assert k[0, 2] == pytest.approx(2 * k[1, 2]) and k[0, 0] == pytest.approx(k[1, 0])
    assert k[26, 2] == pytest.approx(2 * k[27, 2])


def test_launch_plans_agree():
    results = []
    for plan in ("fused", "split", "walk"):
        model = _brush()
        solver = Solver(model, plan=plan)
        state, ctl = model.state(hub_speed=100.0), model.control(hub_speed=100.0, tip_loads=True)
        ctl.set_tip_loads(force=(0.0, 0.0, 0.02), torque=(1e-5, 0.0, 0.0))
        solver.simulate(state, ctl, 300)
        results.append(state.numpy())
    for other in results[1:]:
        for key in ("x", "q", "v", "w"):
            scale = np.abs(results[0][key]).max()
            # bitwise equal on CPU today (same functions, same rounding); allow 1e-6 of the scale
            assert np.allclose(results[0][key], other[key], atol=1e-6 * scale, rtol=0), key


def test_graph_replay_equals_stepping_and_leaves_result_in_state():
    out = []
    for graphs in (True, False):
        model = _brush()
        solver = Solver(model, use_graphs=graphs, graph_steps=8)
        state, ctl = model.state(hub_speed=50.0), model.control(hub_speed=50.0)
        solver.simulate(state, ctl, 37)  # 4 graph replays + 5 single steps (odd: result copied back)
        out.append(state.numpy())
        assert solver.kernels_launched["walk_filaments"] == 37
    for key in ("x", "q", "v", "w", "hub_angle"):
        assert np.array_equal(out[0][key], out[1][key]), key


def test_fixed_root_elements_move_rigidly_with_the_hub():
    model = _brush()
    omega = 300.0
    solver = Solver(model)
    state, ctl = model.state(hub_speed=omega), model.control(hub_speed=omega)
    solver.simulate(state, ctl, 200)
    theta = float(state.hub_angle.numpy()[0])
    assert theta == pytest.approx(omega * 200 * solver.dt, rel=1e-7)  # dt is float32 on the device
    c, s = math.cos(theta), math.sin(theta)
    rest = model.host["element_rest_x"][24:26]
    expect = np.stack([c * rest[:, 0] - s * rest[:, 1], s * rest[:, 0] + c * rest[:, 1], rest[:, 2]], 1)
    st = state.numpy()
    assert np.allclose(st["x"][24:26], expect, atol=1e-9)
    assert np.allclose(st["w"][24:26], [0, 0, omega])


class _PushOne:
    """A force evaluator as the contact code writes them: atomic_add into state.f."""

    name = "push_one"

    def __init__(self, model, element, force):
        import warp as wp

        self.force = wp.array([force], dtype=wp.vec3, device=model.device)
        self.element = element
        self.posts = 0

    def eval(self, model, state, control, dt):
        import warp as wp

        wp.launch(_push_kernel(), dim=1, inputs=[self.force, self.element], outputs=[state.f],
                  device=model.device)

    def post_step(self, model, state_out):
        self.posts += 1


def _push_kernel():
    import warp as wp

    @wp.kernel
    def push(force: wp.array(dtype=wp.vec3), element: int, f: wp.array(dtype=wp.vec3)):
        wp.atomic_add(f, element, force[0])

    return push


def test_evaluator_forces_are_applied_once_and_cleared():
    model = _brush(zeta=0.0)
    solver = Solver(model)
    ev = _PushOne(model, 5, (0.0, 0.0, 1e-3))
    solver.add_force_evaluator(ev)
    a, b = model.state(), model.state()
    solver.step(a, b, model.control())
    plain = Solver(model)
    a0, b0 = model.state(), model.state()
    plain.step(a0, b0, model.control())
    # same joint forces in both runs: the difference is dv = F dt / m on the pushed element only
    # (the rest pose carries float32-rounding joint forces of ~k_ax * ulp(L) ~ 1e-4 N itself)
    m = model.host["element_mass"][5]
    dv = b.numpy()["v"] - b0.numpy()["v"]
    assert dv[5] == pytest.approx([0.0, 0.0, 1e-3 * solver.dt / m], rel=1e-4, abs=1e-10)
    assert np.abs(np.delete(dv, 5, axis=0)).max() == 0.0
    assert np.abs(a.f.numpy()).max() == 0.0 and ev.posts == 1
    assert solver.effects == ["push_one"]


def test_effects_that_are_off_launch_nothing():
    model = _brush()
    state, ctl = model.state(), model.control()
    off = Solver(model)
    off.simulate(state, ctl, 40)
    assert off.effects == []
    assert set(off.kernels_launched) == {"walk_filaments"}
    on = Solver(model, gravity=True, air_drag=True)
    on.simulate(state, ctl, 40)
    assert on.kernels_launched["gravity"] == 40 and on.kernels_launched["air_drag"] == 40


def test_air_drag_force_matches_cylinder_cross_flow_formula():
    model = _brush()
    drag = AirDrag(air_density=1.2, drag_coefficient=1.1, skin_friction_coefficient=0.01)
    state = model.state(hub_speed=400.0)  # rigid rotation: v = omega z x x
    drag.eval(model, state, model.control(), 1e-7)
    f = state.f.numpy().astype(float)
    st = state.numpy()
    e = np.array([[2 * (q[0] * q[2] + q[3] * q[1]), 2 * (q[1] * q[2] - q[3] * q[0]),
                   1 - 2 * (q[0] ** 2 + q[1] ** 2)] for q in st["q"]])
    v = st["v"]
    va = np.sum(v * e, 1)[:, None] * e
    vn = v - va
    h = model.host
    area = 2 * h["element_radius"] * 2 * h["element_half_length"]
    ref = (-0.5 * 1.2 * 1.1 * area * np.linalg.norm(vn, axis=1))[:, None] * vn
    ref -= (0.5 * 1.2 * 0.01 * math.pi * area * np.linalg.norm(va, axis=1))[:, None] * va
    assert np.allclose(f, ref, rtol=1e-4, atol=1e-6 * np.abs(ref).max())


def test_gravity_evaluator_adds_weight():
    model = _brush()
    state = model.state()
    Gravity(acceleration=(0.0, -9.81, 0.0)).eval(model, state, model.control(), 1e-7)
    f = state.f.numpy()
    assert np.allclose(f[:, 1], -9.81 * model.host["element_mass"], rtol=1e-6)


def test_rod_kernels_compile_for_cuda(tmp_path_factory):
    # the CUDA path cannot run here; compile it (NVRTC -> PTX for sm_90, H100/H200) so that a
    # construct valid only on CPU fails in CI, not first on the GPU machine
    import os

    import warp as wp

    from brush_sim.dem import effects, kernels_rod

    from warp._src import context as warp_context

    wp.init()
    runtime = warp_context.runtime  # set by wp.init()
    # skip only for a Warp build without NVRTC; a kernel that fails to generate or compile
    # raises RuntimeError (WarpCodegenError is one) and must fail this test, not skip it
    if runtime.toolkit_version is None or 90 not in runtime.nvrtc_supported_archs:  # pragma: no cover
        pytest.skip("this Warp build has no NVRTC for sm_90")
    out_dir = os.path.join(wp.config.kernel_cache_dir or str(tmp_path_factory.mktemp("aot")), "aot_sm90")
    for module in (kernels_rod, effects):
        paths = wp.compile_aot_module(module, device=None, arch=90, module_dir=out_dir, use_ptx=True)
        assert paths and all(os.path.getsize(p) > 0 for p in paths)


def test_torque_free_element_precesses_as_euler_equations_say():
    # one free element (joint stiffness and damping zeroed): a torque-free axisymmetric rigid
    # body. Body-frame w_z stays, (w_x, w_y) turns at Omega = (I_ax - I_perp)/I_perp w_z
    # (Euler's equations); world angular momentum is conserved. Without the gyroscopic term
    # w_b would not precess at all.
    from brush_sim.dem.builder import quat_conjugate, quat_rotate
    from brush_sim.dem.model import Model

    b = FilamentBuilder()
    b.add_filament(root=(0, 0, 0), direction=(0, 0, 1), length=1e-3, diameter=2e-3, element_count=1,
                   material="steel_16mncr5")
    arrays = b.pack()
    arrays["joint_stiffness"][:] = 0.0
    model = Model.from_arrays(arrays, specs=tuple(b.specs), device="cpu")
    solver = Solver(model)
    state, ctl = model.state(), model.control()
    wb0 = np.array([2000.0, 0.0, 10000.0])  # body = world at t = 0
    state.set_numpy(w=wb0[None, :])
    steps = 40000
    solver.simulate(state, ctl, steps)
    st = state.numpy()
    q, w = st["q"], st["w"]
    wb = quat_rotate(quat_conjugate(q), w)[0]
    I_perp, _, I_ax = model.host["element_inertia"][0]
    t = steps * np.float32(solver.dt)
    om = (I_ax - I_perp) / I_perp * wb0[2]
    assert om * t > 5.0  # several radians of precession
    expect = np.array([wb0[0] * np.cos(om * t), wb0[0] * np.sin(om * t), wb0[2]])
    assert np.allclose(wb, expect, atol=2e-3 * wb0[0]), (wb, expect)
    L0 = model.host["element_inertia"][0] * wb0
    L = quat_rotate(q, model.host["element_inertia"][0] * wb)[0]
    # the explicit gyroscopic update grows the precessing part by N (Omega dt)^2 / 2 = 5e-4
    # (x |L_perp| / |L| = 0.13); a missing or wrong gyroscopic term is off by O(1)
    assert np.allclose(L, L0, rtol=0, atol=1e-4 * np.linalg.norm(L0))
