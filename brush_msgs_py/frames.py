"""The frames of the brush cell and their transforms (the TF tree), defined once.

::

    cell                      root of the cell (fixed)
    └── brush_tool            static, identity: the spindle's tool frame is the cell origin
        └── workpiece         moving: the followed (or commanded) workpiece pose in brush_tool
            └── dynamometer   static: (0, -thickness, 0) in workpiece, identity rotation

``brush_tool``: origin on the spindle axis in the brush mid-plane, z along the axis.
``workpiece``: plate surface centre, y the surface normal into the tool, x along the path.
``dynamometer``: the frame of every wrench (``dynamometer/wrench``): workpiece axes, origin at
the plate's bottom centre, ``thickness`` below the surface. The torque of a wrench is about this
origin (docs/contacts.md, Sensors; brush_sim.dem.run builds its sensor with the same origin).

The LLTS (``llts``) scans a cut brush body at a scanning station, not in the cell; the vision
node places its profiles on the body with its own parameters, so no transform to ``llts`` is
defined here.

Transforms are plain tuples here (no rclpy); :mod:`brush_nodes.tf` turns them into
``tf2_msgs/msg/TFMessage`` for ``/tf`` and ``/tf_static``, or into CDR for bags.
"""

from __future__ import annotations

from dataclasses import dataclass

from brush_msgs_py.contract import DYNAMOMETER_FRAME, TOOL_FRAME, WORKPIECE_FRAME

__all__ = ["CELL_FRAME", "Transform", "TF_TOPIC", "TF_STATIC_TOPIC", "TF_TYPE",
           "dynamometer_origin", "static_transforms", "workpiece_transform"]

CELL_FRAME = "cell"
TF_TOPIC = "/tf"
TF_STATIC_TOPIC = "/tf_static"
TF_TYPE = "tf2_msgs/msg/TFMessage"


@dataclass(frozen=True)
class Transform:
    """``child`` in ``parent``: translation [m] and rotation quaternion (x, y, z, w), at ``stamp_ns``."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    stamp_ns: int = 0


def dynamometer_origin(thickness: float) -> tuple[float, float, float]:
    """Origin of ``dynamometer`` in ``workpiece`` [m]: the plate's bottom centre."""
    if not thickness > 0:
        raise ValueError(f"workpiece thickness {thickness!r} m must be > 0")
    return (0.0, -float(thickness), 0.0)


def static_transforms(*, thickness: float, stamp_ns: int = 0) -> list[Transform]:
    """The static transforms of the cell (``/tf_static``) for a plate ``thickness`` [m] thick."""
    return [Transform(CELL_FRAME, TOOL_FRAME, (0.0, 0.0, 0.0), stamp_ns=stamp_ns),
            Transform(WORKPIECE_FRAME, DYNAMOMETER_FRAME, dynamometer_origin(thickness),
                      stamp_ns=stamp_ns)]


def workpiece_transform(position, orientation=(0.0, 0.0, 0.0, 1.0), *, stamp_ns: int) -> Transform:
    """The moving ``workpiece`` frame in ``brush_tool`` (position [m], quaternion x y z w)."""
    p = tuple(float(v) for v in position)
    q = tuple(float(v) for v in orientation)
    if len(p) != 3 or len(q) != 4:
        raise ValueError(f"workpiece pose: expected 3 position and 4 quaternion values, got {p}, {q}")
    return Transform(TOOL_FRAME, WORKPIECE_FRAME, p, q, stamp_ns=int(stamp_ns))
