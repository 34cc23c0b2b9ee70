"""numpy <-> sensor_msgs/PointCloud2: named float32 fields, strides, byte order, padding."""

from __future__ import annotations

import numpy as np
import pytest

from brush_msgs_py.pointcloud import (arrays_to_pointcloud, pointcloud_to_arrays,
                                      pointcloud_to_xyz, xyz_to_pointcloud)

rng = np.random.default_rng(11)


def test_unorganised_round_trip_and_layout():
    xyz = rng.normal(size=(50, 3))  # float64 in, float32 on the wire; columns are strided views
    metric = rng.uniform(size=50)
    msg = xyz_to_pointcloud(xyz, extra={"metric": metric}, frame_id="brush_tool", stamp=3)
    assert (msg.height, msg.width, msg.point_step, msg.row_step) == (1, 50, 16, 800)
    assert [(f.name, f.offset, f.datatype, f.count) for f in msg.fields] == [
        ("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1), ("metric", 12, 7, 1)]
    expect = np.column_stack([xyz, metric]).astype("<f4").tobytes()
    assert bytes(msg.data) == expect and msg.is_dense and not msg.is_bigendian
    out = pointcloud_to_arrays(msg)
    assert list(out) == ["x", "y", "z", "metric"]
    np.testing.assert_array_equal(out["metric"], metric.astype(np.float32))
    np.testing.assert_array_equal(pointcloud_to_xyz(msg), xyz.astype(np.float32).astype(np.float64))


def test_organised_and_non_contiguous():
    z = rng.normal(size=(8, 10)).astype(np.float32)[::2, ::-1]
    x = np.broadcast_to(np.arange(10, dtype=np.float32), (4, 10))  # zero-stride view
    msg = arrays_to_pointcloud({"x": x, "z": z})
    assert (msg.height, msg.width) == (4, 10)
    out = pointcloud_to_arrays(msg)
    np.testing.assert_array_equal(out["z"], z)
    np.testing.assert_array_equal(out["x"], x)
    nan = arrays_to_pointcloud({"z": np.array([1.0, np.nan])})
    assert not nan.is_dense


def test_big_endian_padded_foreign_cloud():
    """A cloud as another driver might send it: big endian, mixed types, point and row padding."""
    from sensor_msgs.msg import PointCloud2, PointField

    n_rows, n_cols = 2, 3
    x = np.arange(6, dtype=np.float32).reshape(2, 3) * 0.5
    z = -np.arange(6, dtype=np.float32).reshape(2, 3)
    inten = (np.arange(6, dtype=np.uint16) * 1000).reshape(2, 3)
    rows = []
    for r in range(n_rows):
        row = b""
        for c in range(n_cols):
            # x f4 @0, 4 pad bytes, z f4 @8, intensity u2 @12, 2 pad -> point_step 16
            # (slices, not scalars: numpy scalars are always native-endian)
            row += (x[r, c:c + 1].astype(">f4").tobytes() + b"\xab" * 4
                    + z[r, c:c + 1].astype(">f4").tobytes()
                    + inten[r, c:c + 1].astype(">u2").tobytes() + b"\xcd\xcd")
        rows.append(row + b"\x00" * 5)  # row padding
    msg = PointCloud2(height=n_rows, width=n_cols, is_bigendian=True, point_step=16,
                      row_step=n_cols * 16 + 5, data=b"".join(rows), fields=[
                          PointField(name="x", offset=0, datatype=7, count=1),
                          PointField(name="z", offset=8, datatype=7, count=1),
                          PointField(name="intensity", offset=12, datatype=4, count=1)])
    out = pointcloud_to_arrays(msg)
    np.testing.assert_array_equal(out["x"], x)
    np.testing.assert_array_equal(out["z"], z)
    assert out["intensity"].dtype == np.uint16 and out["intensity"].dtype.isnative
    np.testing.assert_array_equal(out["intensity"], inten)


def test_bad_clouds():
    from sensor_msgs.msg import PointCloud2, PointField

    with pytest.raises(ValueError, match="share one shape"):
        arrays_to_pointcloud({"x": np.zeros(3), "y": np.zeros(4)})
    f = [PointField(name="x", offset=0, datatype=7, count=1)]
    with pytest.raises(ValueError, match="needs 12 B"):
        pointcloud_to_arrays(PointCloud2(height=1, width=3, point_step=4, row_step=12,
                                         fields=f, data=b"\0" * 8))
    with pytest.raises(ValueError, match="exceeds point_step"):
        pointcloud_to_arrays(PointCloud2(height=1, width=1, point_step=2, row_step=2,
                                         fields=f, data=b"\0" * 2))
    with pytest.raises(ValueError, match="no field"):
        pointcloud_to_xyz(arrays_to_pointcloud({"x": np.zeros(2)}))
