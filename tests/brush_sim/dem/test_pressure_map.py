"""brush_sim.dem.pressure: block sums keep the force; an isolated trace's peak falls with the
pitch squared, a broad contact's does not."""

import numpy as np
import pytest

from brush_sim.dem.pressure import coarsen, peak_by_pitch, table


def test_block_sums_keep_the_force_and_drop_only_the_trimmed_edge():
    rng = np.random.default_rng(0)
    m = rng.random((9, 10))
    c = coarsen(m, 2)
    assert c.shape == (4, 5)
    assert c.sum() == pytest.approx(m[:8, :10].sum())
    rows = peak_by_pitch(m, 0.25e-3, factors=(1, 2))
    assert rows[1]["dropped_force"] == pytest.approx(m[8, :].sum())
    with pytest.raises(ValueError):
        coarsen(m, 0)


def test_isolated_strike_peak_falls_with_pitch_squared_broad_contact_does_not():
    s = 0.25e-3
    m = np.zeros((16, 16))
    m[4:12, 4:12] = 0.01  # a broad contact: 10 mN per node
    m[1, 14] = 0.04  # one isolated strike: 40 mN on one node
    r1, r2, r4 = peak_by_pitch(m, s, factors=(1, 2, 4))
    assert r1["pressure_max"] == pytest.approx(0.04 / s**2)
    assert r2["pressure_max"] == pytest.approx(0.04 / (2 * s) ** 2)  # the strike alone in its block
    assert r4["pressure_max"] == pytest.approx(max(0.04, 0.16) / (4 * s) ** 2)  # the broad contact decides
    assert r4["pressure_max"] == pytest.approx(0.01 / s**2)  # its pressure is unchanged at any pitch
    assert all(r["force_sum"] == pytest.approx(m.sum()) for r in (r1, r2, r4))
    assert "p_max / p_mean" in table([r1, r2])


def test_bench_pressure_reads_run_folders_and_refuses_one_without_maps(tmp_path, capsys):
    import argparse
    import json

    from brush_sim.bench import pressure as bench
    from brush_sim.errors import UserError

    run = tmp_path / "v30_a1"
    run.mkdir()
    m = np.zeros((8, 8))
    m[2, 2] = 0.02
    np.savez(run / "maps.npz", pitch=0.25e-3, force_map=m)
    (run / "summary.json").write_text(json.dumps({"window": [0.0, 0.01], "provenance": {
        "overrides": ["process.brushing_velocity=30", "process.infeed=0.001"]}}))
    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    assert bench.run(p.parse_args([str(run), "--no-file"])) == 0
    out = capsys.readouterr().out
    assert "brushing_velocity=30, infeed=0.001, window 0.01 s" in out and "| 0.5 |" in out and "| 320 |" in out
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserError, match="no maps.npz"):
        bench.run(p.parse_args([str(tmp_path / "empty"), "--no-file"]))


def test_bench_grid_reads_points_checks_trends_and_compares_patterns(tmp_path, capsys):
    import argparse
    import json

    from brush_sim.bench import grid as bench

    def put(name, v, a, fn, ac, pattern=None):
        d = tmp_path / name
        d.mkdir()
        ov = [f"process.brushing_velocity={v}", f"process.infeed={a}"] + ([f"tool.pattern.model={pattern}"] if pattern else [])
        (d / "summary.json").write_text(json.dumps({
            "mean_normal_force": fn, "mean_tangential_force": 0.3 * fn, "contact_area": ac * 1e-6,
            "pressure_max": 1.0e6, "pressure_mean": 2.5e5, "contact_frequency": 1.0e5,
            "contact_frequency_rules": {"filament_pairs": 1.0e5}, "window": [0.0, 0.01], "steps": 100,
            "wall_time": 0.01, "device": "cpu", "health": {"status": "ok"}, "provenance": {"overrides": ov}}))
        return str(d)

    runs = [put("a", 30, 0.001, 100.0, 460.0), put("b", 30, 0.002, 190.0, 860.0), put("c", 10, 0.001, 110.0, 500.0),
            put("s", 30, 0.001, 117.0, 127.0, "square")]
    p = argparse.ArgumentParser()
    bench.add_arguments(p)
    assert bench.run(p.parse_args(runs + ["--no-file", "--plot", str(tmp_path / "g.png")])) == 0
    out = capsys.readouterr().out
    assert "F_n,mu rises with a_e at v_b 30 m/s (1 mm: 100 N, 2 mm: 190 N): yes" in out
    assert "A_c falls with v_b at a_e 1 mm (10 m/s: 500 mm^2, 30 m/s: 460 mm^2): yes" in out
    assert "square vs random at 30 m/s, 1 mm: F_n,mu +17.0%, A_c -72.4%" in out
    assert "| 30 | 1 | scene (random) | 100 |" in out and "1008 / 227" in out
    assert (tmp_path / "g.png").stat().st_size > 1000
