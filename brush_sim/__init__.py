"""brush_sim: the ROS-free core of the brush cell digital twin.

Scene files, materials, tool geometry and filament patterns, the Warp DEM
(model/state/solver, contacts, workpieces, sensors), motion programs and the
LLTS vision pipeline. Never imports rclpy.
"""

__version__ = "0.1.0"
