"""MCAP recorder node: raw subscriptions -> :class:`brush_msgs_py.bag.writer.BagWriter`.

Topics are chosen by exact names, a regular expression or all, minus exclusions,
and picked up whenever a publisher appears (discovery every ``discovery_period``).
Subscriptions are raw (serialized CDR), so any installed type is recorded
without decoding. Each subscription asks for QoS adapted to the publishers'
offers (rosbag2's rule) and the offers are stored as ``offered_qos_profiles``.

Threads: the executor thread takes messages (draining every ready message of a
subscription per wake-up) and appends them to a bounded in-memory queue; a
writer thread moves them into the bag. Drops are counted, never silent:
``queue`` (queue over ``max_queue_bytes``), ``lost`` (the middleware's
message-lost events) and ``gaps`` (holes in the publisher's sequence numbers,
counted while a topic has exactly one publisher). ``lost`` and ``gaps`` are two
views of the same transport losses, so a topic's drops count the larger one.
"""

from __future__ import annotations

import collections
import re
import threading
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from brush_msgs_py.contract import import_message_type
from brush_msgs_py.qos_yaml import adapt_request_to_offers, profile_dict
from brush_msgs_py.bag.selection import check_regexes
from brush_msgs_py.bag.writer import BagWriteError, BagWriter, WriterOptions
from brush_sim.errors import UserError

__all__ = ["RecorderConfig", "TopicStats", "Recorder", "RecorderNode", "SPECS", "main"]


@dataclass(frozen=True, kw_only=True)
class RecorderConfig:
    """What to record and how.

    output: bag directory to create. topics: exact topic names. regex: full-match
    pattern of names. all_topics: everything. exclude / exclude_regex: removed
    from the selection. include_hidden: also topics with a ``/_`` part.
    depth: history depth of each subscription [messages] (DDS-side buffer).
    max_queue_bytes: in-memory backlog before messages are dropped (counted) [B].
    discovery_period: how often new topics are looked for [s].
    use_sim_time: log time from the node clock (``/clock``) instead of the
    middleware receive time.
    """

    output: Path
    topics: tuple[str, ...] = ()
    regex: str | None = None
    all_topics: bool = False
    exclude: tuple[str, ...] = ()
    exclude_regex: str | None = None
    include_hidden: bool = False
    depth: int = 10_000
    max_queue_bytes: int = 1 << 30
    discovery_period: float = 0.25
    use_sim_time: bool = False
    overwrite: bool = False
    writer: WriterOptions = field(default_factory=WriterOptions)
    tf_scene: str = "seed1_round_brush"  #: plate thickness of the bag's /tf_static (brush_nodes.tf); "" = none

    def __post_init__(self) -> None:
        if not (self.topics or self.regex or self.all_topics):
            raise UserError("record: nothing selected; give topic names, --regex or --all")
        for name in self.topics:
            if not name.startswith("/"):
                raise UserError(f"record: topic {name!r} must be absolute (start with '/')")
        check_regexes("record", {"--regex": self.regex, "--exclude-regex": self.exclude_regex})
        if self.depth < 1 or self.max_queue_bytes < 1 or not self.discovery_period > 0:
            raise UserError("record: depth and max_queue_bytes must be >= 1, discovery_period > 0 s")

    def selects(self, name: str) -> bool:
        """True if topic ``name`` is to be recorded."""
        if name in self.exclude or (self.exclude_regex and re.fullmatch(self.exclude_regex, name)):
            return False
        if name in self.topics:
            return True
        hidden = any(part.startswith("_") for part in name.split("/"))
        if hidden and not self.include_hidden:
            return False
        return self.all_topics or bool(self.regex and re.fullmatch(self.regex, name))


@dataclass
class TopicStats:
    """Counts for one topic [messages]."""

    type_name: str
    received: int = 0
    written: int = 0
    queue: int = 0   # dropped: backlog full
    lost: int = 0    # dropped: middleware message-lost events
    gaps: int = 0    # dropped: holes in publication sequence numbers
    failed: int = 0  # not written because the file failed (e.g. disk full)

    @property
    def dropped(self) -> int:
        """All counted drops. ``lost`` and ``gaps`` see the same transport losses two ways
        (events can miss some, gaps miss a lost tail), so the larger of the two counts."""
        return self.queue + max(self.lost, self.gaps) + self.failed


class _Topic:
    """Per-topic state of the recorder (executor-thread side and writer handle)."""

    def __init__(self, name: str, type_name: str, handle: Any, single_publisher: bool) -> None:
        self.name = name
        self.stats = TopicStats(type_name=type_name)
        self.handle = handle
        self.single_publisher = single_publisher
        self.last_seq: int | None = None
        self.sub: Any = None


