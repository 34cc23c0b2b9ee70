"""MCAP player node: publishes a bag's serialized messages with their recorded timing.

Timing comes from log times: a message recorded ``dt`` after the playback start
is published ``dt / rate`` after it. Publishers offer the QoS stored in the bag
(rosbag2's adaptation rule); types are published raw (no decoding), so any
installed type plays; a type that is not installed is skipped with a warning.
``clock_hz`` publishes ``/clock`` (the playhead's bag time) so ``use_sim_time``
nodes follow the bag. Pause/resume: :meth:`Player.pause` / :meth:`resume` or the
services ``~/pause``, ``~/resume``, ``~/toggle_paused`` (std_srvs/Trigger).
Damaged bags play up to the damage; problems are reported, not raised.
"""

from __future__ import annotations

import re
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brush_msgs_py.contract import import_message_type, qos_profile, topic_name
from brush_msgs_py.qos_yaml import adapt_offer_to_recorded
from brush_msgs_py.bag.reader import BagReader, Problem
from brush_msgs_py.bag.selection import check_regexes
from brush_sim.errors import UserError

__all__ = ["PlayerConfig", "PlayStats", "Player"]

_EARLY_NS = 200_000  # [ns] publish instead of sleeping when due within this (a sleep costs ~0.1 ms)


@dataclass(frozen=True, kw_only=True)
class PlayerConfig:
    """What to play and how.

    rate: playback speed factor (2 = twice as fast). start_offset: skip this much
    bag time at the start [s]. duration: play at most this much bag time [s].
    topics / regex / exclude / exclude_regex: selection (none = all topics).
    remap: (from, to) topic renames. clock_hz: /clock rate [Hz], None = no clock.
    delay: wait this long after creating publishers, for discovery [s].
    wait_for_subscribers: then wait up to this long until every publisher has a
    subscriber [s] (0 = do not wait).
    depth: history depth of each publisher [messages] (the recorded depth if larger;
    discovery records 0 = unknown).
    """

    bag: Path
    rate: float = 1.0
    loop: bool = False
    start_offset: float = 0.0
    duration: float | None = None
    topics: tuple[str, ...] = ()
    regex: str | None = None
    exclude: tuple[str, ...] = ()
    exclude_regex: str | None = None
    remap: tuple[tuple[str, str], ...] = ()
    clock_hz: float | None = None
    start_paused: bool = False
    delay: float = 0.0
    wait_for_subscribers: float = 0.0
    depth: int = 10

    def __post_init__(self) -> None:
        if not self.rate > 0:
            raise UserError(f"play: --rate {self.rate}: expected > 0")
        if self.start_offset < 0:
            raise UserError(f"play: --start-offset {self.start_offset} s: expected >= 0 s")
        if self.duration is not None and not self.duration > 0:
            raise UserError(f"play: --duration {self.duration} s: expected > 0 s")
        if self.clock_hz is not None and not self.clock_hz > 0:
            raise UserError(f"play: --clock {self.clock_hz} Hz: expected > 0 Hz")
        for a, b in self.remap:
            if not a.startswith("/") or not b.startswith("/"):
                raise UserError(f"play: --remap {a}:={b}: both names must be absolute")
        check_regexes("play", {"--regex": self.regex, "--exclude-regex": self.exclude_regex})

    def selects(self, name: str) -> bool:
        if name in self.exclude or (self.exclude_regex and re.fullmatch(self.exclude_regex, name)):
            return False
        if not self.topics and not self.regex:
            return True
        return name in self.topics or bool(self.regex and re.fullmatch(self.regex, name))


@dataclass
class PlayStats:
    """What a playback did: messages per topic, skipped topics, lateness [s], problems."""

    published: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    problems: list[Problem] = field(default_factory=list)
    late_max: float = 0.0     # worst delay of a publish behind its schedule [s]
    late_sum: float = 0.0
    loops: int = 0

    @property
    def count(self) -> int:
        return sum(self.published.values())


