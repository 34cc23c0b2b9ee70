"""Sub-commands of `brush-sim`, one module each, discovered by :mod:`brush_sim.cli`.

Every module defines ``register(subparsers)``. Heavy imports (warp, cv2,
matplotlib) happen inside the command function, not at module import, so
``brush-sim --help`` stays fast.
"""
