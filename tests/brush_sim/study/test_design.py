"""Study designs: grid order, Latin hypercube strata, Sobol balance, integer ranges, CSV points, and
bad input as one line naming the option (checked against properties, not against scipy's own output)."""

from __future__ import annotations

import numpy as np
import pytest

from brush_sim.errors import UserError
from brush_sim.study.design import csv_design, grid_design, parse_ranges, sampled_design


def test_grid_is_the_full_product_first_key_slowest():
    d = grid_design(["process.brushing_velocity=10,20,30", "process.infeed=1e-3,2e-3"])
    assert d.kind == "grid" and d.keys == ("process.brushing_velocity", "process.infeed")
    assert [tuple(p.values()) for p in d.points] == [(10, 0.001), (10, 0.002), (20, 0.001), (20, 0.002),
                                                     (30, 0.001), (30, 0.002)]


def test_latin_hypercube_has_one_point_in_every_stratum_of_every_key():
    n = 7
    d = sampled_design("lhs", n, ["process.infeed=0.001:0.003", "process.brushing_velocity=10.0:30.0"], seed=3)
    assert len(d.points) == n and d.meta["seed"] == 3
    for key, lo, hi in (("process.infeed", 0.001, 0.003), ("process.brushing_velocity", 10.0, 30.0)):
        x = np.array([p[key] for p in d.points])
        assert ((x >= lo) & (x <= hi)).all()
        strata = np.floor((x - lo) / (hi - lo) * n).astype(int)
        assert sorted(strata) == list(range(n))  # the defining property of a Latin hypercube
    again = sampled_design("lhs", n, ["process.infeed=0.001:0.003", "process.brushing_velocity=10.0:30.0"], seed=3)
    assert again.points == d.points  # reproducible from the seed, so that resume finds the same points


def test_sobol_points_are_balanced_and_need_a_power_of_two():
    d = sampled_design("sobol", 8, ["process.infeed=0.0:1.0", "process.brushing_velocity=0.0:1.0"], seed=1)
    x = np.array([[p["process.infeed"], p["process.brushing_velocity"]] for p in d.points])
    # a (0, m, 2) net in base 2: every elementary box of area 1/8 holds exactly one point
    for bx in (1, 2, 4, 8):
        by = 8 // bx
        cells = {(int(a * bx), int(b * by)) for a, b in x}
        assert len(cells) == 8, (bx, by)
    with pytest.raises(UserError, match="--sobol 6: expected a power of 2"):
        sampled_design("sobol", 6, ["process.infeed=0.001:0.003"])


def test_integer_bounds_give_every_integer_of_the_range():
    d = sampled_design("lhs", 40, ["tool.filament_count=100:103"], seed=0)
    vals = [p["tool.filament_count"] for p in d.points]
    assert all(isinstance(v, int) for v in vals) and set(vals) == {100, 101, 102, 103}
    counts = np.bincount(np.array(vals) - 100)
    assert counts.min() >= 9 and counts.max() <= 11  # equal shares (40 strata over 4 integers)


@pytest.mark.parametrize("item, says", [
    ("process.infeed", "expected KEY=LOW:HIGH"),
    ("process.infeed=0.003:0.001", "LOW < HIGH"),
    ("process.infeed=a:b", "not a finite number"),
])
def test_bad_ranges_say_what_is_expected(item, says):
    with pytest.raises(UserError, match=says):
        parse_ranges([item])


def test_csv_points_parse_as_set_values(tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("process.infeed,process.brushing_velocity,model.contact_geometry\n1e-3,10,capsule\n\n0.002,20.5,sphere\n")
    d = csv_design(f)
    assert d.kind == "points" and d.keys == ("process.infeed", "process.brushing_velocity", "model.contact_geometry")
    assert d.points == ({"process.infeed": 0.001, "process.brushing_velocity": 10, "model.contact_geometry": "capsule"},
                        {"process.infeed": 0.002, "process.brushing_velocity": 20.5, "model.contact_geometry": "sphere"})


@pytest.mark.parametrize("text, says", [
    ("process.infeed\n", "at least one point row"),
    ("process.infeed,\n0.001,2\n", "line 1: an empty column name"),
    ("process.infeed,process.infeed\n1,2\n", "given more than once"),
    ("process.infeed,a.b\n0.001\n", "line 2: 1 values for 2 keys"),
    ("process.infeed,a.b\n0.001,2\n\n0.002, \n", "line 4: an empty value"),
])
def test_bad_csv_points_name_file_and_line(tmp_path, text, says):
    f = tmp_path / "p.csv"
    f.write_text(text)
    with pytest.raises(UserError, match=says):
        csv_design(f)
    with pytest.raises(UserError, match="cannot read"):
        csv_design(tmp_path / "missing.csv")
