"""Bag inspection: ``info`` text, ``check`` with the independent ``rosbags`` reader, ``recover``.

``check`` opens the bag with rosbags (not with this project's reader), reads and
deserializes every message with the message definitions stored in the bag, and
reports what it could not open, read or decode, plus count mismatches against
this project's own reading. ``recover`` rewrites whatever is readable of a
damaged bag (a killed recorder, a truncated copy) into a finished bag.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from brush_msgs_py.bag.reader import BagReader, BagSummary, Problem
from brush_msgs_py.bag.writer import BagWriter, WriterOptions
from brush_sim.errors import Failure, UserError

__all__ = ["format_info", "CheckResult", "check_bag", "recover_bag"]


def _size(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} GiB"


def _stamp(ns: int | None) -> str:
    if ns is None:
        return "-"
    t = _dt.datetime.fromtimestamp(ns / 1e9, tz=_dt.timezone.utc)
    return f"{t:%Y-%m-%d %H:%M:%S}.{(ns % 1_000_000_000) // 1000:06d} UTC ({ns / 1e9:.9f})"


def _qos_text(offers: list[dict[str, Any]]) -> str:
    if not offers:
        return "-"
    kinds = sorted({f"{p['reliability']}/{p['durability']}" for p in offers})
    return f"{len(offers)} offer(s): " + ", ".join(kinds)


def format_info(summary: BagSummary) -> str:
    """Human-readable bag information (like ``ros2 bag info``) with any problems."""
    s = summary
    meta = s.metadata or {}
    lines = [
        f"Bag:         {s.path}",
        f"Files:       {', '.join(f.name for f in s.files)}",
        f"Size:        {_size(s.size_bytes)}",
        f"Storage:     mcap (profile {s.profile or '?'}), "
        f"{'indexed' if s.indexed else 'NOT indexed (read sequentially)'}",
        f"ROS distro:  {meta.get('ros_distro', '-')}",
        f"Duration:    {s.duration_s:.6f} s",
        f"Start:       {_stamp(s.start_ns)}",
        f"End:         {_stamp(s.end_ns)}",
        f"Messages:    {s.message_count}"
        + (f" readable, {s.lost_count} lost in corrupted chunks" if s.lost_count else ""),
        "Topics:",
    ]
    width = max([len(n) for n in s.topics] + [5])
    for name, t in sorted(s.topics.items()):
        rate = f"{t.rate_hz:9.2f} Hz" if t.rate_hz else "        - Hz"
        size = _size(t.data_bytes) if t.data_bytes else "-"
        lost = f"  ({t.lost} lost)" if t.lost else ""
        lines.append(f"  {name:<{width}}  {t.type_name:<40} {t.message_count:8d} msgs  {rate}  "
                     f"{size:>10}  {t.message_encoding}  QoS {_qos_text(t.offered_qos)}{lost}")
    if s.problems:
        lines.append("Problems:")
        lines += [f"  {p}" for p in s.problems]
    return "\n".join(lines)


@dataclass
class CheckResult:
    """What rosbags read: per-topic message counts, failures, and problems found.

    ``padded`` counts messages that decode completely but carry more trailing
    bytes than rosbags allows (3 B): rmw_fastrtps sizes some messages a little
    long (an empty sensor_msgs/JointState comes out 8 B longer than its content),
    so these are notes, not failures.
    """

    read: dict[str, int] = field(default_factory=dict)
    failed: dict[str, int] = field(default_factory=dict)
    padded: dict[str, int] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems and not any(self.failed.values())


def _rosbags_targets(path: Path, summary: BagSummary) -> list[Path]:
    """What to hand to rosbags: the directory if it has metadata.yaml, else each file."""
    if path.is_dir() and (path / "metadata.yaml").is_file():
        return [path]
    return list(summary.files)


def _decodes_with_padding(reader: Any, raw: bytes, msgtype: str, max_pad: int = 8) -> bool:
    """True if ``raw`` decodes completely with rosbags and at most ``max_pad`` B are left."""
    try:
        msgdef = reader.typestore.get_msgdef(msgtype)
        func = msgdef.deserialize_cdr_le if raw[1] else msgdef.deserialize_cdr_be
        _msg, pos = func(raw[4:], 0, msgdef.cls, reader.typestore)
    except Exception:  # noqa: BLE001
        return False
    return 0 <= len(raw) - 4 - pos <= max_pad


def check_bag(path: str | Path, *, max_reports: int = 10) -> CheckResult:
    """Read and deserialize every message of a bag with rosbags; report what failed."""
    from rosbags.highlevel import AnyReader

    path = Path(path)
    summary = BagReader(path).summary()
    res = CheckResult()
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        res.problems.append(f"{path}: no metadata.yaml (recording did not finish); "
                            "reading the .mcap files directly")
    if summary.profile and summary.profile != "ros2":
        res.problems.append(f"{path}: MCAP profile {summary.profile!r}, expected 'ros2'")
    for target in _rosbags_targets(path, summary):
        try:
            reader = AnyReader([target])
            reader.open()
        except Exception as exc:  # noqa: BLE001 - report, do not crash
            res.problems.append(f"rosbags could not open {target}: {type(exc).__name__}: {exc}")
            continue
        try:
            reports = 0
            for conn in reader.connections:
                res.read.setdefault(conn.topic, 0)
                res.failed.setdefault(conn.topic, 0)
            it = reader.messages()
            while True:
                try:
                    conn, _t, raw = next(it)
                except StopIteration:
                    break
                except Exception as exc:  # noqa: BLE001
                    res.problems.append(f"rosbags stopped reading {target}: "
                                        f"{type(exc).__name__}: {exc}")
                    break
                try:
                    reader.deserialize(raw, conn.msgtype)
                    res.read[conn.topic] += 1
                except Exception as exc:  # noqa: BLE001
                    if "size mismatch" in str(exc) and _decodes_with_padding(reader, raw,
                                                                            conn.msgtype):
                        res.read[conn.topic] += 1
                        res.padded[conn.topic] = res.padded.get(conn.topic, 0) + 1
                        continue
                    res.failed[conn.topic] += 1
                    if reports < max_reports:
                        res.problems.append(f"{conn.topic}: a {conn.msgtype} message does not "
                                            f"deserialize: {type(exc).__name__}: {exc}")
                        reports += 1
        finally:
            reader.close()
    for name, t in summary.topics.items():
        got = res.read.get(name, 0) + res.failed.get(name, 0)
        if got != t.message_count:
            res.problems.append(f"{name}: rosbags read {got} messages, this project's reader "
                                f"{t.message_count}")
    for p in summary.problems:
        res.problems.append(f"file problem: {p}")
    return res


def recover_bag(path: str | Path, output: str | Path, *, overwrite: bool = False,
                options: WriterOptions | None = None,
                select: Any = None) -> tuple[int, list[Problem]]:
    """Copy every readable message of ``path`` into a finished bag ``output``.

    ``select(topic) -> bool`` keeps only some topics (default: all). Returns
    (messages written, problems met while reading). Schemas, QoS offers, type
    hashes and log/publish times are copied from the source, not from installed types.
    Raises :class:`Failure` (and writes nothing) when no message is readable.
    """
    src = BagReader(path)
    summary = src.summary()
    out = Path(output)
    if out.resolve() == Path(path).resolve():
        raise UserError(f"recover: output {out} must differ from the source bag")
    wanted = [t for t in summary.topics if select is None or select(t)]
    if not summary.readable or sum(summary.topics[t].message_count for t in wanted) == 0:
        why = summary.problems[0] if summary.problems else "no messages"
        raise Failure(f"bag {path}: no readable message{' of the selected topics' if select else ''} "
                      f"({why}); nothing written")
    problems: list[Problem] = []
    n = 0
    existed = out.exists()
    source_custom = {str(k): str(v) for k, v in ((summary.metadata or {}).get("custom_data") or {}).items()}
    from brush_msgs_py.bag.writer import PROVENANCE_KEY

    if PROVENANCE_KEY in source_custom:  # the recording's provenance stays; this copy's is added
        source_custom["brush_cell.source_provenance"] = source_custom.pop(PROVENANCE_KEY)
    source_custom["brush_cell.copied_from"] = str(path)
    with BagWriter(out, options, overwrite=overwrite, custom_data=source_custom) as w:
        handles = {}
        for name, t in summary.topics.items():
            if select is not None and not select(name):
                continue
            handles[name] = w.add_topic(name, t.type_name, offered_qos=t.offered_qos,
                                        type_hash=t.type_hash,
                                        schema=(t.schema_encoding, t.schema_text))
        for m in src.messages(topics=list(handles), problems=problems):
            w.write(handles[m.topic.name], m.log_time, m.data, m.publish_time)
            n += 1
    if n == 0:  # the summary promised messages, but none could be read
        import shutil

        if not existed:
            shutil.rmtree(out, ignore_errors=True)
        raise Failure(f"bag {path}: no message could be read ({problems[0] if problems else 'no messages'}); "
                      "nothing written")
    return n, problems
