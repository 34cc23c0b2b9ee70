"""The CI-sized part of the hard-case suite (brush_sim.bench.stability): each case ends inside the
health bounds or is refused/stopped with a one-line reason naming the bound."""

from __future__ import annotations

import dataclasses

import pytest

from brush_sim.bench.stability import CASES, run_case


def _case(text):
    (c,) = [c for c in CASES if text in c.name]
    return c


@pytest.mark.parametrize("text", ["infeed step", "e 0.05 hysteretic"])
def test_hard_cases_run_to_the_end_inside_the_bounds(text):
    row = run_case(_case(text), duration=1e-3)
    assert row["outcome"] == "in bounds", row["reason"]
    assert row["sim_time"] == pytest.approx(1e-3, rel=0.01)
    m, b = row["maxima"], row["bounds"]
    assert 0 < m["speed"] <= b["speed"] and m["stress"] <= b["stress"] and m["force"] <= b["force"]
    assert m["force"] > 0  # the plate was touched


def test_the_published_cup_brush_is_stopped_with_the_reason():
    # the suite's case at the issue's 0.2 m/s feed (CI-sized: it crosses the bound within 0.1 ms)
    case = dataclasses.replace(_case("cup brush, published"), extra={"duration": 1e-4},
                               overrides=_case("cup brush, published").overrides + ("process.feed_rate=0.2",))
    row = run_case(case, duration=1e-4)
    assert row["outcome"] == "stopped"
    assert "crossed the yield strength" in row["reason"] and "\n" not in row["reason"]
    assert row["sim_time"] <= 1e-4 + 2e-7  # stopped at the first check after the bound was crossed


def test_every_case_is_named_once_and_the_matrix_covers_the_issue():
    names = [c.name for c in CASES]
    assert len(names) == len(set(names))
    for text in ("v_b 10 m/s", "v_b 100 m/s", "a_e 0 mm", "a_e 10 mm", "safety factor 0.9", "zeta 0", "zeta 1",
                 "e 0.05", "e 0.99", "mu 0", "mu 2", "infeed step", "hole", "dense", "cup brush", "past 90"):
        assert any(text in n for n in names), text


def test_an_assumed_yield_strength_warns_instead_of_stopping():
    # PA 6.12's yield strength is an assumption (brush_sim.materials): 100 m/s at 10 mm passes it
    row = run_case(_case("v_b 100 m/s, a_e 10 mm"), duration=1e-3)
    assert row["outcome"] == "in bounds"
    assert row["maxima"]["stress"] > row["bounds"]["stress"] and row["bounds"]["stress_assumed"]
    assert "assumed yield strength" in row["reason"]
