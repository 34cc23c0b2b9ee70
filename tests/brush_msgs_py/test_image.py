"""numpy <-> sensor_msgs/Image: round trips, strides, byte order, row padding, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from brush_msgs_py.image import array_to_image, colormap_rgb8, image_to_array

rng = np.random.default_rng(7)


@pytest.mark.parametrize("encoding, array", [
    ("32FC1", rng.normal(size=(5, 7)).astype(np.float32)),
    ("mono8", rng.integers(0, 256, size=(4, 9), dtype=np.uint8)),
    ("rgb8", rng.integers(0, 256, size=(3, 5, 3), dtype=np.uint8)),
    ("mono16", rng.integers(0, 65536, size=(3, 4), dtype=np.uint16)),
])
def test_round_trip_exact(encoding, array):
    msg = array_to_image(array, encoding, stamp=1_500_000_001, frame_id="workpiece")
    assert (msg.height, msg.width, msg.encoding) == (array.shape[0], array.shape[1], encoding)
    assert msg.step == array.shape[1] * array.itemsize * (3 if array.ndim == 3 else 1)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (1, 500_000_001)
    assert msg.is_bigendian == 0
    # the wire layout is the C-order little-endian bytes (independent of the decoder)
    assert bytes(msg.data) == array.astype(array.dtype.newbyteorder("<")).tobytes()
    out = image_to_array(msg)
    assert out.dtype == array.dtype and out.shape == array.shape
    np.testing.assert_array_equal(out, array)


def test_non_contiguous_input():
    base = rng.normal(size=(12, 20)).astype(np.float32)
    for view in (base[::2, ::3], base.T, np.asfortranarray(base), base[3:9, 5:6]):
        assert not view.flags.c_contiguous or view.shape[1] == 1
        out = image_to_array(array_to_image(view, "32FC1"))
        np.testing.assert_array_equal(out, view)
    rgb = rng.integers(0, 256, size=(6, 8, 3), dtype=np.uint8)[:, ::-1, :]
    np.testing.assert_array_equal(image_to_array(array_to_image(rgb, "rgb8")), rgb)


def test_big_endian_array_is_written_little_endian():
    a = np.arange(12, dtype=np.float32).reshape(3, 4) * 0.25
    msg = array_to_image(a.astype(">f4"), "32FC1")
    assert msg.is_bigendian == 0
    assert bytes(msg.data) == a.astype("<f4").tobytes()


def test_big_endian_message_with_padded_rows():
    from sensor_msgs.msg import Image

    a = (np.arange(15, dtype=np.float32).reshape(3, 5) - 7) / 3
    pad = 6
    rows = [a[r].astype(">f4").tobytes() + b"\xee" * pad for r in range(3)]
    msg = Image(height=3, width=5, encoding="32FC1", is_bigendian=1, step=5 * 4 + pad,
                data=b"".join(rows))
    out = image_to_array(msg)
    assert out.dtype == np.float32 and out.dtype.isnative
    np.testing.assert_array_equal(out, a)


def test_written_step_padding_layout():
    a = rng.integers(0, 256, size=(4, 3, 3), dtype=np.uint8)
    msg = array_to_image(a, "rgb8", step=16)
    expect = b"".join(a[r].tobytes() + b"\x00" * 7 for r in range(4))
    assert msg.step == 16 and bytes(msg.data) == expect
    np.testing.assert_array_equal(image_to_array(msg), a)


def test_last_row_without_padding_is_accepted():
    from sensor_msgs.msg import Image

    a = np.arange(6, dtype=np.uint8).reshape(2, 3)
    msg = Image(height=2, width=3, encoding="mono8", step=4, data=b"\x00\x01\x02\xff\x03\x04\x05")
    np.testing.assert_array_equal(image_to_array(msg), a)


def test_bad_input_messages():
    from sensor_msgs.msg import Image

    with pytest.raises(ValueError, match="needs 40 B"):
        image_to_array(Image(height=2, width=5, encoding="32FC1", step=20, data=b"\0" * 39))
    with pytest.raises(ValueError, match="shorter than a row"):
        image_to_array(Image(height=2, width=5, encoding="32FC1", step=12, data=b"\0" * 40))
    with pytest.raises(ValueError, match="not supported"):
        image_to_array(Image(height=1, width=1, encoding="yuv422", step=2, data=b"\0\0"))
    with pytest.raises(ValueError, match="does not match"):
        array_to_image(np.zeros((3, 4), np.uint8), "rgb8")
    with pytest.raises(ValueError, match="change of kind"):
        array_to_image(np.zeros((3, 4), np.float32), "mono8")


def test_colormap_preview_scale_and_nan():
    v = np.array([[0.0, 5.0], [10.0, np.nan]])
    rgb, lo, hi = colormap_rgb8(v)
    assert rgb.shape == (2, 2, 3) and rgb.dtype == np.uint8
    assert (lo, hi) == (0.0, 10.0)
    import matplotlib

    cm = matplotlib.colormaps["viridis"]
    np.testing.assert_allclose(rgb[0, 0], np.asarray(cm(0.0)[:3]) * 255, atol=1)
    np.testing.assert_allclose(rgb[1, 0], np.asarray(cm(1.0)[:3]) * 255, atol=1)
    assert rgb[1, 1].tolist() == [0, 0, 0]
