"""RealtimeBrush: sensor conventions, fast path vs general path, filament passing, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.realtime import Calibration, RealtimeBrush
from brush_sim.scene import load_scene

CAL = Calibration(source={"note": "test"})


def scene(*extra):
    return load_scene("seed1_round_brush", overrides=["tool.filament_count=500", *extra])


def pressed(b, infeed):
    y = -(0.5 * b.scene.tool.outer_diameter - infeed)
    b.set_segment(0.0, 0.0, (0.0, y, 0.0), (0.0, y, 0.0))


def test_fast_path_equals_general_path():
    sc = scene("process.brushing_velocity=2.0", "process.infeed=0.002")
    fast, slow = RealtimeBrush(sc, calibration=CAL), RealtimeBrush(sc, calibration=CAL)
    slow._planar = False
    assert fast.path == "planar"
    for b in (fast, slow):
        pressed(b, 0.002)
    tf, ff, qf = fast.advance(0.01)
    ts, fs, qs = slow.advance(0.01)
    np.testing.assert_array_equal(tf, ts)
    # the fast path bins filament angles at 0.77 mrad and plate distances at 50 um (docs/fidelity.md)
    assert np.abs(ff - fs).max() < 5e-3 * np.abs(fs).max()
    assert np.abs(qf - qs).max() < 5e-3 * np.abs(qs).max()
    # node maps: whole traces vs per-step deposits (2 m/s: 50 um per step, well below the pitch)
    assert fast.contact_area() == pytest.approx(slow.contact_area(), rel=0.05)
    assert fast.force_map().sum() == pytest.approx(slow.force_map().sum(), rel=0.02)


def test_wrench_samples_and_conventions():
    sc = scene("process.brushing_velocity=20", "process.infeed=0.002")
    b = RealtimeBrush(sc, calibration=CAL)
    pressed(b, 0.002)
    rate = sc.outputs.wrench_sample_rate
    t1, f1, _ = b.advance(0.00015)
    t2, f2, _ = b.advance(0.00005)
    t3, f3, _ = b.advance(0.0008)
    t = np.concatenate([t1, t2, t3])
    np.testing.assert_allclose(t, np.arange(1, 11) / rate, rtol=0, atol=1e-12)  # one sample per interval
    f = np.vstack([f1, f2, f3])
    fn, ft = -f[:, 1], f[:, 0]
    assert np.all(fn > 0)  # into the plate
    np.testing.assert_allclose(ft, b.mu * fn, rtol=1e-9)  # sliding tips: F_t = mu F_n along +x
    assert b.sim_time == pytest.approx(0.001)
    # reversed spindle: F_t along -x
    b.set_spindle_speed(-b.omega)
    _, fr, _ = b.advance(0.0005)
    assert np.all(fr[:, 0] < 0)


def test_no_contact_clear_of_the_plate_and_force_grows_with_infeed():
    b = RealtimeBrush(scene("process.brushing_velocity=10"), calibration=CAL)
    R = 0.5 * b.scene.tool.outer_diameter
    b.set_segment(0.0, 0.0, (0.0, -(R + 1e-4), 0.0), (0.0, -(R + 1e-4), 0.0))
    _, f, q = b.advance(0.002)
    assert np.all(f == 0) and np.all(q == 0)
    means = []
    for a in (0.001, 0.002):
        pressed(b, a)
        b.advance(0.002)
        _, f, _ = b.advance(0.01)
        means.append(-f[:, 1].mean())
    assert 0 < means[0] < means[1]
    m = b.force_map()
    from brush_sim.dem.sensors import contact_metrics

    assert b.contact_area() == contact_metrics(m, b.grid.node_area)["contact_area"] > 0


def test_square_pattern_passing_frequency():
    # 256 columns of a square pattern pass the zone at 256 x the revolution rate (about 16 kHz at 30 m/s)
    sc = load_scene("seed1_round_brush", overrides=["tool.pattern.model=square", "process.brushing_velocity=30",
                                                     "process.infeed=0.002", "outputs.wrench_sample_rate=100000"])
    b = RealtimeBrush(sc, calibration=CAL)
    theta = np.round(np.arctan2(b.layout.positions[:, 1], b.layout.positions[:, 0]), 9)
    columns = len(np.unique(theta))
    expected = columns * abs(b.omega) / (2 * math.pi)
    pressed(b, 0.002)
    b.advance(0.002)
    t, f, _ = b.advance(0.02)
    fn = -f[:, 1] - (-f[:, 1]).mean()
    spec = np.abs(np.fft.rfft(fn * np.hanning(len(fn))))
    freq = np.fft.rfftfreq(len(fn), t[1] - t[0])
    peak = freq[np.argmax(np.where(freq > 2000, spec, 0))]
    assert peak == pytest.approx(expected, rel=0.01)
    assert 15e3 < expected < 17e3


def test_bad_input_is_refused_in_one_line():
    b = RealtimeBrush(scene(), calibration=CAL)
    with pytest.raises(UserError, match="t1 = .* before t0"):
        b.set_segment(1.0, 0.5, (0, 0, 0), (0, 0, 0))
    with pytest.raises(UserError, match="finite"):
        b.set_spindle_speed(float("nan"))
    with pytest.raises(UserError, match="duration"):
        b.advance(-1.0)
    hf = load_scene("seed1_round_brush", overrides=["tool.filament_count=200", "workpiece.kind=heightfield",
                                                     "workpiece.heightfield.features=[{kind: groove}]"])
    with pytest.raises(UserError, match="workpiece.kind = 'heightfield'.*allowed: plate"):
        RealtimeBrush(hf, calibration=CAL)


def test_cup_brush_general_path_pushes_on_the_plate():
    sc = load_scene("seed2_cup_brush")
    b = RealtimeBrush(sc, calibration=CAL)
    assert b.path == "general" and b.count == 36
    reach = b.scene.tool.filament_length * math.cos(b.scene.tool.mount_angle)
    z = -(reach - 0.001)  # 1 mm penetration of the straight tips
    b.set_segment(0.0, 0.0, (0.0, 0.0, z), (0.0, 0.0, z))
    t, f, q = b.advance(0.005)
    fn = -f[:, 1]  # workpiece y = plate normal (tool z for the cup orientation)
    assert np.all(fn > 0)
    ft = np.hypot(f[:, 0], f[:, 2])
    # friction of sliding tips: the in-plane force never exceeds mu F_n
    assert np.all(ft <= b.mu * fn * (1 + 1e-9))
    assert b.maxima["filaments_in_contact"] == 36


@pytest.mark.parametrize("tool", ["seed1_round_brush", "seed2_cup_brush"])
def test_inter_filament_contact_off_leaves_every_filament_unpacked(tool):
    """The switch reaches the realtime level on both tools: with inter-filament contact off no
    neighbour shares the load (packing 0, no push); on, the clamp neighbours count; the stiffening
    of a calibration then changes the force only with the switch on."""
    from dataclasses import replace

    extra = ["tool.filament_count=500"] if tool == "seed1_round_brush" else []
    cal = replace(CAL, stiffening=0.5)
    on = RealtimeBrush(load_scene(tool, overrides=extra + ["effects.inter_filament_contact=on"]), calibration=cal)
    off = RealtimeBrush(load_scene(tool, overrides=extra + ["effects.inter_filament_contact=off"]), calibration=cal)
    assert on.packing.max() > 0 and np.all(off.packing == 0) and np.all(off._push_z == 0)
    assert np.all(off._stiff == 1.0) and on._stiff.max() > 1.0
