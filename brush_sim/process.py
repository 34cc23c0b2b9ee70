"""Former home of the motion programs and the live follower, kept as a re-export for importers:
programs in :mod:`brush_sim.motion`, the follower in :mod:`brush_sim.follower`."""

from brush_sim.follower import (FollowerState, MotionLimits, TargetFollower, Workspace,  # noqa: F401
                                workspace_from_scene)
from brush_sim.motion import (CUP_ORIENTATION_XYZW, IDENTITY_XYZW, MotionProgram,  # noqa: F401
                              approach_dwell_retract, cup_path, cup_tip_reach, hold,
                              program_from_scene)

__all__ = ["MotionProgram", "approach_dwell_retract", "cup_path", "hold", "program_from_scene",
           "cup_tip_reach", "IDENTITY_XYZW", "CUP_ORIENTATION_XYZW", "MotionLimits", "Workspace",
           "workspace_from_scene", "FollowerState", "TargetFollower"]
