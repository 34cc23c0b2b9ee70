"""`brush-sim sweep --engine ray` on a real local Ray instance with 2 CPU workers (and 2 GPU
resources declared without cards, for the placement logic): a failing point among four, equality
with the local pool, a resume after the driver was killed mid-sweep, a lost worker, one card per
GPU task. Ray starts once for the module."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from brush_sim.cli import main

from ._tiny import FAILING_INFEED, TIMING, TINY

ray = pytest.importorskip("ray", reason="the Ray engine needs the ray extra (make test installs it)")

ROOT = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def cluster():
    """A local Ray instance: 2 CPUs (CI has 2 cores) and 2 declared GPUs (no cards needed: Ray only
    schedules and sets CUDA_VISIBLE_DEVICES). Yields its address and start-up time [s]."""
    import ray.cloudpickle

    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the probes below run in workers
    t0 = time.perf_counter()
    ray.init(num_cpus=2, num_gpus=2, include_dashboard=False, log_to_driver=False, logging_level="WARNING")
    startup = time.perf_counter() - t0
    print(f"\nRay local instance started in {startup:.1f} s")
    yield {"address": ray.get_runtime_context().gcs_address, "startup_s": startup}
    ray.shutdown()


def _physics(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMING}


def test_four_points_one_fails_the_rest_equal_the_pool(cluster, tmp_path, capsys):
    grid = ["--grid", f"process.infeed=0.001,0.002,0.003,{FAILING_INFEED}"]
    a, b = tmp_path / "ray", tmp_path / "pool"
    assert main(["sweep", "seed1_round_brush", *grid, *TINY, "--engine", "ray", "--out", str(a)]) == 1
    err = capsys.readouterr().err
    assert "1 of 4 points failed" in err and f"run_03 (infeed={FAILING_INFEED}): UserError:" in err
    # the pool with 2 spawned processes (its parallel path)
    assert main(["sweep", "seed1_round_brush", *grid, *TINY, "--engine", "pool", "--jobs", "2", "--out", str(b)]) == 1
    ra, rb = (json.loads((d / "sweep.json").read_text()) for d in (a, b))
    assert ra["engine"]["engine"] == "ray" and ra["engine"]["workers"] == 2
    assert rb["engine"] == {"engine": "pool", "workers": 2}
    assert ra["failed"] == rb["failed"] == ["run_03"]
    assert {p["provenance"]["pid"] for p in ra["points"]} != {os.getpid()}  # ran in Ray workers
    for pa, pb in zip(ra["points"], rb["points"]):
        assert pa["point"] == pb["point"] and pa["status"] == pb["status"] and pa["key"] == pb["key"]
        if pa["status"] == "ok":
            assert _physics(pa["summary"]) == _physics(pb["summary"])
            wa, wb = (np.load(d / pa["name"] / "wrench.npz") for d in (a, b))
            np.testing.assert_array_equal(wa["force"], wb["force"])
        else:
            assert pa["error"]["type"] == pb["error"]["type"] == "UserError"
            assert "would cut into the brush body" in pa["error"]["message"]
            assert not (a / pa["name"] / "summary.json").exists()
    assert (a / "sweep.csv").read_text().splitlines()[1:] != []


def test_resume_after_the_driver_is_killed_runs_only_the_missing_points(cluster, tmp_path, capsys):
    out = tmp_path / "sweep"
    grid = ["--grid", "process.infeed=0.001,0.0015,0.002,0.0025,0.003,0.0035"]
    cmd = [sys.executable, "-m", "brush_sim.cli", "sweep", "seed1_round_brush", *grid, *TINY,
           "--engine", "ray", "--address", cluster["address"], "--out", str(out)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 120
    try:
        while not list(out.glob("run_*/point.json")):
            assert proc.poll() is None, "the sweep ended before any point was stored"
            assert time.monotonic() < deadline, "no point finished in 120 s"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the driver dies: no cleanup, no sweep.json
        proc.wait()
    stored = {p.parent.name: p.read_bytes() for p in out.glob("run_*/point.json")}
    assert 1 <= len(stored) < 6 and not (out / "sweep.json").exists()
    assert all(json.loads(b)["status"] == "ok" for b in stored.values())
    capsys.readouterr()
    assert main(["sweep", "seed1_round_brush", *grid, *TINY, "--engine", "ray", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert f"resume: {len(stored)} of 6 points" in text and f"{6 - len(stored)} points run" in text
    doc = json.loads((out / "sweep.json").read_text())
    assert [p["name"] for p in doc["points"]] == [f"run_{n:02d}" for n in range(6)]
    assert {p["name"] for p in doc["points"] if p["from_store"]} == set(stored)
    assert all(p["status"] == "ok" for p in doc["points"])
    for name, data in stored.items():  # the stored points were not run again
        assert (out / name / "point.json").read_bytes() == data


def _probe(job: dict) -> dict:
    """A stand-in task: the placement the engine gave it (no simulation)."""
    from brush_sim.provenance import provenance
    from brush_sim.study.task import task_device

    t0 = time.time()
    device, card = task_device(job["device"], pinned=job["pinned"])
    if job["point"].get("crash"):
        os._exit(3)  # the worker process dies under the task
    time.sleep(0.6)
    return {"status": "ok", "error": None, "files": {}, "summary": {"device": device, "start": t0, "end": time.time()},
            "provenance": provenance(device=device, extra={"cuda_visible_devices": card, "pid": os.getpid(),
                                                           "gpu": None})}


def _jobs(n: int, device: str, **point) -> list[dict]:
    return [{"index": i, "name": f"run_{i:02d}", "point": {"i": i, **(point if i == 1 else {})},
             "device": device, "key": {"i": i}} for i in range(n)]


def test_gpu_tasks_get_one_card_each_and_the_table_names_it(cluster, tmp_path):
    from brush_sim.study.engines import RayEngine
    from brush_sim.study.runner import run_study
    from brush_sim.study.table import table

    engine = RayEngine(device="cuda")
    assert engine.task_options()["num_gpus"] == 1 and engine.task_options()["max_calls"] == 1
    run = run_study(_jobs(4, "cuda"), engine, tmp_path, fn=_probe, progress=False, log=lambda s: None)
    assert engine.workers == 2 and [r["status"] for r in run.records] == ["ok"] * 4
    spans = [(r["summary"]["start"], r["summary"]["end"], r["provenance"]["cuda_visible_devices"]) for r in run.records]
    assert all(r["summary"]["device"] == "cuda:0" for r in run.records)  # each run sees only its card
    assert {c for _, _, c in spans} == {"0", "1"}  # both cards used, each task on one
    for i, (s0, e0, c0) in enumerate(spans):  # two tasks that ran at the same time never shared a card
        for s1, e1, c1 in spans[i + 1:]:
            if s0 < e1 and s1 < e0:
                assert c0 != c1
    assert len({r["provenance"]["pid"] for r in run.records}) == 4  # a fresh process per GPU task
    header, rows = table(run.records, ["i"], cards=True)
    assert [row[header.index("card")].split()[-1] for row in rows] == [c for _, _, c in spans]


def test_the_cuda_command_path_pins_each_point_to_its_card(cluster, tmp_path, capsys):
    """`--device cuda --engine ray` end to end on the declared GPUs: each point's run is on cuda:0 of
    its own card; without real cards Warp refuses the device, and each point records that."""
    out = tmp_path / "gpu"
    rc = main(["sweep", "seed1_round_brush", "--grid", "process.infeed=0.001,0.002", *TINY, "--max-time", "1e-5",
               "--device", "cuda", "--engine", "ray", "--out", str(out)])
    assert rc == 1 and "2 of 2 points failed" in capsys.readouterr().err
    doc = json.loads((out / "sweep.json").read_text())
    assert doc["engine"]["workers"] == 2  # one worker per declared GPU
    provs = [p["provenance"] for p in doc["points"]]
    assert [p["device"] for p in provs] == ["cuda:0", "cuda:0"]
    # one declared card each (that two at a time never share one: test_gpu_tasks_get_one_card_each...)
    assert all(p["cuda_visible_devices"] in ("0", "1") for p in provs)
    assert all(p["error"]["where"] == "run" for p in doc["points"])  # Warp's refusal of cuda:0, inside the run
    assert "card" in (out / "sweep.md").read_text().splitlines()[0]


def test_a_lost_worker_fails_its_point_only(cluster, tmp_path):
    from brush_sim.study.engines import RayEngine
    from brush_sim.study.runner import run_study

    run = run_study(_jobs(3, "cpu", crash=True), RayEngine(device="cpu", retries=0), tmp_path, fn=_probe,
                    progress=False, log=lambda s: None)
    assert [r["status"] for r in run.records] == ["ok", "failed", "ok"]
    err = run.records[1]["error"]
    assert err["where"].startswith("lost worker") and "Error" in err["type"]
    assert json.loads((tmp_path / "run_01" / "point.json").read_text())["status"] == "failed"


def test_an_address_where_no_cluster_listens_is_one_line_before_the_folder(cluster, tmp_path, capsys):
    out = tmp_path / "o"
    # also while this process is connected to another instance (the fixture's); a tiny scene and sim
    # time, so that a regression costs a second, not a full run
    rc = main(["sweep", "seed1_round_brush", "--grid", "process.infeed=0.001", *TINY, "--max-time", "1e-5",
               "--engine", "ray", "--address", "127.0.0.1:1", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "--address 127.0.0.1:1: no Ray cluster answers there" in err and "Traceback" not in err
    assert not out.exists()