class Recorder:
    """Records selected topics into a bag while its node is spun.

    ``spin(until=...)`` runs the executor in the calling thread; or call
    ``start()`` (background thread) and ``stop()``. ``stop()`` finishes the bag
    and returns the per-topic :class:`TopicStats`.
    """

    def __init__(self, config: RecorderConfig, *, context: Any = None,
                 node_name: str = "brush_recorder", node: Any = None) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        self.config = config
        self._ctx = context
        from brush_nodes.tf import BagTf  # the cell's transforms, where tf2_msgs is not installed

        thickness = BagTf.plan(config.tf_scene)
        self.writer = BagWriter(config.output, config.writer, overwrite=config.overwrite,
                                custom_data=BagTf.custom_data(thickness))
        self.tf = None if thickness is None else BagTf(self.writer, thickness=thickness)
        self._own_node = node is None  # else an existing node (RecorderNode) spun elsewhere
        self.node = node if node is not None else rclpy.create_node(
            node_name, context=context,
            parameter_overrides=[Parameter("use_sim_time", value=config.use_sim_time)])
        self.log = self.node.get_logger()
        self._topics: dict[str, _Topic] = {}
        self._skipped: dict[str, str] = {}
        self._queue: collections.deque = collections.deque()
        self._queued_bytes = 0
        self._qlock = threading.Lock()
        self._wlock = threading.Lock()
        self._wake = threading.Event()
        self._stopping = threading.Event()
        self._closed = False
        self.error: str | None = None
        self._executor = None
        if self._own_node:
            self._executor = SingleThreadedExecutor(context=context)
            self._executor.add_node(self.node)
        from rclpy.clock import Clock, ClockType

        # discovery runs on the steady clock: with use_sim_time and no /clock yet, a ROS-time
        # timer would never fire and nothing would ever be recorded
        self._timer = self.node.create_timer(config.discovery_period, self._discover,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._writer_thread = threading.Thread(target=self._write_loop, name="bag-writer",
                                               daemon=True)
        self._writer_thread.start()
        self._spin_thread: threading.Thread | None = None
        self._discover()

    # ---- discovery ------------------------------------------------------------------------
    def _discover(self) -> None:
        if self._stopping.is_set():
            return
        for name, types in self.node.get_topic_names_and_types():
            if name in self._topics:
                t = self._topics[name]
                t.single_publisher = self.node.count_publishers(name) == 1
                continue
            if name in self._skipped or not self.config.selects(name):
                continue
            pubs = self.node.get_publishers_info_by_topic(name)
            if not pubs:
                continue  # only subscribers so far
            if len(set(types)) > 1:
                self.log.warning(f"topic {name} has several types {types}; recording {types[0]}")
            self._subscribe(name, types[0], pubs)

    def _subscribe(self, name: str, type_name: str, pubs: list[Any]) -> None:
        from rclpy.event_handler import SubscriptionEventCallbacks

        try:
            cls = import_message_type(type_name)
        except (ImportError, ValueError) as exc:
            self._skipped[name] = f"type {type_name} not installed ({exc})"
            self.log.warning(f"not recording {name}: {self._skipped[name]}")
            return
        offers = [profile_dict(p.qos_profile) for p in pubs]
        type_hash = str(pubs[0].topic_type_hash) if pubs[0].topic_type_hash else ""
        with self._wlock:
            handle = self.writer.add_topic(name, type_name, offered_qos=offers, type_hash=type_hash)
        topic = _Topic(name, type_name, handle, single_publisher=len(pubs) == 1)
        qos = adapt_request_to_offers(offers, depth=self.config.depth)

        def on_lost(info: Any, topic: _Topic = topic) -> None:
            topic.stats.lost += int(info.total_count_change)

        def on_message(raw: bytes, info: dict, topic: _Topic = topic) -> None:
            self._take(topic, raw, info)
            sub = topic.sub
            with sub.handle:  # drain what else is ready: one wake-up per burst, not per message
                for _ in range(10_000):
                    got = sub.handle.take_message(sub.msg_type, True)
                    if got is None:
                        break
                    self._take(topic, got[0], got[1])

        topic.sub = self.node.create_subscription(
            cls, name, on_message, qos, raw=True,
            event_callbacks=SubscriptionEventCallbacks(message_lost=on_lost))
        self._topics[name] = topic
        self.log.info(f"recording {name} [{type_name}] ({len(pubs)} publisher(s))")

    # ---- taking and writing ----------------------------------------------------------------
    def _take(self, topic: _Topic, raw: bytes, info: dict) -> None:
        st = topic.stats
        st.received += 1
        seq = info.get("publication_sequence_number")
        if seq:
            if topic.single_publisher and topic.last_seq is not None and seq > topic.last_seq + 1:
                st.gaps += seq - topic.last_seq - 1
            topic.last_seq = seq
        if self.config.use_sim_time:
            log_time = self.node.get_clock().now().nanoseconds
        else:
            log_time = info.get("received_timestamp") or time.time_ns()
        pub_time = info.get("source_timestamp") or log_time
        n = len(raw)
        with self._qlock:
            if self._queued_bytes + n > self.config.max_queue_bytes or self.error:
                if self.error:
                    st.failed += 1
                else:
                    st.queue += 1
                return
            self._queued_bytes += n
        self._queue.append((topic, log_time, pub_time, seq or 0, raw))
        if not self._wake.is_set():
            self._wake.set()

    def _write_loop(self) -> None:
        q = self._queue
        while True:
            if not q:
                if self._closed:
                    return
                with self._wlock:
                    if not self.error:
                        try:
                            self.writer.flush_if_due()
                        except BagWriteError as exc:
                            self._fail(str(exc))
                self._wake.wait(0.05)
                self._wake.clear()
                continue
            with self._wlock:
                for _ in range(min(len(q), 2000)):
                    topic, log_time, pub_time, seq, raw = q.popleft()
                    with self._qlock:
                        self._queued_bytes -= len(raw)
                    if self.error:
                        topic.stats.failed += 1
                        continue
                    try:
                        self.writer.write(topic.handle, log_time, raw, pub_time, seq)
                        topic.stats.written += 1
                        if self.tf is not None:
                            self.tf.on_message(topic.handle.record.name, log_time, raw)
                    except BagWriteError as exc:
                        topic.stats.failed += 1
                        self._fail(str(exc))

    def _fail(self, message: str) -> None:
        if not self.error:
            self.error = message
            self.log.error(f"recording stopped: {message}")
            for t in self._topics.values():  # messages of the open chunk were cut off
                t.stats.written -= t.handle.lost
                t.stats.failed += t.handle.lost
                t.handle.lost = 0

    # ---- running ---------------------------------------------------------------------------
    def spin(self, *, until: Any = None, duration: float | None = None) -> None:
        """Spin in this thread until ``until()`` is true, ``duration`` [s] passed, or stop."""
        if self._executor is None:
            raise RuntimeError("this recorder's node is spun by its owner's executor")
        t_end = None if duration is None else time.monotonic() + duration
        while not self._stopping.is_set() and self._ctx_ok():
            if until is not None and until():
                break
            if t_end is not None and time.monotonic() >= t_end:
                break
            if self.error:
                break
            self._executor.spin_once(timeout_sec=0.05)

    def _ctx_ok(self) -> bool:
        return self._ctx.ok() if self._ctx is not None else True

    def start(self) -> "Recorder":
        """Spin in a background thread (for tests and the benchmark)."""
        self._spin_thread = threading.Thread(target=self.spin, name="recorder-spin", daemon=True)
        self._spin_thread.start()
        return self

    def wait_for_topics(self, names: list[str], timeout: float) -> bool:
        """True once every topic of ``names`` is subscribed (discovery can be slow)."""
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if all(n in self._topics for n in names):
                return True
            if self._spin_thread is None and self._executor is not None:
                self._executor.spin_once(timeout_sec=0.05)
            else:
                time.sleep(0.05)
        return all(n in self._topics for n in names)

    def stop(self) -> dict[str, TopicStats]:
        """Stop taking, write the backlog, finish the bag; idempotent. Returns the stats."""
        if not self._stopping.is_set():
            self._stopping.set()
            if self._spin_thread is not None:
                self._spin_thread.join(timeout=10)
            for t in self._topics.values():
                if t.sub is not None:
                    self.node.destroy_subscription(t.sub)
            self.node.destroy_timer(self._timer)
            self._closed = True
            self._wake.set()
            self._writer_thread.join()
            with self._wlock:
                try:
                    self.writer.finish()
                except BagWriteError as exc:
                    self._fail(str(exc))
            if self._own_node:
                self._executor.remove_node(self.node)
                self.node.destroy_node()
        return self.stats()

    def stats(self) -> dict[str, TopicStats]:
        """Per-topic counts so far (topic name -> TopicStats)."""
        return {name: t.stats for name, t in self._topics.items()}

    @property
    def skipped(self) -> dict[str, str]:
        """Selected topics that could not be recorded, with the reason."""
        return dict(self._skipped)

    def report(self) -> dict[str, Any]:
        """A JSON-able summary: bag, bytes, per-topic counts, skipped topics, error."""
        return {"bag": str(self.config.output), "bytes": self.writer.bytes_written,
                "files": [str(p) for p in self.writer.files()],
                "topics": {k: {**asdict(v), "dropped": v.dropped} for k, v in self.stats().items()},
                "skipped": self.skipped, "error": self.error}


# ---- as a launcher node (kind 'brush_nodes.recorder:RecorderNode') ----------------------------
def _specs() -> tuple:
    from brush_nodes.params import ParamSpec

    return (
        ParamSpec(name="output", default="", read_only=True,
                  description="bag directory; empty = rosbag2_YYYY_MM_DD-HH_MM_SS"),
        ParamSpec(name="topics", default=[], element=str, read_only=True,
                  description="topics: absolute names, or contract keys under the node namespace"),
        ParamSpec(name="regex", default="", read_only=True, description="record names matching this"),
        ParamSpec(name="all", default=False, read_only=True, description="record every topic"),
        ParamSpec(name="exclude", default=[], element=str, read_only=True,
                  description="topics to leave out (names or contract keys)"),
        ParamSpec(name="exclude_regex", default="", read_only=True,
                  description="leave out names matching this"),
        ParamSpec(name="compression", default="zstd", choices=("zstd", "lz4", "none"),
                  read_only=True, description="chunk compression"),
        ParamSpec(name="chunk_size", default=1048576, low=1024, high=2**31, unit="B",
                  read_only=True, description="chunk size"),
        ParamSpec(name="max_chunk_interval", default=0.5, low=0.01, high=60.0, unit="s",
                  read_only=True, description="close a chunk after this long (bounds a crash loss)"),
        ParamSpec(name="split_size", default=0, low=0, high=2**40, unit="B", read_only=True,
                  description="new file after this size; 0 = never"),
        ParamSpec(name="split_duration", default=0.0, low=0.0, high=1e6, unit="s",
                  read_only=True, description="new file after this much log time; 0 = never"),
        ParamSpec(name="overwrite", default=False, read_only=True,
                  description="replace an existing bag directory"),
        ParamSpec(name="tf_scene", default="seed1_round_brush", read_only=True,
                  description="scene whose plate thickness the bag's /tf_static uses (where tf2_msgs "
                              "is missing; brush_nodes.tf); empty = no transforms"),
    )


SPECS = _specs()


def _node_base() -> type:
    from rclpy.node import Node

    return Node


class RecorderNode(_node_base()):  # type: ignore[misc]
    """The recorder as a node of the launcher (kind ``brush_nodes.recorder:RecorderNode``);
    ``close()`` finishes the bag."""

    def __init__(self, *, name: str = "recorder", **kwargs: Any) -> None:
        import datetime as _dt

        from brush_nodes.commands._common import resolve_topic
        from brush_nodes.node_common import node_kwargs
        from brush_nodes.params import declare

        super().__init__(name, **node_kwargs(**kwargs))
        p = declare(self, SPECS)
        ns = self.get_namespace()
        names = lambda items: tuple(resolve_topic(t, ns) for t in items if t)  # noqa: E731
        output = p.output or _dt.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
        config = RecorderConfig(
            output=Path(output), topics=names(p.topics), regex=p.regex or None,
            all_topics=p.all, exclude=names(p.exclude), exclude_regex=p.exclude_regex or None,
            use_sim_time=bool(self.get_parameter("use_sim_time").value), overwrite=p.overwrite,
            tf_scene=p.tf_scene,
            writer=WriterOptions(compression=p.compression,
                                 chunk_size=p.chunk_size, max_chunk_interval=p.max_chunk_interval,
                                 split_size=p.split_size or None,
                                 split_duration=p.split_duration or None))
        self.recorder = Recorder(config, node=self)

    def close(self) -> None:
        """Finish the bag and log the per-topic counts."""
        stats = self.recorder.stop()
        for name, st in sorted(stats.items()):
            self.get_logger().info(f"{name}: {st.written} written, {st.dropped} dropped "
                                   f"(queue {st.queue}, lost {st.lost}, gaps {st.gaps}, "
                                   f"failed {st.failed})")


def main(args: list[str] | None = None) -> int:
    """Run the recorder node (``python -m brush_nodes.recorder --ros-args -p topics:=[wrench]``)."""
    from brush_nodes.node_common import run_node

    return run_node(lambda: RecorderNode(), args)


if __name__ == "__main__":  # pragma: no cover
    import sys

    sys.exit(main())
