"""numpy <-> ``sensor_msgs/msg/PointCloud2`` with named fields.

Writing packs named float32 fields (x, y, z, intensity, metric, ...) in the given
order; reading accepts any scalar PointField datatype (count 1), any point_step
padding, row padding (``row_step``) and either byte order, and returns native
arrays keyed by field name. Organised clouds (height > 1) keep their (rows, cols)
shape; unorganised ones are (N,).
"""

from __future__ import annotations

import sys
from typing import Any, Mapping

import numpy as np

from brush_msgs_py.stamps import to_stamp

__all__ = ["POINTFIELD_DTYPES", "arrays_to_pointcloud", "pointcloud_to_arrays",
           "pointcloud_dtype", "xyz_to_pointcloud", "pointcloud_to_xyz"]

# sensor_msgs/msg/PointField datatype constants -> numpy dtype (little endian)
POINTFIELD_DTYPES: dict[int, np.dtype] = {
    1: np.dtype("i1"), 2: np.dtype("u1"), 3: np.dtype("<i2"), 4: np.dtype("<u2"),
    5: np.dtype("<i4"), 6: np.dtype("<u4"), 7: np.dtype("<f4"), 8: np.dtype("<f8"),
}
_FLOAT32 = 7
_NATIVE_BIG = sys.byteorder == "big"


def arrays_to_pointcloud(fields: Mapping[str, Any], *, stamp: Any = None, frame_id: str = "",
                         is_dense: bool | None = None, msg: Any = None) -> Any:
    """A PointCloud2 with one float32 field per entry of ``fields`` (name -> array).

    All arrays have one shape: (N,) for an unorganised cloud (height 1) or
    (rows, cols) for an organised one. Any strides and byte order are accepted.
    ``is_dense`` None = True when no value is NaN or infinite.
    """
    from sensor_msgs.msg import PointCloud2, PointField

    if not fields:
        raise ValueError("point cloud: no fields given")
    arrays = {str(k): np.asarray(v) for k, v in fields.items()}
    shapes = {k: a.shape for k, a in arrays.items()}
    shape = next(iter(shapes.values()))
    if any(s != shape for s in shapes.values()) or len(shape) not in (1, 2):
        raise ValueError(f"point cloud: fields must share one shape (N,) or (rows, cols), got {shapes}")
    for k, a in arrays.items():
        if a.dtype.kind not in "fiub":
            raise ValueError(f"point cloud field {k!r}: dtype {a.dtype} is not numeric")
    rows, cols = (1, shape[0]) if len(shape) == 1 else shape
    dtype = np.dtype({"names": list(arrays), "formats": ["=f4"] * len(arrays)})
    packed = np.empty((rows, cols), dtype)
    for k, a in arrays.items():
        packed[k] = a.reshape(rows, cols)
    out = msg if msg is not None else PointCloud2()
    out.header.stamp = to_stamp(stamp)
    out.header.frame_id = frame_id
    out.height, out.width = int(rows), int(cols)
    out.fields = [PointField(name=k, offset=4 * i, datatype=_FLOAT32, count=1)
                  for i, k in enumerate(arrays)]
    out.is_bigendian = _NATIVE_BIG
    out.point_step = dtype.itemsize
    out.row_step = dtype.itemsize * cols
    out.data = packed.tobytes()
    if is_dense is None:
        is_dense = bool(all(np.isfinite(packed[k]).all() for k in arrays))
    out.is_dense = bool(is_dense)
    return out


def pointcloud_dtype(msg: Any) -> np.dtype:
    """The numpy structured dtype of one point of ``msg`` (itemsize = point_step)."""
    names, formats, offsets = [], [], []
    for f in msg.fields:
        if f.datatype not in POINTFIELD_DTYPES:
            raise ValueError(f"point cloud field {f.name!r}: unknown datatype {f.datatype}")
        if f.count != 1:
            raise ValueError(f"point cloud field {f.name!r}: count {f.count} (only 1 is supported)")
        base = POINTFIELD_DTYPES[f.datatype]
        names.append(f.name)
        formats.append(base.newbyteorder(">" if msg.is_bigendian else "<"))
        offsets.append(int(f.offset))
        if f.offset + base.itemsize > msg.point_step:
            raise ValueError(f"point cloud field {f.name!r}: offset {f.offset} + size "
                             f"{base.itemsize} exceeds point_step {msg.point_step}")
    return np.dtype({"names": names, "formats": formats, "offsets": offsets,
                     "itemsize": int(msg.point_step)})


def pointcloud_to_arrays(msg: Any) -> dict[str, np.ndarray]:
    """Field name -> native array, (N,) for height 1 else (height, width)."""
    dtype = pointcloud_dtype(msg)
    rows, cols = int(msg.height), int(msg.width)
    row_bytes = cols * int(msg.point_step)
    row_step = int(msg.row_step)
    if row_step < row_bytes:
        raise ValueError(f"point cloud: row_step {row_step} B is shorter than width x point_step "
                         f"({row_bytes} B)")
    buf = np.frombuffer(msg.data, dtype=np.uint8)
    need = row_step * (rows - 1) + row_bytes if rows else 0
    if buf.size < need:
        raise ValueError(f"point cloud {cols}x{rows}: data has {buf.size} B, needs {need} B")
    if rows == 0 or cols == 0:
        points = np.zeros((rows, cols), dtype)
    elif row_step == row_bytes:
        points = buf[: rows * row_bytes].view(dtype).reshape(rows, cols)
    else:
        rows_u8 = np.lib.stride_tricks.as_strided(buf, shape=(rows, row_bytes),
                                                  strides=(row_step, 1), writeable=False)
        points = np.ascontiguousarray(rows_u8).view(dtype).reshape(rows, cols)
    out = {}
    for name in dtype.names:
        field = points[name]
        a = field.astype(field.dtype.newbyteorder("="))  # copy, native order
        out[name] = a.reshape(-1) if rows == 1 else a
    return out


def xyz_to_pointcloud(xyz: Any, *, extra: Mapping[str, Any] | None = None, **kwargs: Any) -> Any:
    """A PointCloud2 from (N, 3) points [m] with fields x, y, z (+ ``extra`` (N,) fields)."""
    p = np.asarray(xyz)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"xyz: expected shape (N, 3), got {p.shape}")
    fields = {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2], **(extra or {})}
    return arrays_to_pointcloud(fields, **kwargs)


def pointcloud_to_xyz(msg: Any) -> np.ndarray:
    """(N, 3) float64 points [m] from the x, y, z fields (organised clouds are flattened)."""
    f = pointcloud_to_arrays(msg)
    missing = [k for k in "xyz" if k not in f]
    if missing:
        raise ValueError(f"point cloud: no field(s) {missing}; fields are {list(f)}")
    return np.stack([f[k].reshape(-1) for k in "xyz"], axis=1).astype(np.float64)
