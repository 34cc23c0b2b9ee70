"""brush-sim bench seed2: run summaries at several speeds -> the comparison with seed 2's figures."""

from __future__ import annotations

import json
import math

import pytest


def _summary(path, rpm, slip1, slip, area, tip_n):
    s = {"spindle_speed": rpm * 2 * math.pi / 60, "slipped_length": slip, "total_contact_area": area,
         "windows": {"pass_1": {"at_end": {"slipped_length": slip1, "total_contact_area": area / 2}}},
         "tip_force_max": {"normal": tip_n, "tangential": tip_n / 2}, "sim_time": 1.0, "steps": 10, "wall_time": 1e-4,
         "device": "cpu", "health": {"status": "ok", "violations": []}}
    path.write_text(json.dumps(s))
    return str(path)


def test_seed2_comparison_table_ratios_and_plot(tmp_path, capsys):
    from brush_sim.cli import main

    files = [_summary(tmp_path / f"s{r}.json", r, s1, s, a, f) for r, s1, s, a, f in (
        (300, 1.0, 2.0, 6e-3, 5.0), (450, 1.2, 2.5, 4e-3, 6.0), (900, 2.0, 4.0, 6.5e-3, 9.0))]
    assert main(["bench", "seed2", *files, "--plot", str(tmp_path / "p.png"), "--results", str(tmp_path / "r.md")]) == 0
    out = capsys.readouterr().out
    assert "| slipped length 300/900 rpm, end of pass 1 | 0.627 | 0.5 |" in out
    assert "| slipped length 300/900 rpm, end | 0.637 | 0.5 |" in out
    assert "| rpm of the smallest total contact area | 450 | 450 |" in out
    page = (tmp_path / "r.md").read_text()
    assert (tmp_path / "p.png").stat().st_size > 0 and "Seed 2 (cup brush)" in page
    assert "Plot: `RUNS/p.png`" in page and str(tmp_path) not in page  # no scratch path on a results page


def test_seed2_refuses_a_file_that_is_not_a_summary(tmp_path, capsys):
    from brush_sim.cli import main

    bad = tmp_path / "x.json"
    bad.write_text("{}")
    assert main(["bench", "seed2", str(bad), "--plot", ""]) == 2
    assert "no spindle speed" in capsys.readouterr().err
