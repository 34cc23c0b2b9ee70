"""Helpers for the brush_nodes ROS tests: spin an executor until a condition, collect messages."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any


def spin_until(executor: Any, cond: Callable[[], bool], timeout: float, step: float = 0.05) -> bool:
    """Spin ``executor`` until ``cond()`` is true or ``timeout`` wall seconds pass."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if cond():
            return True
        executor.spin_once(timeout_sec=step)
    return cond()


class Collector:
    """Subscribes to a contract topic and keeps every message."""

    def __init__(self, node: Any, key: str, *, depth: int | None = None):
        from brush_msgs_py.contract import TOPICS, message_class, qos_profile, qos_profile_for_class

        self.msgs: list[Any] = []
        qos = qos_profile(key) if depth is None else qos_profile_for_class(TOPICS[key].qos, depth=depth)
        self.sub = node.create_subscription(message_class(key), TOPICS[key].name, self.msgs.append, qos)
