"""Sub-commands of `brush-cell`, one module each, discovered by :mod:`brush_nodes.cli`.

Every module defines ``register(subparsers)`` and imports rclpy lazily.
"""