class Player:
    """Plays one bag. ``play()`` blocks until done (or :meth:`stop`); services run in a
    background executor thread."""

    def __init__(self, config: PlayerConfig, *, context: Any = None,
                 node_name: str = "brush_player") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from std_srvs.srv import Trigger

        self.config = config
        self.reader = BagReader(config.bag)
        self.summary = self.reader.summary()
        self.stats = PlayStats(problems=list(self.summary.problems))
        self.node = rclpy.create_node(node_name, context=context)
        self.log = self.node.get_logger()
        remap = dict(config.remap)
        self._pubs: dict[str, Any] = {}
        for name, info in sorted(self.summary.topics.items()):
            if not config.selects(name):
                continue
            try:
                cls = import_message_type(info.type_name)
            except (ImportError, ValueError) as exc:
                self.stats.skipped[name] = f"type {info.type_name!r} not installed ({exc})"
                self.log.warning(f"skipping {name}: {self.stats.skipped[name]}")
                continue
            depth = max([config.depth] + [int(q["depth"]) for q in info.offered_qos])
            qos, note = adapt_offer_to_recorded(info.offered_qos, depth=depth)
            self._pubs[name] = self.node.create_publisher(cls, remap.get(name, name), qos)
            self.stats.published[name] = 0
            if note != "recorded QoS":
                self.log.info(f"{name}: {note}")
        self._clock_pub = None
        self._last_clock = -(2**63)
        if config.clock_hz:
            from rosgraph_msgs.msg import Clock

            self._clock_pub = self.node.create_publisher(Clock, topic_name("clock"),
                                                         qos_profile("clock"))
            self._clock_msg = Clock()
        self._paused = threading.Event()
        if config.start_paused:
            self._paused.set()
        self._stop = threading.Event()
        self._pause_changed = threading.Event()
        for srv, fn in (("~/pause", self.pause), ("~/resume", self.resume),
                        ("~/toggle_paused", self.toggle_paused)):
            self.node.create_service(Trigger, srv, self._trigger(fn))
        self._executor = SingleThreadedExecutor(context=context)
        self._executor.add_node(self.node)
        self._spin = threading.Thread(target=self._spin_loop, name="player-spin", daemon=True)
        self._spin.start()
        self.playhead_ns: int | None = None

    # ---- control ---------------------------------------------------------------------------
    def _trigger(self, fn: Any) -> Any:
        def handle(_request: Any, response: Any) -> Any:
            fn()
            response.success = True
            response.message = "paused" if self.is_paused else "playing"
            return response
        return handle

    def _spin_loop(self) -> None:
        while not self._stop.is_set():
            try:
                self._executor.spin_once(timeout_sec=0.05)
            except Exception:  # noqa: BLE001 - context shut down under us
                return

    @property
    def publishers(self) -> list[str]:
        """Topics this player publishes (selected, with an installed type)."""
        return list(self._pubs)

    @property
    def is_paused(self) -> bool:
        return self._paused.is_set()

    def pause(self) -> None:
        self._paused.set()
        self._pause_changed.set()

    def resume(self) -> None:
        self._paused.clear()
        self._pause_changed.set()

    def toggle_paused(self) -> None:
        self.resume() if self.is_paused else self.pause()

    def stop(self) -> None:
        """Make :meth:`play` return soon (from another thread or a signal handler)."""
        self._stop.set()
        self._pause_changed.set()

    # ---- playing ---------------------------------------------------------------------------
    def _publish_clock(self, bag_ns: int) -> None:
        """Publish /clock = ``bag_ns``, never earlier than the last one published."""
        bag_ns = max(int(bag_ns), self._last_clock)
        self._last_clock = bag_ns
        sec, nsec = divmod(bag_ns, 1_000_000_000)
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = sec, nsec
        self._clock_pub.publish(self._clock_msg)

    def _window(self) -> tuple[int, int | None]:
        start = self.summary.start_ns
        if start is None:
            return 0, None
        t0 = start + int(self.config.start_offset * 1e9)
        t1 = None if self.config.duration is None else t0 + int(self.config.duration * 1e9)
        return t0, t1

    def play(self) -> PlayStats:
        """Play (and loop, if asked) until the end, or until :meth:`stop`; returns the stats.

        /clock restarts from the window's start on each pass of a loop (a jump back, as
        when rosbag2 loops)."""
        if self.config.delay > 0:
            self._stop.wait(self.config.delay)
        if self.config.wait_for_subscribers > 0:
            t_end = time.monotonic() + self.config.wait_for_subscribers
            while (not all(p.get_subscription_count() > 0 for p in self._pubs.values())
                   and time.monotonic() < t_end and not self._stop.is_set()):
                self._stop.wait(0.02)
        t0, t1 = self._window()
        topics = list(self._pubs)
        while not self._stop.is_set():
            if topics:
                self._last_clock = -(2**63)
                self._play_once(t0, t1, topics)
            self.stats.loops += 1
            if not self.config.loop or not topics:
                break
        return self.stats

    def _play_once(self, t0: int, t1: int | None, topics: list[str]) -> None:
        rate = self.config.rate
        period = int(1e9 / self.config.clock_hz) if self.config.clock_hz else None
        wall0 = time.perf_counter_ns()
        next_clock = wall0
        problems: list[Problem] = []
        n_late = 0

        def bag_now(now_wall: int) -> int:
            return t0 + int((now_wall - wall0) * rate)

        anchored = False
        for msg in self.reader.messages(topics=topics, start_ns=t0, end_ns=t1, problems=problems):
            if not anchored:  # schedule from when the first message is ready, not before
                # reading the first chunk (so that opening the file does not delay it)
                now = time.perf_counter_ns()
                wall0 = max(wall0, now - int((msg.log_time - t0) / rate))
                next_clock = max(next_clock, wall0)
                anchored = True
            target = wall0 + int((msg.log_time - t0) / rate)
            while True:
                if self._stop.is_set():
                    break
                now = time.perf_counter_ns()
                if self._paused.is_set():
                    paused_at = now
                    while self._paused.is_set() and not self._stop.is_set():
                        if period is not None:
                            self._publish_clock(min(bag_now(paused_at), msg.log_time))
                        self._pause_changed.wait(period / 1e9 if period else 0.1)
                        self._pause_changed.clear()
                    shift = time.perf_counter_ns() - paused_at
                    wall0 += shift
                    target += shift
                    next_clock += shift
                    continue
                if period is not None and now >= next_clock:
                    # never ahead of the message about to go out (the clock must not step back
                    # when the final tick names the last message's time)
                    self._publish_clock(min(bag_now(now), msg.log_time))
                    next_clock += period * max(1, (now - next_clock) // period + 1)
                wake = target if period is None else min(target, next_clock)
                if now >= target - _EARLY_NS:  # a sleep this short would overshoot more
                    break
                time.sleep(max(0.0, (wake - now) / 1e9))
            if self._stop.is_set():
                break
            late = max(0.0, (time.perf_counter_ns() - target) / 1e9)
            self._pubs[msg.topic.name].publish(msg.data)
            self.playhead_ns = msg.log_time
            self.stats.published[msg.topic.name] += 1
            n_late += 1
            self.stats.late_sum += late
            self.stats.late_max = max(self.stats.late_max, late)
        if period is not None and self.playhead_ns is not None and not self._stop.is_set():
            self._publish_clock(self.playhead_ns)
        for p in problems:
            if all(str(p) != str(q) for q in self.stats.problems):
                self.stats.problems.append(p)

    def close(self) -> None:
        """Stop the service thread and destroy the node."""
        self._stop.set()
        self._spin.join(timeout=5)
        self._executor.remove_node(self.node)
        self.node.destroy_node()
