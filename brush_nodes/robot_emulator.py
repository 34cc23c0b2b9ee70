"""Robot emulator: publishes the workpiece pose (or twist) commands of a motion program.

Stands in for the robot controller so the twin can run alone: the program of a
scene (:func:`brush_sim.motion.program_from_scene`: seed-1 approach-dwell-retract,
seed-2 cup path) is sampled at ``rate`` [Hz] of program time. With ``use_sim_time``
the emulator follows ``/clock`` (the twin's): on every clock tick it publishes
the commands stamped up to ``now + lookahead``, so a twin that waits for commands
(``sync_commands``) never starves. Without sim time it is a controller on the wall
clock: a wall timer (``wall_rate``) publishes the commands due up to ``now + lookahead``,
stamped in wall time (ns since 1970) from the moment the command topic has a subscriber
(program time 0). Spindle speed commands go out at the start and every ``spindle_period``
seconds.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

from rclpy.node import Node

from brush_msgs_py.contract import TOOL_FRAME
from brush_msgs_py.stamps import to_stamp
from brush_nodes.node_common import make_publisher, make_subscription, node_kwargs, run_node
from brush_nodes.params import ParamSpec, declare

__all__ = ["RobotEmulator", "SPECS", "main"]

SPECS = (
    ParamSpec(name="scene", default="seed1_round_brush", read_only=True,
              description="scene file or packaged scene name whose process program is played"),
    ParamSpec(name="overrides", default=[], element=str, read_only=True,
              description="scene overrides 'a.b=value'"),
    ParamSpec(name="program", default="scene", read_only=True,
              choices=("scene", "approach_dwell_retract", "cup_path", "live"),
              description="motion program; 'scene' = scene.process.program"),
    ParamSpec(name="rate", default=1000.0, low=1.0, high=1.0e6, unit="Hz",
              description="command rate in sim time"),
    ParamSpec(name="lookahead", default=0.002, low=0.0, high=1.0, unit="s",
              description="commands are published up to this far ahead of the clock"),
    ParamSpec(name="start_time", default=0.0, low=0.0, high=1.0e6, unit="s",
              description="sim time at which the program starts (it holds the start pose before)"),
    ParamSpec(name="repeat", default=False, description="restart the program when it ends"),
    ParamSpec(name="command", default="pose", choices=("pose", "twist"),
              description="publish robot/workpiece_pose or robot/workpiece_twist commands"),
    ParamSpec(name="publish_spindle", default=True, description="publish spindle/speed_cmd"),
    ParamSpec(name="spindle_period", default=0.01, low=1e-4, high=60.0, unit="s",
              description="period of the spindle speed command in sim time"),
    ParamSpec(name="wall_rate", default=1000.0, low=1.0, high=1.0e4, unit="Hz",
              description="wall timer rate when use_sim_time is false"),
    ParamSpec(name="wait_for_subscriber", default=True,
              description="hold the program until the command topic has a subscriber"),
    ParamSpec(name="max_burst", default=20000, low=1, high=10_000_000,
              description="most commands published per tick (a clock jump cannot flood)"),
)


class RobotEmulator(Node):
    """The robot emulator node.

    Keyword arguments: ``name``, ``context``, ``namespace`` (default /brush_cell),
    ``parameter_overrides``, ``cli_args`` (as for ``rclpy.node.Node``).
    """

    def __init__(self, *, name: str = "robot_emulator", **kwargs: Any):
        from brush_sim.motion import program_from_scene
        from brush_sim.scene import load_scene

        super().__init__(name, **node_kwargs(**kwargs))
        self.params = declare(self, SPECS)
        p = self.params
        self.scene = load_scene(p.scene, overrides=list(p.overrides))
        self.program = program_from_scene(self.scene,
                                          program=None if p.program == "scene" else p.program)
        # Commands go out in bursts of up to rate * lookahead per tick: a history that holds a
        # burst (the contract's reliable QoS with a deeper queue), so none is overwritten.
        depth = max(10, int(p.rate * max(p.lookahead, 1.0 / p.wall_rate)) * 4)
        self.pose_pub = make_publisher(self, "workpiece_pose", depth=depth)
        self.twist_pub = make_publisher(self, "workpiece_twist", depth=depth)
        self.spindle_pub = make_publisher(self, "spindle_speed_cmd")
        self._k = 0  # next command index (stamp = start_time + k / rate)
        self._next_spindle = -math.inf
        self.sent = 0
        self.finished = False
        self._t_wall0 = time.monotonic()
        self.origin_ns = 0  #: [ns] stamp of program time 0 (wall clock: set when the program starts)
        self.wall_clock = not self.get_parameter("use_sim_time").value
        sim = not self.wall_clock
        if sim:
            self._clock_sub = make_subscription(self, "clock", self._on_clock)
        else:
            self._timer = self.create_timer(1.0 / p.wall_rate, self._on_wall)
        self.get_logger().info(
            f"robot emulator: program {self.program.name} ({self.program.duration:.4f} s), "
            f"{p.command} commands at {p.rate:g} Hz, {'sim' if sim else 'wall'} time")

    # -- time sources
    def _on_clock(self, msg: Any) -> None:
        self.tick(msg.clock.sec + 1e-9 * msg.clock.nanosec)

    def _on_wall(self) -> None:
        if not self.origin_ns:
            if self.params.wait_for_subscriber and self._pub().get_subscription_count() == 0:
                return  # nobody listens yet: the program starts when someone does
            self.origin_ns = time.time_ns()
            self._t_wall0 = time.monotonic()
            self.get_logger().info(f"program starts on the wall clock at {self.origin_ns * 1e-9:.6f} s")
        self.tick(time.monotonic() - self._t_wall0)

    def _pub(self) -> Any:
        return self.twist_pub if self.params.command == "twist" else self.pose_pub

    # -- publishing
    def tick(self, now: float) -> int:
        """Publish the commands due up to ``now + lookahead`` [s]; returns how many."""
        p = self.params
        pub = self._pub()
        if p.wait_for_subscriber and pub.get_subscription_count() == 0:
            return 0  # nobody listens yet: keep the program at its start
        horizon = now + p.lookahead
        n = 0
        while n < p.max_burst:
            stamp = p.start_time + self._k / p.rate
            if stamp > horizon + 1e-12:
                break
            t_prog = stamp - p.start_time
            dur = self.program.duration
            if t_prog > dur:
                if p.repeat and dur > 0:
                    t_prog = math.fmod(t_prog, dur)
                elif not self.finished:
                    self.finished = True
                    self.get_logger().info(f"program finished at {'wall' if self.wall_clock else 'sim'} "
                                           f"time {self.origin_ns * 1e-9 + stamp:.6f} s")
            self._publish(stamp, t_prog)
            self._k += 1
            n += 1
        if p.publish_spindle and now >= self._next_spindle:
            from std_msgs.msg import Float64

            self.spindle_pub.publish(Float64(data=float(self.program.spindle_speed(now))))
            self._next_spindle = now + p.spindle_period
        self.sent += n
        return n

    def _publish(self, stamp: float, t_prog: float) -> None:
        if self.params.command == "twist":
            from geometry_msgs.msg import TwistStamped

            v = self.program.velocity(t_prog)
            msg = TwistStamped()
            msg.header.stamp = to_stamp(self.origin_ns + int(round(stamp * 1e9)))
            msg.header.frame_id = TOOL_FRAME
            msg.twist.linear.x, msg.twist.linear.y, msg.twist.linear.z = (float(c) for c in v)
            self.twist_pub.publish(msg)
            return
        from geometry_msgs.msg import PoseStamped

        pos = self.program.position(t_prog)
        msg = PoseStamped()
        msg.header.stamp = to_stamp(self.origin_ns + int(round(stamp * 1e9)))
        msg.header.frame_id = TOOL_FRAME
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(c) for c in pos)
        q = msg.pose.orientation
        q.x, q.y, q.z, q.w = self.program.orientation_xyzw
        self.pose_pub.publish(msg)

    def close(self) -> None:
        """Nothing to stop (no threads)."""


def main(args: list[str] | None = None) -> int:
    """Console script ``brush-robot-emulator [--ros-args ...]``."""
    return run_node(lambda: RobotEmulator(), args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
