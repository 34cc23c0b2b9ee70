"""Managed (lifecycle) brush nodes on ``rclpy.lifecycle``, and bringing them up to active.

A :class:`ManagedNode` maps the ROS 2 lifecycle onto four hooks of the node class:

=============  =====================================  ==========================================
transition     hook                                    twin / vision
=============  =====================================  ==========================================
configure      ``configure_node() -> str | None``      build the DEM model / the pipeline
activate       ``activate_node()``                     advance sim time / process scans
deactivate     ``deactivate_node()``                   hold sim time / ignore input (still built)
cleanup        ``cleanup_node()``                      free the model / scans, forget counters
shutdown       ``cleanup_node()`` (from any state)     as cleanup
=============  =====================================  ==========================================

A hook returns None on success or a reason (the transition fails, the node stays where it
was, the reason is logged). ``~/change_state`` and ``~/get_state`` services come with
rclpy's LifecycleNode, so ``ros2 lifecycle set /brush_cell/twin activate`` works in a full ROS
install. With the ``autostart`` parameter (default true) the node configures and activates
itself at start-up, as the nodes did before they were managed; the launcher starts its nodes
with ``autostart`` false and brings them up itself (:func:`bring_up`), configuring every node
before activating any.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from brush_nodes.params import ParamSpec

__all__ = ["AUTOSTART", "ManagedNode", "bring_up", "lifecycle_state", "is_managed"]

AUTOSTART = ParamSpec(name="autostart", default=True, read_only=True,
                      description="configure and activate at start-up; false: wait for lifecycle "
                                  "transitions (the launcher, or ros2 lifecycle set NODE configure)")
"""The start-up parameter every managed brush node declares (part of its SPECS)."""


class ManagedNode(LifecycleNode):
    """Lifecycle base of the twin and vision nodes (module doc); subclasses define the hooks."""

    def configure_node(self) -> str | None:  # pragma: no cover - subclasses define it
        return None

    def activate_node(self) -> str | None:
        return None

    def deactivate_node(self) -> str | None:
        return None

    def cleanup_node(self) -> str | None:
        return None

    @property
    def active(self) -> bool:
        """True in the ``active`` state."""
        return lifecycle_state(self) == "active"

    def _result(self, what: str, why: str | None) -> TransitionCallbackReturn:
        if why is None:
            return TransitionCallbackReturn.SUCCESS
        self.get_logger().error(f"{what} failed: {why}")
        return TransitionCallbackReturn.FAILURE

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._result("configure", self.configure_node())

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        why = self.activate_node()
        return self._result("activate", why) if why else super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        why = self.deactivate_node()
        return self._result("deactivate", why) if why else super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._result("cleanup", self.cleanup_node())

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.cleanup_node()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.cleanup_node()
        return TransitionCallbackReturn.SUCCESS

    def autostart(self) -> None:
        """Configure and activate now if the ``autostart`` parameter says so."""
        if self.get_parameter("autostart").value:
            bring_up([self])


def is_managed(node: Any) -> bool:
    """True for a lifecycle node (has the trigger_* transitions)."""
    return isinstance(node, LifecycleNode)


def lifecycle_state(node: Any) -> str:
    """The lifecycle state label (unconfigured | inactive | active | finalized | ...) or 'unmanaged'."""
    if not is_managed(node):
        return "unmanaged"
    return str(node._state_machine.current_state[1])


def bring_up(nodes: Iterable[Any]) -> None:
    """Configure every managed node that is unconfigured, then activate every inactive one.

    Raises UserError naming the node and the transition that failed.
    """
    from brush_sim.errors import UserError

    managed = [n for n in nodes if is_managed(n)]
    for transition, before in (("configure", "unconfigured"), ("activate", "inactive")):
        for node in managed:
            if lifecycle_state(node) != before:
                continue
            result = getattr(node, f"trigger_{transition}")()
            if result != TransitionCallbackReturn.SUCCESS:
                raise UserError(f"node {node.get_fully_qualified_name()}: lifecycle {transition} "
                                f"failed (state {lifecycle_state(node)}); its log says why")
