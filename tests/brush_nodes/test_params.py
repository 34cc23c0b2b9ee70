"""Declared parameters: descriptors, refused values with reasons (old value stays), coercion."""

from __future__ import annotations

import math

import pytest

from brush_nodes.params import ParamSpec, check_value, coerce, declare
from brush_sim.errors import UserError

SPECS = (
    ParamSpec(name="rate", default=10.0, description="a rate", unit="Hz", low=0.1, high=100.0),
    ParamSpec(name="mode", default="a", description="a mode", choices=("a", "b")),
    ParamSpec(name="pitch", default=[1e-5, 1e-5], description="pitches", element=float, length=2,
              low=1e-7, high=1e-3, unit="m"),
    ParamSpec(name="names", default=[], description="names", element=str),
    ParamSpec(name="count", default=3, description="a count", low=1, high=10, read_only=True),
)


def test_check_value_without_ros():
    by = {s.name: s for s in SPECS}
    assert check_value(by["rate"], 5) is None  # int accepted for a float
    assert "must be finite" in check_value(by["rate"], math.nan)
    assert ">= 0.1" in check_value(by["rate"], 0.0)
    assert "expected one of a, b" in check_value(by["mode"], "c")
    assert "2 elements" in check_value(by["pitch"], [1e-5])
    assert "pitch[1]" in check_value(by["pitch"], [1e-5, 1.0])
    assert "expected int" in check_value(by["count"], 2.5)
    with pytest.raises(ValueError, match="default refused"):
        ParamSpec(name="x", default=-1.0, description="x", low=0.0)
    with pytest.raises(UserError, match="pitch"):
        coerce(SPECS, {"pitch": [1, 1e-5]})
    assert coerce(SPECS, {"rate": 5}) == {"rate": 5.0}
    with pytest.raises(UserError, match="unknown parameter 'nope'"):
        coerce(SPECS, {"nope": 1})


@pytest.mark.ros
def test_declare_refuses_bad_values_and_keeps_old(rclpy_context):
    import rclpy
    from rclpy.parameter import Parameter

    node = rclpy.create_node("params_test", context=rclpy_context)
    try:
        store = declare(node, SPECS)
        desc = node.describe_parameter("rate")
        assert "[Hz]" in desc.description and desc.floating_point_range[0].to_value == 100.0
        assert store.names == [] and store.count == 3
        seen = []
        store.on_change("rate", seen.append)
        for bad, why in ((1000.0, "range"), (math.nan, ""), ("fast", "")):
            res = node.set_parameters([Parameter("rate", value=bad)])[0]
            assert not res.successful and (why in res.reason)
            assert store.rate == 10.0 and node.get_parameter("rate").value == 10.0
        res = node.set_parameters([Parameter("mode", value="c")])[0]
        assert not res.successful and "one of a, b" in res.reason and store.mode == "a"
        res = node.set_parameters([Parameter("count", value=4)])[0]
        assert not res.successful and "read-only" in res.reason
        res = node.set_parameters([Parameter("pitch", value=[2e-5, 5.0])])[0]
        assert not res.successful and "pitch[1]" in res.reason and store.pitch == [1e-5, 1e-5]
        assert node.set_parameters([Parameter("rate", value=20.0)])[0].successful
        assert store.rate == 20.0 and seen == [20.0]
        assert node.set_parameters([Parameter("names", value=["x", "y"])])[0].successful
        assert store.names == ["x", "y"]
    finally:
        node.destroy_node()


@pytest.mark.ros
def test_startup_values_are_checked(rclpy_context):
    import rclpy
    from rclpy.parameter import Parameter

    node = rclpy.create_node("params_test2", context=rclpy_context,
                             parameter_overrides=[Parameter("rate", value=500.0)])
    try:
        with pytest.raises(UserError, match="rate"):
            declare(node, SPECS)
    finally:
        node.destroy_node()
    node = rclpy.create_node("params_test3", context=rclpy_context,
                             parameter_overrides=[Parameter("names", value=["a=1"]),
                                                  Parameter("rate", value=50.0)])
    try:
        store = declare(node, SPECS)
        assert store.names == ["a=1"] and store.rate == 50.0
    finally:
        node.destroy_node()
