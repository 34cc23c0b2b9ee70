"""Test-run isolation for ROS: a unique ROS_DOMAIN_ID per run, discovery on localhost only.

Set before any test imports rclpy, and inherited by the subprocesses that
cross-process tests start, so parallel runs on one machine never see each other.
"""

from __future__ import annotations

import os
import random

import pytest

# DDS domain ids 0..101 are safe on Linux (port ranges); pick one per run unless the caller fixed it.
if "BRUSH_TEST_DOMAIN_FIXED" not in os.environ:
    os.environ["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 100))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
# Warp: keep kernel caches per user; quiet output in tests.
os.environ.setdefault("WARP_CACHE_PATH", os.path.expanduser("~/.cache/warp-brush-tests"))


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    """The ROS_DOMAIN_ID of this test run (also in os.environ for subprocesses)."""
    return int(os.environ["ROS_DOMAIN_ID"])


@pytest.fixture()
def rclpy_context():
    """A fresh rclpy context, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        yield ctx
    finally:
        if ctx.ok():
            rclpy.shutdown(context=ctx)


def pytest_collection_modifyitems(config, items):
    """ROS tests (marker ``ros``) get one rerun: their wall-clock pacing and DDS discovery can miss a
    bound once on a loaded 2-core CI machine. A rerun shows in the report ("R", "1 rerun"), and a
    test that fails twice still fails."""
    for item in items:
        if item.get_closest_marker("ros") is not None and item.get_closest_marker("flaky") is None:
            item.add_marker(pytest.mark.flaky(reruns=1, reruns_delay=1))
