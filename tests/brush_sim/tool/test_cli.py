"""`brush-sim pattern ...` end to end on the packaged scenes (reduced counts), and scene clamps."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brush_sim.cli import main
from brush_sim.scene import load_scene
from brush_sim.tool import read_pattern_csv
from brush_sim.tool.clamps import scene_clamps, scene_pattern

SMALL = ["--set", "tool.filament_count=400", "--set", "tool.width=0.004"]


def test_generate_writes_csv_and_plot(tmp_path, capsys):
    out, png = tmp_path / "p.csv", tmp_path / "p.png"
    rc = main(["pattern", "random", "--scene", "seed1_round_brush", *SMALL, "--param", "min_distance=9e-4",
               "--out", str(out), "--plot", str(png)])
    assert rc == 0
    f = read_pattern_csv(out)
    assert len(f.uv) == 400 and np.allclose(f.radius, 0.55e-3)
    assert png.stat().st_size > 10_000
    text = capsys.readouterr().out
    assert "| random | 400 |" in text and "min_distance" in text


def test_compare_and_fit(tmp_path, capsys):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    assert main(["pattern", "square", *SMALL, "--out", str(a)]) == 0
    assert main(["pattern", "poisson", *SMALL, "--seed", "3", "--out", str(b)]) == 0
    capsys.readouterr()
    assert main(["pattern", "compare", str(a), str(b), *SMALL, "--plot", str(tmp_path / "c.png")]) == 0
    text = capsys.readouterr().out
    ks = float(text.split("KS distance of NN distances")[1].split()[0])
    assert ks > 0.5 and (tmp_path / "c.png").exists()
    assert main(["pattern", "fit", str(b), *SMALL, "--models", "square,hexagonal"]) == 0
    assert "| hexagonal | noise=" in capsys.readouterr().out


def test_bad_input_exits_2(tmp_path, capsys):
    out = str(tmp_path / "x.csv")
    assert main(["pattern", "random", *SMALL, "--param", "min_distance=0.002", "--out", out]) == 2
    assert "at most about" in capsys.readouterr().err
    assert main(["pattern", "square", *SMALL, "--param", "bogus=1", "--out", out]) == 2
    assert main(["pattern", "measured", *SMALL, "--out", out]) == 2
    assert main(["pattern", "square", "--scene", "seed2_cup_brush", "--out", out]) == 2
    assert main(["pattern", "compare", out, out, "--width", "0.02"]) == 2
    # argparse refuses a negative seed (numpy's generators would raise ValueError)
    with pytest.raises(SystemExit) as exit_info:
        main(["pattern", "random", *SMALL, "--seed", "-1", "--out", out])
    assert exit_info.value.code == 2
    assert "--seed: expected an integer >= 0, got -1" in capsys.readouterr().err


def test_scene_clamps_round_and_cup():
    tool = load_scene("seed1_round_brush", overrides=["tool.filament_count=300"]).tool
    uv = scene_pattern(tool)
    assert uv.shape == (300, 2)
    pos, d = scene_clamps(tool, uv=uv)
    np.testing.assert_allclose(np.hypot(pos[:, 0], pos[:, 1]), tool.hub_radius, rtol=1e-12)
    assert np.abs(pos[:, 2]).max() <= tool.width / 2
    cup = load_scene("seed2_cup_brush").tool
    pos, d = scene_clamps(cup)
    assert pos.shape == (36, 3)
    assert np.degrees(np.arccos(-d[:, 2])) == pytest.approx(np.full(36, math.degrees(cup.mount_angle)))


def test_scene_measured_file(tmp_path):
    from brush_sim.tool import generate, write_pattern_csv

    base = load_scene("seed1_round_brush").tool
    c = 2 * math.pi * base.hub_radius
    uv = generate("random", count=123, circumference=c, width=base.width, seed=1, min_distance=1e-3)
    write_pattern_csv(tmp_path / "m.csv", uv)
    tool = load_scene("seed1_round_brush", overrides=["tool.pattern.model=measured",
                                                      "tool.pattern.file=m.csv"]).tool
    np.testing.assert_array_equal(scene_pattern(tool, base_dir=tmp_path), uv)


def test_bench_patterns_runs_on_a_reduced_tool(tmp_path, capsys):
    from brush_sim.tool import generate, write_pattern_csv

    # a small tool at the reference density: hub radius 10 mm, 6 mm wide, 250 filaments
    small = ["--set", "tool.outer_diameter=0.07", "--set", "tool.width=0.006", "--set", "tool.filament_count=250"]
    tool = load_scene("seed1_round_brush", overrides=[s for s in small if s != "--set"]).tool
    measured = write_pattern_csv(tmp_path / "m.csv", generate(
        "hexagonal", count=250, circumference=2 * math.pi * tool.hub_radius, width=tool.width, seed=4,
        noise=2e-4))
    results = tmp_path / "bench.md"
    rc = main(["bench", "patterns", *small, "--repeat", "1", "--no-reach",
               "--img-dir", str(tmp_path / "img"), "--results", str(results), "--measured", str(measured)])
    assert rc == 0
    text = results.read_text()
    assert "| square | 250 |" in text and "Machine:" in text and "--measured" in text
    assert f"| measured ({measured}) | 250 |" in text and "| hexagonal | noise = " in text
    for name in ("pattern_models.png", "pattern_fits.png"):
        assert (tmp_path / "img" / name).exists()
    # zero runs per model would be recorded as "--repeat 0" for medians of one run
    assert main(["bench", "patterns", *small, "--repeat", "0", "--results", str(results)]) == 2
    assert "--repeat 0: expected >= 1" in capsys.readouterr().err


def test_measured_keeps_radius_and_metric(tmp_path, capsys):
    from brush_sim.tool import generate, write_pattern_csv

    tool = load_scene("seed1_round_brush").tool
    uv = generate("random", count=120, circumference=2 * math.pi * tool.hub_radius, width=tool.width,
                  seed=2, min_distance=1e-3)
    src = write_pattern_csv(tmp_path / "det.csv", uv, radius=np.linspace(4e-4, 6e-4, 120),
                            metric=np.linspace(0.1, 0.9, 120))
    out = tmp_path / "out.csv"
    assert main(["pattern", "measured", "--param", f"file={src}", "--out", str(out)]) == 0
    assert "the file has 120 clamps, the scene's tool.filament_count is 4094" in capsys.readouterr().out
    a, b = read_pattern_csv(src), read_pattern_csv(out)
    np.testing.assert_array_equal(a.uv, b.uv)
    np.testing.assert_array_equal(a.radius, b.radius)
    np.testing.assert_array_equal(a.metric, b.metric)
