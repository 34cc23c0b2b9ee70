"""Spinning nodes until a signal, a duration or a condition (used by the launcher and node processes).

Its own module so that ``launcher`` and ``node_common`` both import it and not each other.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

__all__ = ["spin_until_signal"]


class _StopOnSignal:
    """Sets ``event`` on SIGINT/SIGTERM while active (main thread only), restores handlers after."""

    def __init__(self, event: threading.Event):
        self.event = event
        self._old: dict[int, Any] = {}

    def __enter__(self) -> "_StopOnSignal":
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, lambda *_: self.event.set())
        return self

    def __exit__(self, *exc: Any) -> None:
        for sig, handler in self._old.items():
            signal.signal(sig, handler)


def spin_until_signal(nodes: Iterable[Any], *, threads: int = 2, context: Any = None,
                      duration: float = 0.0, until: Callable[[], bool] | None = None,
                      stop: threading.Event | None = None) -> str:
    """Spin ``nodes`` on a MultiThreadedExecutor until a signal, ``duration`` [s wall], ``until()``
    or ``stop``; returns why it stopped ('signal', 'duration', 'until', 'shutdown').

    The executor spins in a background thread (``executor.spin()``); this thread watches the stop
    conditions (signals are delivered here) and shuts the executor down, which waits for the
    running callbacks.
    """
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor

    stop = stop or threading.Event()
    executor = MultiThreadedExecutor(num_threads=max(int(threads), 1), context=context)
    for n in nodes:
        executor.add_node(n)
    failure: list[BaseException] = []

    def spin() -> None:
        try:
            executor.spin()
        except ExternalShutdownException:
            pass
        except BaseException as exc:  # a callback raised: stop everything, re-raise below
            failure.append(exc)
        finally:
            stop.set()

    spinner = threading.Thread(target=spin, name="brush-executor", daemon=True)
    t_end = time.monotonic() + duration if duration > 0 else None
    why = "shutdown"
    with _StopOnSignal(stop):
        spinner.start()
        try:
            while True:
                if stop.wait(0.05):
                    why = "signal" if executor.context.ok() and not failure else "shutdown"
                    break
                if t_end is not None and time.monotonic() >= t_end:
                    why = "duration"
                    break
                if until is not None and until():
                    why = "until"
                    break
        except KeyboardInterrupt:
            why = "signal"
        finally:
            executor.shutdown(timeout_sec=5.0)
            spinner.join(timeout=5.0)
    if failure:
        raise failure[0]
    return why
