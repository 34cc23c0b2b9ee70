"""numpy <-> ``sensor_msgs/msg/Image`` (32FC1, 64FC1, mono8, mono16, rgb8, bgr8, rgba8).

Arrays are (rows, cols) for one channel and (rows, cols, channels) otherwise, row 0
first (image top). Writing accepts any strides and byte order (non-contiguous and
big-endian input are copied into native little-endian rows); reading honours the
message's ``step`` (row padding) and ``is_bigendian`` and returns a native-endian
array. Also :func:`colormap_rgb8`, the rgb8 preview of a scalar map (DESIGN "Viewing").
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np

from brush_msgs_py.stamps import to_stamp

__all__ = ["ENCODINGS", "array_to_image", "image_to_array", "colormap_rgb8"]

#: encoding -> (numpy dtype of one channel, channel count)
ENCODINGS: dict[str, tuple[np.dtype, int]] = {
    "32FC1": (np.dtype(np.float32), 1),
    "64FC1": (np.dtype(np.float64), 1),
    "mono8": (np.dtype(np.uint8), 1),
    "8UC1": (np.dtype(np.uint8), 1),
    "mono16": (np.dtype(np.uint16), 1),
    "16UC1": (np.dtype(np.uint16), 1),
    "rgb8": (np.dtype(np.uint8), 3),
    "bgr8": (np.dtype(np.uint8), 3),
    "rgba8": (np.dtype(np.uint8), 4),
}

_NATIVE_BIG = sys.byteorder == "big"


def _encoding(encoding: str) -> tuple[np.dtype, int]:
    try:
        return ENCODINGS[encoding]
    except KeyError:
        raise ValueError(f"image encoding {encoding!r} is not supported; "
                         f"supported: {', '.join(ENCODINGS)}") from None


def array_to_image(array: Any, encoding: str, *, stamp: Any = None, frame_id: str = "",
                   step: int | None = None, msg: Any = None) -> Any:
    """A ``sensor_msgs/msg/Image`` holding ``array``.

    ``array``: (rows, cols) or, for multi-channel encodings, (rows, cols, channels);
    any strides or byte order; values are cast to the encoding's dtype only when
    that is lossless in kind (float -> float, int -> int), else a ValueError.
    ``stamp``: ``builtin_interfaces/Time``, integer ns, or None (zero).
    ``step``: row length in bytes (>= cols * channels * itemsize) to pad rows as some
    drivers do; None = tightly packed. ``msg``: an Image to fill instead of a new one.
    """
    from sensor_msgs.msg import Image

    dtype, channels = _encoding(encoding)
    a = np.asarray(array)
    want_ndim = 2 if channels == 1 else 3
    if a.ndim == 3 and channels == 1 and a.shape[2] == 1:
        a = a[:, :, 0]
    if a.ndim != want_ndim or (channels > 1 and a.shape[2] != channels):
        shape = "(rows, cols)" if channels == 1 else f"(rows, cols, {channels})"
        raise ValueError(f"image {encoding}: array shape {a.shape} does not match {shape}")
    if a.dtype.kind != dtype.kind and not (a.dtype.kind in "iub" and dtype.kind in "iu"):
        raise ValueError(f"image {encoding}: array dtype {a.dtype} cannot become {dtype} "
                         "without a change of kind; convert it first")
    a = np.ascontiguousarray(a, dtype=dtype.newbyteorder("="))
    rows, cols = a.shape[:2]
    row_bytes = cols * channels * dtype.itemsize
    if step is None:
        step = row_bytes
    if step < row_bytes:
        raise ValueError(f"image {encoding}: step {step} B is shorter than a row ({row_bytes} B)")
    if step == row_bytes:
        data = a.tobytes()
    else:
        padded = np.zeros((rows, step), np.uint8)
        padded[:, :row_bytes] = a.reshape(rows, row_bytes // dtype.itemsize).view(np.uint8)
        data = padded.tobytes()
    out = msg if msg is not None else Image()
    out.header.stamp = to_stamp(stamp)
    out.header.frame_id = frame_id
    out.height, out.width = int(rows), int(cols)
    out.encoding = encoding
    out.is_bigendian = 1 if _NATIVE_BIG else 0
    out.step = int(step)
    out.data = data
    return out


def image_to_array(msg: Any, *, copy: bool = True) -> np.ndarray:
    """The pixels of a ``sensor_msgs/msg/Image`` as a native-endian array.

    Shape (height, width) for one channel, (height, width, channels) otherwise.
    Row padding (``step`` > width * pixel size) is dropped. ``copy=False`` returns a
    read-only view of the message buffer where no byte swap or padding removal
    forces a copy. Raises ValueError for an unknown encoding or too little data.
    """
    dtype, channels = _encoding(msg.encoding)
    rows, cols, step = int(msg.height), int(msg.width), int(msg.step)
    row_bytes = cols * channels * dtype.itemsize
    if step < row_bytes:
        raise ValueError(f"image {msg.encoding} {cols}x{rows}: step {step} B is shorter than "
                         f"a row ({row_bytes} B)")
    buf = np.frombuffer(msg.data, dtype=np.uint8)
    need = step * (rows - 1) + row_bytes if rows else 0
    if buf.size < need:
        raise ValueError(f"image {msg.encoding} {cols}x{rows}, step {step}: data has {buf.size} B, "
                         f"needs {need} B")
    src = dtype.newbyteorder(">" if msg.is_bigendian else "<")
    if rows == 0 or cols == 0:
        shape = (rows, cols) if channels == 1 else (rows, cols, channels)
        return np.zeros(shape, dtype)
    if step == row_bytes:
        rows_view = buf[: rows * row_bytes].reshape(rows, row_bytes)
    else:  # drop the row padding
        rows_view = np.ascontiguousarray(np.lib.stride_tricks.as_strided(
            buf, shape=(rows, row_bytes), strides=(step, 1), writeable=False))
    a = rows_view.view(src).reshape((rows, cols) if channels == 1 else (rows, cols, channels))
    if not src.isnative:
        return a.astype(dtype.newbyteorder("="))
    return a.copy() if copy else a


_LUTS: dict[str, np.ndarray] = {}


def colormap_rgb8(values: Any, *, vmin: float = 0.0, vmax: float | None = None,
                  cmap: str = "viridis") -> tuple[np.ndarray, float, float]:
    """A colour-mapped (rows, cols, 3) uint8 preview of a scalar map.

    ``values``: (rows, cols) float, any unit; NaN is drawn black. ``vmax`` None = the
    map's finite maximum (at least vmin + tiny). Returns (rgb, vmin, vmax) so the
    scale can be published beside the preview (the twin puts it in its metrics).
    """
    a = np.asarray(values, dtype=np.float64)
    if a.ndim != 2:
        raise ValueError(f"colormap_rgb8: values must be (rows, cols), got shape {a.shape}")
    finite = np.isfinite(a)
    if vmax is None:
        vmax = float(a[finite].max()) if finite.any() else vmin + 1.0
    if not vmax > vmin:
        vmax = vmin + max(abs(vmin) * 1e-12, 1e-30)
    if cmap not in _LUTS:
        import matplotlib

        lut = matplotlib.colormaps[cmap](np.linspace(0.0, 1.0, 256))[:, :3]
        _LUTS[cmap] = np.round(lut * 255.0).astype(np.uint8)
    idx = np.clip((np.where(finite, a, vmin) - vmin) / (vmax - vmin) * 255.0, 0, 255)
    rgb = _LUTS[cmap][idx.astype(np.intp)]
    rgb[~finite] = 0
    return rgb, float(vmin), float(vmax)
