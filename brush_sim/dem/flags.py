"""Element flag bits (``Model.element_flags``), shared by the builder, the rod kernels and the contacts.

Plain ints (no Warp import); kernels wrap them in ``wp.constant``.
"""

KINEMATIC = 1  #: the element moves rigidly with the hub (fixed root element)
ROOT = 2  #: element index 0: its parent is the hub anchor
TIP = 4  #: last element of its filament: no child joint, gets the tip load; contact cap ends at l_f

__all__ = ["KINEMATIC", "ROOT", "TIP"]
