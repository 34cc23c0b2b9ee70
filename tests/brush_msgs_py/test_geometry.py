"""Wrench, PoseArray, MapMetaData conversions and the direction quaternions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from brush_msgs_py.contract import DYNAMOMETER_FRAME
from brush_msgs_py.geometry import (GridInfo, directions_to_quaternions, map_metadata,
                                    map_metadata_to_grid, msg_to_wrench, pose_array_to_numpy,
                                    poses_to_pose_array, quaternions_to_directions, wrench_to_msg)


def test_wrench_round_trip():
    msg = wrench_to_msg([1.5, -2.0, 30.25], [0.1, 0.2, -0.3], stamp=-1_700_000_000)
    assert msg.header.frame_id == DYNAMOMETER_FRAME
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (-2, 300_000_000)
    assert (msg.wrench.force.z, msg.wrench.torque.x) == (30.25, 0.1)
    f, t, ns = msg_to_wrench(msg)
    np.testing.assert_array_equal(f, [1.5, -2.0, 30.25])
    np.testing.assert_array_equal(t, [0.1, 0.2, -0.3])
    assert ns == -1_700_000_000
    with pytest.raises(ValueError, match="3 components"):
        wrench_to_msg([1.0, 2.0])


def test_directions_match_scipy_rotations():
    rng = np.random.default_rng(3)
    d = rng.normal(size=(20, 3))
    d = np.vstack([d, [[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    q = directions_to_quaternions(d)
    rotated = Rotation.from_quat(q).apply([1.0, 0.0, 0.0])  # scipy uses xyzw too
    np.testing.assert_allclose(rotated, d / np.linalg.norm(d, axis=1, keepdims=True), atol=1e-12)
    np.testing.assert_allclose(quaternions_to_directions(q), rotated, atol=1e-12)


def test_pose_array_round_trip():
    p = np.array([[0.01, 0.02, 0.03], [-0.5, 0.0, 2.0]])
    q = np.array([[0.0, 0.0, 2.0, 0.0], [0.0, 0.0, 0.0, 1.0]])  # first one not unit
    msg = poses_to_pose_array(p, q, frame_id="brush_tool", stamp=5)
    pp, qq = pose_array_to_numpy(msg)
    np.testing.assert_array_equal(pp, p)
    np.testing.assert_array_equal(qq, [[0, 0, 1, 0], [0, 0, 0, 1]])
    empty = pose_array_to_numpy(poses_to_pose_array(np.zeros((0, 3))))
    assert empty[0].shape == (0, 3) and empty[1].shape == (0, 4)


def test_map_metadata_round_trip():
    g = GridInfo(resolution=0.25e-3, width=640, height=400, origin=(-0.08, -0.05, 0.0))
    msg = map_metadata(g)
    back = map_metadata_to_grid(msg)
    assert (back.width, back.height, back.origin) == (640, 400, g.origin)
    assert back.resolution == pytest.approx(0.25e-3, rel=1e-7)  # float32 on the wire
    with pytest.raises(ValueError, match="resolution"):
        map_metadata(GridInfo(resolution=0.0, width=1, height=1))
