"""Per-point records, the resume key, GPU pinning of a task and the results table (no simulation)."""

from __future__ import annotations

import csv
import json

import pytest

from brush_sim.errors import UserError
from brush_sim.study.engines import check_gpus
from brush_sim.study.store import point_name, read_record, resume_key, reusable, write_point
from brush_sim.study.table import table, write_tables
from brush_sim.study.task import task_device


def _scene(*extra):
    from brush_sim.scene import load_scene

    return load_scene("seed1_round_brush", overrides=list(extra))


def test_resume_key_changes_with_the_scene_and_the_run_options():
    base = resume_key(_scene(), device="cpu", sector=60.0, max_time=None)
    assert base == resume_key(_scene(), device="cpu", sector=60.0, max_time=None)
    for other in (resume_key(_scene("process.infeed=0.0025"), device="cpu", sector=60.0, max_time=None),
                  resume_key(_scene(), device="cuda", sector=60.0, max_time=None),
                  resume_key(_scene(), device="cpu", sector=None, max_time=None),
                  resume_key(_scene(), device="cpu", sector=60.0, max_time=0.01),
                  resume_key(_scene(), device="cpu", sector=60.0, max_time=None,
                             clamps=([[0.0, 0.0, 0.0]], [[1.0, 0.0, 0.0]]))):
        assert other != base


def test_a_point_is_reused_only_when_ok_with_the_same_key(tmp_path):
    key = {"scene_hash": "abc", "device": "cpu", "sector_deg": None, "max_time": None, "clamps": None}
    rec = {"index": 0, "name": "run_00", "point": {"a": 1}, "status": "ok", "key": key, "summary": {"steps": 3}}
    write_point(tmp_path / "run_00", rec, {"summary.json": b"{}", "wrench.npz": b"x"})
    stored = read_record(tmp_path / "run_00")
    assert reusable(stored, key)
    assert not reusable(stored, {**key, "scene_hash": "abd"})
    assert not reusable(None, key) and not reusable({**stored, "status": "failed"}, key)
    # a failed rerun of the point leaves no outputs of the earlier run that could pass for its own
    write_point(tmp_path / "run_00", {**rec, "status": "failed", "summary": None}, {})
    assert sorted(p.name for p in (tmp_path / "run_00").iterdir()) == ["point.json"]
    (tmp_path / "run_00" / "point.json").write_text("{trunc")
    assert read_record(tmp_path / "run_00") is None  # unreadable: run again
    with pytest.raises(ValueError, match="plain file name"):
        write_point(tmp_path / "run_01", rec, {"../x": b""})


def test_point_names_sort_in_design_order():
    assert point_name(3, 9) == "run_03" and point_name(3, 100) == "run_03" and point_name(7, 101) == "run_007"


def test_a_pinned_task_runs_on_cuda0_of_its_one_card():
    assert task_device("cuda", pinned=True, env={"CUDA_VISIBLE_DEVICES": "3"}) == ("cuda:0", "3")
    assert task_device("cuda:1", pinned=False, env={}) == ("cuda:1", None)  # the pool: as asked
    assert task_device("cpu", pinned=True, env={"CUDA_VISIBLE_DEVICES": "1"}) == ("cpu", "1")
    for visible in ({}, {"CUDA_VISIBLE_DEVICES": ""}, {"CUDA_VISIBLE_DEVICES": "0,1"}):
        with pytest.raises(RuntimeError, match="pin this task to one GPU"):
            task_device("cuda", pinned=True, env=visible)


def test_cuda_on_a_cluster_without_gpus_is_refused_before_any_point():
    check_gpus({"CPU": 8.0, "GPU": 2.0}, "cuda", None)
    check_gpus({"CPU": 8.0}, "cpu", None)
    with pytest.raises(UserError, match="has no GPUs"):
        check_gpus({"CPU": 8.0}, "cuda", "10.0.0.1:6379")


def test_table_csv_keeps_header_names_and_failure_reasons(tmp_path):
    recs = [{"name": "run_00", "point": {"process.infeed": 0.001}, "status": "ok", "error": None,
             "summary": {"mean_normal_force": 1.5, "contact_area": 2e-6, "steps": 10, "wall_time": 0.5},
             "provenance": {"host": "h", "cuda_visible_devices": "1", "gpu": "NVIDIA H100"}},
            {"name": "run_01", "point": {"process.infeed": 0.002}, "status": "failed", "summary": None,
             "error": {"type": "HealthError", "message": "energy grew, x, y"}, "provenance": None}]
    header, rows = table(recs, ["process.infeed"], cards=True)
    assert rows[0][header.index("A_c [mm^2]")] == pytest.approx(2.0)
    assert rows[0][header.index("us/step")] == pytest.approx(5e4)
    assert rows[0][header.index("card")] == "h 1 NVIDIA H100"
    write_tables(tmp_path, recs, ["process.infeed"], provenance={"version": "v"}, design={"kind": "grid"},
                 engine={"engine": "pool"}, wall_time=1.0, cards=True)
    with open(tmp_path / "sweep.csv", newline="") as fh:
        back = list(csv.reader(fh))
    assert back[0][:4] == ["run", "infeed", "status", "F_n,mu [N]"]
    assert '"F_n,mu [N]"' in (tmp_path / "sweep.csv").read_text().splitlines()[0]
    assert back[2][2] == "failed" and back[2][-1] == "HealthError: energy grew, x, y"
    doc = json.loads((tmp_path / "sweep.json").read_text())
    assert doc["failed"] == ["run_01"] and doc["provenance"] == {"version": "v"} and len(doc["points"]) == 2


def test_the_study_modules_import_without_ray_scipy_or_warp():
    """A bare GPU machine (no ray) runs the pool engine on a grid: nothing optional is imported early."""
    import subprocess
    import sys

    code = ("import sys\n"
            "import brush_sim.commands.sweep, brush_sim.study.design, brush_sim.study.engines, brush_sim.study.runner\n"
            "import brush_sim.study.store, brush_sim.study.table, brush_sim.study.task\n"
            "print(sorted(m for m in ('ray', 'scipy', 'warp', 'matplotlib', 'tqdm') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"

