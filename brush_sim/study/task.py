"""One study point, as it runs in a worker (a local pool process or a Ray task).

:func:`run_point` takes a job (plain data: the resolved scene as a dict, its overrides for the
record, the run options) and
returns an outcome (plain data): the summary, the provenance and the bytes of every output file
(``summary.json``, ``wrench.npz``, ``maps.npz``, plots). The driver writes those files into the
study folder, so results land where the driver runs, also when the worker is another machine of a
Ray cluster. Any exception of the run (bad input found late, a health-guard stop, a numerical
failure) becomes a ``failed`` outcome with its type and message, so one point never stops the rest.
"""

from __future__ import annotations

import os
import tempfile
import traceback
from pathlib import Path

__all__ = ["run_point", "task_device", "failure"]


def task_device(device: str, *, pinned: bool, env: dict | None = None) -> tuple[str, str | None]:
    """The Warp device a task runs on and the card it was given (``CUDA_VISIBLE_DEVICES``).

    ``pinned``: the engine gave the task exactly one GPU and set ``CUDA_VISIBLE_DEVICES`` to it (Ray
    does for ``num_gpus=1``), so the only card the process can see is ``cuda:0``. Anything but one
    card id there is an error: two runs would share a card or the run would pick a wrong one.
    """
    env = os.environ if env is None else env
    visible = env.get("CUDA_VISIBLE_DEVICES")
    if not str(device).startswith("cuda"):
        return device, visible
    if not pinned:
        return device, visible
    ids = [v for v in (visible or "").split(",") if v.strip()]
    if len(ids) != 1:
        raise RuntimeError(f"expected the engine to pin this task to one GPU, but CUDA_VISIBLE_DEVICES={visible!r}")
    return "cuda:0", ids[0]


def failure(exc: BaseException, *, where: str) -> dict:
    """The ``error`` record of a failed point: exception type, first line of its message, where."""
    msg = str(exc).strip() or repr(exc)
    return {"type": type(exc).__name__, "message": msg, "where": where}


def _gpu_name(device: str) -> str | None:
    if not device.startswith("cuda"):
        return None
    try:
        import warp as wp

        return wp.get_device(device).name
    except Exception:  # noqa: BLE001 - the name is informative only
        return None


def run_point(job: dict) -> dict:
    """Run one point (module doc); never raises for a failure of the run itself."""
    device, card, scene = job["device"], None, None
    try:
        device, card = task_device(job["device"], pinned=job.get("pinned", False))
        from brush_sim.commands.run import write_outputs
        from brush_sim.dem.run import run_process
        from brush_sim.scene import load_scene

        scene = load_scene(job["scene"])  # the resolved scene (a dict: overrides applied by the driver)
        clamps = job.get("clamps")
        result = run_process(scene, device=device, sector_deg=job["sector"], max_time=job["max_time"],
                             progress=False, base_dir=job["base_dir"], clamps=clamps)
        plots = job["plots"] and scene.outputs.plots
        if plots:
            try:
                import matplotlib  # noqa: F401
            except ImportError:  # a bare GPU machine: no plots
                plots = False
        with tempfile.TemporaryDirectory(prefix="brush_point_") as tmp:
            prov = _provenance(job, scene, device, card)
            summary = write_outputs(result, Path(tmp), plots=plots, provenance=prov)
            files = {p.name: p.read_bytes() for p in sorted(Path(tmp).iterdir()) if p.is_file()}
        summary.pop("provenance", None)  # the point's record carries it once, beside the summary
        prov.pop("scene", None)  # ... and without the scene (summary.json has it; sweep.json stays small)
        status, error = "ok", None
    except Exception as exc:  # noqa: BLE001 - failure isolation: any run error is this point's record
        summary, files = None, {}
        status, error = "failed", failure(exc, where="run")
        error["traceback"] = traceback.format_exc(limit=6)
        prov = _provenance(job, scene, device, card)
        prov.pop("scene", None)
    return {"status": status, "summary": summary, "error": error, "files": files, "provenance": prov}


def _provenance(job: dict, scene, device, card) -> dict:
    """The worker's provenance of a point, with the resolved scene (as `brush-sim run` writes it into
    summary.json): host, device, card, GPU, process, versions."""
    from brush_sim.provenance import provenance

    extra = {"command": "brush-sim sweep", "point": job["point"], "sector_deg": job["sector"],
             "max_time": job["max_time"], "cuda_visible_devices": card, "gpu": _gpu_name(str(device)),
             "pid": os.getpid()}
    return provenance(scene=scene, overrides=job["overrides"], device=str(device), extra=extra)
