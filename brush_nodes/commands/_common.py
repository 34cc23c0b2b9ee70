"""Helpers shared by the bag commands: topic arguments, byte sizes, rclpy start-up."""

from __future__ import annotations

import re
from typing import Any

from brush_sim.errors import UserError

__all__ = ["resolve_topic", "parse_size", "init_rclpy"]

_SIZE = re.compile(r"^\s*([0-9]*\.?[0-9]+)\s*([kKmMgG]i?)?[bB]?\s*$")


def resolve_topic(arg: str, namespace: str) -> str:
    """A topic argument as an absolute name: '/x' as is, a contract key (``wrench``) under
    ``namespace``, any other relative name under '/'."""
    from brush_msgs_py.contract import TOPICS, topic_name

    if arg.startswith("/"):
        return arg
    if arg in TOPICS:
        return topic_name(arg, namespace)
    return "/" + arg


def parse_size(text: str) -> int:
    """Bytes from '1048576', '512k', '1.5M', '2GiB' (k = 1024)."""
    m = _SIZE.match(str(text))
    if not m:
        raise UserError(f"size {text!r}: expected a number of bytes with optional k/M/G suffix")
    mult = {"": 1, "k": 1024, "m": 1024**2, "g": 1024**3}[(m.group(2) or "")[:1].lower()]
    return int(float(m.group(1)) * mult)


def init_rclpy() -> Any:
    """A fresh rclpy Context with rclpy's signal handlers off (the command installs its own,
    so SIGINT and SIGTERM finish files instead of tearing the context down mid-write)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    return ctx
