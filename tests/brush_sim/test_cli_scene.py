"""`brush-sim scene show` and `brush-sim demo` from the outside (subprocess, real console script)."""

from __future__ import annotations

import json
import subprocess
import sys


def _run(*args):
    return subprocess.run([sys.executable, "-m", "brush_sim.cli", *args], capture_output=True, text=True)


def test_scene_show_json_and_override():
    r = _run("scene", "show", "seed1_round_brush", "--set", "tool.filament_count=1000", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["scene"]["tool"]["filament_count"] == 1000
    assert out["derived"]["element_count"] == 20000


def test_scene_show_bad_override_is_user_error():
    r = _run("scene", "show", "--set", "tool.width=-1")
    assert r.returncode == 2
    assert "tool.width = -1" in r.stderr and "Traceback" not in r.stderr


def test_scene_show_refuses_unstable_step():
    r = _run("scene", "show", "--set", "model.time_step=1e-6")
    assert r.returncode == 2 and "dt_crit" in r.stderr and "contact (K_U)" in r.stderr


def test_demo_prints_derived_quantities():
    r = _run("demo")
    assert r.returncode == 0, r.stderr
    assert "critical_time_step" in r.stdout and "hub_radius" in r.stdout
