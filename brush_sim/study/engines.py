"""Where a study's points run: a local process pool (default) or Ray (``brush-cell[ray]``).

An engine's :meth:`run` takes jobs and a task function (:func:`brush_sim.study.task.run_point`) and
yields ``(job, outcome)`` as points finish, in any order. A task that raises, or a worker that is
lost (killed, out of memory, a node gone), gives a ``failed`` outcome for its point; the others go on.

Ray: every point is one task with its resources declared, ``num_cpus=1`` on the CPU, and on
``--device cuda`` also ``num_gpus=1``: Ray then runs at most one point per card and sets
``CUDA_VISIBLE_DEVICES`` of the task to that card, and the task's run uses ``cuda:0``
(:func:`brush_sim.study.task.task_device`). GPU tasks use a fresh worker process each
(``max_calls=1``), so a process never carries a CUDA context of another card into its next task.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator

from brush_sim.errors import UserError
from brush_sim.study.task import failure

__all__ = ["PoolEngine", "RayEngine", "make_engine", "default_jobs", "check_gpus", "ENGINES"]

ENGINES = ("pool", "ray")


def _lost(exc: BaseException, what: str) -> dict:
    err = failure(exc, where=what)
    return {"status": "failed", "summary": None, "error": err, "files": {}, "provenance": None}


class PoolEngine:
    """A local pool of ``jobs`` spawned processes (``jobs`` 1: in this process, one after another)."""

    name = "pool"

    def __init__(self, *, jobs: int = 1):
        self.jobs = jobs
        self.workers = jobs

    def describe(self) -> dict:
        return {"engine": "pool", "workers": self.jobs}

    def run(self, jobs: list[dict], fn: Callable[[dict], dict]) -> Iterator[tuple[dict, dict]]:
        if self.jobs <= 1 or len(jobs) <= 1:
            for job in jobs:
                try:
                    yield job, fn(job)
                except Exception as exc:  # noqa: BLE001 - failure isolation
                    yield job, _lost(exc, "task")
            return
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor, as_completed
        from concurrent.futures.process import BrokenProcessPool

        pool = ProcessPoolExecutor(max_workers=self.jobs, mp_context=mp.get_context("spawn"))
        try:
            futures = {pool.submit(fn, job): job for job in jobs}
            for fut in as_completed(futures):
                try:
                    out = fut.result()
                except BrokenProcessPool as exc:
                    out = _lost(exc, "lost worker (a pool process died; the pool stops with it)")
                except Exception as exc:  # noqa: BLE001 - failure isolation
                    out = _lost(exc, "task")
                yield futures[fut], out
        finally:
            # on Ctrl-C or an error of the driver the points not started are dropped, not run unseen
            pool.shutdown(wait=True, cancel_futures=True)


def _check_reachable(address: str, timeout: float = 5.0) -> None:
    """`UserError` when nothing listens at a HOST:PORT address (ray.init would wait for minutes)."""
    import socket

    host, sep, port = address.rpartition(":")
    if not sep or "://" in address or not port.isdigit():
        return  # "auto", ray:// client addresses: Ray resolves and reports those itself
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise UserError(f"--address {address}: no Ray cluster answers there ({exc.strerror or exc}); start its "
                        f"head with `ray start --head --port={port}` (docs/studies.md)") from None


def check_gpus(resources: dict, device: str, address: str | None) -> None:
    """`UserError` when ``--device cuda`` asks for GPUs that the Ray cluster does not have (its tasks
    would wait for ever)."""
    if str(device).startswith("cuda") and resources.get("GPU", 0) < 1:
        where = f"the Ray cluster at {address}" if address else "the local Ray instance"
        raise UserError(f"--device {device} --engine ray: {where} has no GPUs (resources: "
                        f"{ {k: v for k, v in resources.items() if k in ('CPU', 'GPU')} }); start the "
                        f"workers with GPUs or use --device cpu")


class RayEngine:
    """Ray tasks (module doc): ``address`` None starts a local instance with ``jobs`` CPUs (and the
    GPUs Ray finds); an address joins that cluster. A driver already connected (``ray.init`` called
    before) is used as it is and left connected."""

    name = "ray"

    def __init__(self, *, address: str | None = None, jobs: int | None = None, device: str = "cpu",
                 retries: int = 1):
        try:
            import ray  # noqa: F401
        except ImportError:
            raise UserError("--engine ray: Ray is not installed; pip install 'brush-cell[ray]' "
                            "(or use --engine pool)") from None
        self.address, self.jobs, self.device, self.retries = address, jobs, device, retries
        self._started = False
        self.startup_s = 0.0
        self.workers = None

    def start(self) -> None:
        """Connect (or start the local instance) and check the resources the points need."""
        import ray

        t0 = time.perf_counter()
        if self.address:
            _check_reachable(self.address)  # also when connected already: a wrong address is an error
        if not ray.is_initialized():
            # worker output (Warp's module messages) stays in the Ray logs; each point's outcome
            # carries its error, and the driver prints one line per finished point
            kw = {"log_to_driver": False, "logging_level": "WARNING"}
            if self.address:
                try:
                    ray.init(address=self.address, **kw)  # the cluster's resources, as its nodes declared them
                except (ConnectionError, RuntimeError, ValueError) as exc:
                    first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
                    raise UserError(f"--address {self.address}: cannot join the Ray cluster ({first}); start it "
                                    f"with `ray start --head` (docs/studies.md) or leave --address out") from None
            elif str(self.device).startswith("cuda"):
                # all CPUs and the GPUs Ray finds: the cards bound the parallel points
                ray.init(include_dashboard=False, **kw)
            else:
                ray.init(num_cpus=self.jobs, include_dashboard=False, **kw)
            self._started = True
        self.startup_s = time.perf_counter() - t0
        resources = ray.cluster_resources()
        check_gpus(resources, self.device, self.address)
        gpu = str(self.device).startswith("cuda")
        self.workers = int(resources.get("GPU" if gpu else "CPU", 0))

    def describe(self) -> dict:
        import ray

        return {"engine": "ray", "ray": ray.__version__, "address": self.address or "local",
                "workers": self.workers, "startup_s": round(self.startup_s, 3),
                "nodes": len([n for n in ray.nodes() if n.get("Alive")]) if ray.is_initialized() else None}

    def task_options(self) -> dict:
        """Resources of one point's task (module doc)."""
        if str(self.device).startswith("cuda"):
            return {"num_cpus": 1, "num_gpus": 1, "max_calls": 1, "max_retries": self.retries}
        return {"num_cpus": 1, "num_gpus": 0, "max_retries": self.retries}

    def run(self, jobs: list[dict], fn: Callable[[dict], dict]) -> Iterator[tuple[dict, dict]]:
        import ray

        if self.workers is None:
            self.start()
        pinned = str(self.device).startswith("cuda")
        remote = ray.remote(**self.task_options())(fn)
        refs = {remote.remote({**job, "pinned": pinned}): job for job in jobs}
        pending = list(refs)
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    try:
                        out = ray.get(ref)
                    except ray.exceptions.RayTaskError as exc:  # the task function itself raised
                        out = _lost(exc.cause if getattr(exc, "cause", None) else exc, "task")
                    except ray.exceptions.RayError as exc:  # lost worker or node, object lost, ...
                        out = _lost(exc, f"lost worker ({type(exc).__name__}, after {self.retries} retries)")
                    yield refs[ref], out
        finally:
            for ref in pending:  # the driver stops early (Ctrl-C, an error): no orphan tasks
                ray.cancel(ref, force=True)

    def close(self) -> None:
        import ray

        if self._started and ray.is_initialized():
            ray.shutdown()
        self._started = False


def make_engine(name: str, *, jobs: int, device: str, address: str | None = None, retries: int = 1):
    """The engine ``--engine`` names; ``UserError`` for any other."""
    if name == "pool":
        if address:
            raise UserError(f"--address {address}: only with --engine ray")
        return PoolEngine(jobs=jobs)
    if name == "ray":
        return RayEngine(address=address, jobs=jobs, device=device, retries=retries)
    raise UserError(f"--engine {name}: expected one of {', '.join(ENGINES)}")


def default_jobs(device: str) -> int:
    """Parallel points on this machine: half the CPU cores on the CPU (a run uses a core and the
    machine keeps some), one on a GPU (the pool has no per-card placement)."""
    return 1 if str(device).startswith("cuda") else max(1, (os.cpu_count() or 2) // 2)
