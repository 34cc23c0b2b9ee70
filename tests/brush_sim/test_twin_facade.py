"""brush_sim.twin facade over a test-double backend (tests/brush_nodes/_fake_twin.py): the one
follower and its limits, the spindle through it, the chunked advance loop, rebuilds that keep the
twin time; the DEM adapter satisfies the Backend protocol and says what a build does."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.follower import MotionLimits
from brush_sim.scene import load_scene
from brush_sim.twin import Backend, Twin
from tests.brush_nodes._fake_twin import K, FakeBackend

R_TIP, GAP = 0.075, 0.0005


def _twin(**kw):
    kw.setdefault("limits", MotionLimits(max_velocity=0.5, max_acceleration=1e4, max_jump=0.01,
                                         max_spindle_acceleration=1e5))
    return Twin(load_scene("seed1_round_brush"), backend=FakeBackend, chunk_s=2e-4, **kw)


def test_one_follower_limits_the_motion_the_backend_sees():
    twin = _twin()
    assert isinstance(twin.backend, Backend)
    y1 = -(R_TIP - 0.001)
    assert twin.command_pose(0.0, [0.0, y1, 0.0]) is None  # 1.5 mm step
    chunk = twin.advance(0.006)
    seg = twin.backend.segments[1:]
    # chunks of at most chunk_s, contiguous, p0 of each the p1 of the one before
    assert all(s[1] - s[0] <= 2e-4 + 1e-12 for s in seg) and len(seg) == 30
    for a, b in zip(seg[:-1], seg[1:]):
        assert b[0] == pytest.approx(a[1], abs=1e-12)
        np.testing.assert_allclose(b[2], a[3], atol=1e-15)
    # the plate travels at no more than max_velocity; at 0.25 mm the braking feedback (gain 2000/s)
    # takes over: 1.25 mm at 0.5 m/s = 2.5 ms after the start, not one chunk
    y = np.array([s[3][1] for s in seg])
    t1 = np.array([s[1] for s in seg])
    v = np.diff(np.concatenate([[-(R_TIP + GAP)], y])) / np.diff(np.concatenate([[0.0], t1]))
    assert np.max(np.abs(v)) <= 0.5 + 1e-9
    t_near = t1[np.argmax(y >= y1 - 0.25e-3 - 1e-9)]
    assert 2.5e-3 <= t_near <= 2.5e-3 + 0.5 / 1e4 + 2e-4
    # the wrench is the stand-in's law at the followed pose: K * 1 mm at the end (within 1 um)
    assert -chunk.force[-1, 1] == pytest.approx(K * 0.001, abs=K * 1e-6)
    assert chunk.times[0] == 0.0 and chunk.times[-1] == pytest.approx(0.006)
    why = twin.command_pose(0.0, [0.0, y1 + 0.02, 0.0])  # beyond max_jump: refused, state kept
    assert "max_jump" in why and twin.state.position[1] == pytest.approx(y1, abs=1e-6)


def test_spindle_command_passes_the_same_follower():
    twin = _twin()
    omega0 = twin.state.spindle_speed
    assert twin.command_spindle_speed(omega0 + 100.0) is None  # 100 rad/s at 1e5 rad/s^2: 1 ms
    twin.advance(0.0004)
    assert twin.backend.omegas[-1] == pytest.approx(omega0 + 40.0, rel=1e-6)  # ramped, not jumped
    twin.advance(0.001)
    assert twin.backend.omegas[-1] == pytest.approx(omega0 + 100.0)
    assert "max_spindle_speed" in twin.command_spindle_speed(1e9)
    with pytest.raises(UserError, match="spindle speed command refused"):
        twin.set_spindle_speed(math.nan)


def test_rebuild_keeps_twin_time_pose_and_speed():
    twin = _twin()
    twin.command_pose(0.0, [0.0, -(R_TIP - 0.0005), 0.0])
    twin.advance(0.005)
    first = twin.backend
    clamps = (np.zeros((3, 3)), np.tile([1.0, 0.0, 0.0], (3, 1)))
    twin.rebuild(clamps)
    assert twin.backend is not first and twin.backend.clamps is clamps
    assert twin.sim_time == pytest.approx(0.005)  # the new backend starts at its 0
    chunk = twin.advance(0.001)
    assert chunk.times[0] >= 0.005 - 1e-12 and chunk.times[-1] == pytest.approx(0.006)
    assert -chunk.force[-1, 1] == pytest.approx(K * 0.0005, abs=K * 1e-6)


def test_realtime_level_missing_says_so(monkeypatch):
    monkeypatch.setitem(sys.modules, "brush_sim.realtime", None)  # as before it is installed
    with pytest.raises(UserError, match="fidelity realtime: the realtime level .* use a DEM fidelity"):
        Twin(load_scene("seed1_round_brush"), fidelity="realtime")
    with pytest.raises(UserError, match="fidelity 'ultra'"):
        Twin(load_scene("seed1_round_brush"), fidelity="ultra")


@pytest.mark.parametrize("frequency", [True, False])
def test_dem_adapter_is_a_backend_and_its_build_says_what_it_does(frequency):
    scene = load_scene("seed1_round_brush", overrides=[
        "tool.filament_count=24", "model.elements_per_filament=4", "model.node_pitch=0.001",
        # f_cp needs inter-filament contact: its sensor is on only with it
        f"effects.inter_filament_contact={'on' if frequency else 'off'}",
        f"outputs.contact_frequency={str(frequency).lower()}"])
    lines: list[str] = []
    twin = Twin(scene, fidelity="coarse", log=lines.append)
    assert isinstance(twin.backend, Backend)
    assert "DEM (coarse): 24 filaments x 4 elements on cpu" in lines[0] and "Warp kernels" in lines[0]
    assert lines[-1].startswith("twin built in ")
    twin.command_pose(0.0, [0.0, -(R_TIP - 0.001), 0.0])
    chunk = twin.advance(2e-4)
    assert len(chunk.times) and twin.sim_time == pytest.approx(2e-4, abs=twin.time_step)
    m = twin.metrics()
    assert m["filament_count"] == 24 and m["health_status"] in ("ok", "warn") and m["fidelity"] == "coarse"
    assert ("contact_frequency" in m) is frequency  # a sensor that is off is not reported


def test_fidelity_scene_follows_the_scene_file():
    from brush_sim.twin import fidelity_overrides

    rt = load_scene("seed1_round_brush", overrides=fidelity_overrides("realtime"))
    assert rt.model.fidelity == "realtime"
    assert Twin(rt, fidelity="scene", build=False).fidelity == "realtime"  # as the scene says
    assert Twin(load_scene("seed1_round_brush"), fidelity="scene", build=False).fidelity == "scene"  # DEM
