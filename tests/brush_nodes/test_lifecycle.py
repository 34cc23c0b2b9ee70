"""Managed nodes: every lifecycle transition of the twin and the vision node, the ROS services,
and the launcher's bring-up."""

from __future__ import annotations

import time

import pytest

from tests.brush_nodes._fake_twin import FakeTwin
from tests.brush_nodes._ros_helpers import spin_until

pytestmark = pytest.mark.ros


def _steady(get, seconds=0.3):
    """get() twice, ``seconds`` apart."""
    a = get()
    time.sleep(seconds)
    return a, get()


def test_twin_lifecycle_every_transition(rclpy_context):
    from rclpy.lifecycle import TransitionCallbackReturn as R
    from rclpy.parameter import Parameter

    from brush_nodes.lifecycle import lifecycle_state
    from brush_nodes.twin_node import TwinNode

    n0 = len(FakeTwin.instances)
    node = TwinNode(context=rclpy_context, twin_factory=FakeTwin, parameter_overrides=[
        Parameter("autostart", value=False), Parameter("input", value="program"), Parameter("chunk", value=0.001)])
    try:
        assert lifecycle_state(node) == "unconfigured" and node.twin is None
        assert node.trigger_configure() == R.SUCCESS            # builds the twin, returns when built
        assert lifecycle_state(node) == "inactive" and node.twin is not None and node.ready.is_set()
        assert len(FakeTwin.instances) == n0 + 1
        a, b = _steady(lambda: node.twin.sim_time)
        assert a == b == 0.0                                    # inactive: sim time held
        assert node.trigger_activate() == R.SUCCESS
        assert lifecycle_state(node) == "active"
        t_end = time.monotonic() + 10
        while node.twin.sim_time < 0.005 and time.monotonic() < t_end:
            time.sleep(0.02)
        assert node.twin.sim_time >= 0.005                      # active: advances
        assert node.trigger_deactivate() == R.SUCCESS
        time.sleep(0.2)                                         # the running chunk ends
        a, b = _steady(lambda: node.twin.sim_time)
        assert a == b > 0 and lifecycle_state(node) == "inactive"
        assert dict(node.metric_values())["lifecycle_state"] == "inactive"
        assert node.trigger_activate() == R.SUCCESS             # resumes where it held
        t_end = time.monotonic() + 10
        while node.twin.sim_time <= b and time.monotonic() < t_end:
            time.sleep(0.02)
        assert node.twin.sim_time > b
        assert node.trigger_deactivate() == R.SUCCESS
        assert node.trigger_cleanup() == R.SUCCESS              # frees the twin, stops the worker
        assert lifecycle_state(node) == "unconfigured" and node.twin is None
        assert not node._worker.is_alive() and node.chunks == 0
        assert node.trigger_configure() == R.SUCCESS            # a fresh twin
        assert len(FakeTwin.instances) == n0 + 2 and node.twin.sim_time == 0.0
        assert node.trigger_shutdown() == R.SUCCESS
        assert lifecycle_state(node) == "finalized" and not node._worker.is_alive()
    finally:
        node.close()
        node.destroy_node()


def test_twin_lifecycle_through_the_ros_services(rclpy_context):
    import rclpy
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.parameter import Parameter

    from brush_nodes.twin_node import TwinNode

    node = TwinNode(context=rclpy_context, twin_factory=FakeTwin,
                    parameter_overrides=[Parameter("autostart", value=False)])
    probe = rclpy.create_node("probe", context=rclpy_context)
    ex = MultiThreadedExecutor(num_threads=3, context=rclpy_context)
    ex.add_node(node)
    ex.add_node(probe)
    change = probe.create_client(ChangeState, "/brush_cell/twin/change_state")
    get = probe.create_client(GetState, "/brush_cell/twin/get_state")
    try:
        assert spin_until(ex, lambda: change.service_is_ready() and get.service_is_ready(), 20.0)
        for tid, label in ((Transition.TRANSITION_CONFIGURE, "inactive"),
                           (Transition.TRANSITION_ACTIVATE, "active")):
            fut = change.call_async(ChangeState.Request(transition=Transition(id=tid)))
            assert spin_until(ex, fut.done, 20.0) and fut.result().success
            fut = get.call_async(GetState.Request())
            assert spin_until(ex, fut.done, 20.0) and fut.result().current_state.label == label
        t0 = node.twin.sim_time
        assert spin_until(ex, lambda: node.twin.sim_time > t0, 10.0)
    finally:
        node.close()
        ex.shutdown()
        node.destroy_node()
        probe.destroy_node()


def test_vision_lifecycle_and_launcher_bring_up(rclpy_context):
    import numpy as np
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.lifecycle import TransitionCallbackReturn as R

    import rclpy
    from brush_msgs_py.contract import TOPICS, message_class, qos_profile
    from brush_msgs_py.image import array_to_image
    from brush_nodes.launcher import bring_up_nodes, build_nodes, close_nodes, load_launch_config
    from brush_nodes.lifecycle import lifecycle_state

    cfg = load_launch_config({"use_sim_time": False, "nodes": {
        "vision": {"kind": "vision"},
        "vision_idle": {"kind": "vision", "parameters": {"autostart": False}},
        "robot": {"kind": "robot_emulator", "parameters": {"rate": 50.0}}}})
    nodes = build_nodes(cfg, context=rclpy_context)
    vision, idle, robot = nodes
    probe = rclpy.create_node("probe", context=rclpy_context, namespace="/brush_cell")
    pub = probe.create_publisher(message_class("llts_heightmap"), TOPICS["llts_heightmap"].name,
                                 qos_profile("llts_heightmap"))
    ex = MultiThreadedExecutor(num_threads=3, context=rclpy_context)
    for n in nodes + [probe]:
        ex.add_node(n)
    bad = array_to_image(np.zeros((4, 4), np.uint8), "mono8")   # refused when processed
    try:
        assert lifecycle_state(vision) == lifecycle_state(idle) == "unconfigured"
        assert lifecycle_state(robot) == "unmanaged"
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 2, 20.0)
        pub.publish(bad)
        spin_until(ex, lambda: False, 0.5)
        assert vision.rejects.total == 0 and idle.rejects.total == 0   # unconfigured: input ignored
        bring_up_nodes(cfg, nodes)
        assert lifecycle_state(vision) == "active" and lifecycle_state(idle) == "unconfigured"
        pub.publish(bad)
        assert spin_until(ex, lambda: vision.rejects.total >= 1, 10.0)
        assert idle.rejects.total == 0
        assert vision.trigger_deactivate() == R.SUCCESS
        n = vision.rejects.total
        pub.publish(bad)
        spin_until(ex, lambda: False, 0.5)
        assert vision.rejects.total == n                        # inactive: input ignored
        assert vision.trigger_cleanup() == R.SUCCESS
        assert vision.rejects.total == 0 and lifecycle_state(vision) == "unconfigured"
        assert vision.trigger_configure() == R.SUCCESS and vision.trigger_activate() == R.SUCCESS
        pub.publish(bad)
        assert spin_until(ex, lambda: vision.rejects.total >= 1, 10.0)
    finally:
        ex.shutdown()
        close_nodes(nodes)
        probe.destroy_node()
