"""Run a study's points on an engine: resume, write each point as it finishes, progress with ETA.

:func:`run_study` skips the points stored with the same resume key (:mod:`brush_sim.study.store`),
hands the others to the engine, and writes each finished point's files and ``point.json`` at once,
so a sweep stopped at any moment (Ctrl-C, a killed driver, a lost machine) keeps every point that
had finished and a rerun runs only the rest.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from brush_sim.study.store import read_record, reusable, write_point
from brush_sim.study.task import run_point

__all__ = ["StudyRun", "run_study", "point_label"]


@dataclass(frozen=True, kw_only=True)
class StudyRun:
    """``records`` in design order (``point.json`` contents, ``from_store`` True for resumed ones),
    the names of the points run now and of those reused, and the wall time of the run [s]."""

    records: list[dict]
    ran: list[str]
    reused: list[str]
    wall_time: float

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.records if r["status"] != "ok"]


def point_label(point: dict) -> str:
    """``infeed=0.002, brushing_velocity=10``: a point in a line of text."""
    return ", ".join(f"{k.split('.')[-1]}={v}" for k, v in point.items())


def _record(job: dict, outcome: dict, engine: str) -> dict:
    return {"index": job["index"], "name": job["name"], "point": job["point"], "status": outcome["status"],
            "key": job["key"], "engine": engine, "summary": outcome["summary"], "error": outcome["error"],
            "provenance": outcome["provenance"]}


def run_study(jobs: list[dict], engine, out: Path, *, fn: Callable[[dict], dict] = run_point,
              resume: bool = True, progress: bool = True, log: Callable[[str], None] = print) -> StudyRun:
    """Run ``jobs`` (each with ``index``, ``name``, ``point``, ``key`` and the task's options) on
    ``engine`` into ``out/NAME`` (module doc)."""
    out = Path(out)
    records: dict[int, dict] = {}
    todo = []
    for job in jobs:
        rec = read_record(out / job["name"]) if resume else None
        if reusable(rec, job["key"]):
            records[job["index"]] = {**rec, "from_store": True}
        else:
            todo.append(job)
    reused = [j["name"] for j in jobs if j["index"] in records]
    if reused:
        log(f"resume: {len(reused)} of {len(jobs)} points stored with the same scene hash and options, "
            f"skipped ({', '.join(reused)})")
    bar = None
    if progress and todo:
        try:
            from tqdm import tqdm

            bar = tqdm(total=len(todo), unit="point", desc=f"sweep ({engine.name})")
            log = bar.write
        except ImportError:  # a bare GPU machine: one line per point instead
            pass
    t0 = time.perf_counter()
    ran = []
    try:
        for n, (job, outcome) in enumerate(engine.run(todo, fn), start=1):
            rec = _record(job, outcome, engine.name)
            write_point(out / job["name"], rec, outcome.get("files") or {})
            records[job["index"]] = {**rec, "from_store": False}
            ran.append(job["name"])
            what = "ok" if rec["status"] == "ok" else f"FAILED ({rec['error']['type']}: {rec['error']['message']})"
            if bar is not None:
                bar.update(1)
                bar.set_postfix_str(f"failed {sum(r['status'] != 'ok' for r in records.values())}")
            log(f"[{n}/{len(todo)}] {job['name']} ({point_label(job['point'])}): {what}")
    finally:
        if bar is not None:
            bar.close()
    return StudyRun(records=[records[i] for i in sorted(records)], ran=ran, reused=reused,
                    wall_time=time.perf_counter() - t0)
