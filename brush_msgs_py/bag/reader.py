"""Reading bags (a rosbag2 directory or a single .mcap), including damaged ones.

A finished file is read through its summary (indexes, log-time order). A file
without a usable summary (a recorder killed hard, a truncated copy, a corrupt
chunk) is read record by record from the start until the first damage; every
complete chunk before it is recovered, and the damage is reported as a
:class:`Problem` naming the file, the byte offset and what was wrong.

Why not only ``mcap.reader.make_reader`` or rosbags' ``AnyReader`` (which ``bag check`` uses as the
independent reader): both stop at the first corrupt chunk (``iter_messages`` raises; a file
without a footer cannot be opened by rosbags), so everything after the damage is lost, and neither
says how many messages the damage cost. Here the records are parsed by the mcap library
(``StreamReader``, ``SeekingReader``, ``breakup_chunk``); the own code only walks the chunk
index so that a corrupt chunk is skipped and the others still play, counts the messages lost per
topic (summary statistics minus what was readable), and checks ``metadata.yaml`` against the
files (tests/brush_nodes/test_bag_reader_damage.py measures both readers on one damaged bag).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

import yaml

from brush_msgs_py.qos_yaml import parse_offered_qos_profiles
from brush_sim.errors import UserError

__all__ = ["Problem", "TopicInfo", "BagSummary", "BagMessage", "BagReader", "bag_files"]

FULL_SCAN_LIMIT = 256 * 2**20  # [B] files above this are summarized from their indexes only


@dataclass
class Problem:
    """Something wrong with a file: where (file, byte offset) and what."""

    file: str
    offset: int
    message: str

    def __str__(self) -> str:
        if self.offset < 0:  # not tied to a position (metadata, counts)
            return f"{self.file}: {self.message}"
        return f"{self.file} at byte {self.offset}: {self.message}"


@dataclass
class TopicInfo:
    """A topic of a bag: type, schema, recorded QoS offers, type hash and statistics."""

    name: str
    type_name: str
    message_encoding: str = "cdr"
    schema_encoding: str = ""
    schema_text: str = ""
    offered_qos: list[dict[str, Any]] = field(default_factory=list)
    type_hash: str = ""
    message_count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    data_bytes: int = 0  # serialized message bytes
    lost: int = 0  # messages the file's statistics count but no readable chunk holds

    @property
    def rate_hz(self) -> float | None:
        """Mean message rate [Hz], None with fewer than two messages."""
        if self.message_count < 2 or self.first_ns is None or self.last_ns == self.first_ns:
            return None
        return (self.message_count - 1) / ((self.last_ns - self.first_ns) * 1e-9)


@dataclass
class BagSummary:
    """Topics, counts, times and problems of a whole bag."""

    path: Path
    files: list[Path]
    topics: dict[str, TopicInfo]
    size_bytes: int
    problems: list[Problem]
    indexed: bool  # every file had a usable summary
    metadata: dict[str, Any] | None  # the rosbag2 record of the first file, if any
    profile: str = ""

    @property
    def message_count(self) -> int:
        """Readable messages (lost ones not included)."""
        return sum(t.message_count for t in self.topics.values())

    @property
    def lost_count(self) -> int:
        """Messages counted by the files' statistics but lost in corrupted chunks."""
        return sum(t.lost for t in self.topics.values())

    @property
    def readable(self) -> bool:
        """False when no file of the bag could be opened as MCAP at all (e.g. random bytes)."""
        return bool(self.topics) or not self.problems

    @property
    def start_ns(self) -> int | None:
        return min((t.first_ns for t in self.topics.values() if t.first_ns is not None),
                   default=None)

    @property
    def end_ns(self) -> int | None:
        return max((t.last_ns for t in self.topics.values() if t.last_ns is not None),
                   default=None)

    @property
    def duration_s(self) -> float:
        if self.start_ns is None:
            return 0.0
        return (self.end_ns - self.start_ns) * 1e-9


@dataclass
class BagMessage:
    """One message: topic info, log time [ns], publish time [ns], CDR bytes."""

    topic: TopicInfo
    log_time: int
    publish_time: int
    data: bytes


def bag_files(path: str | Path, problems: list[Problem] | None = None) -> list[Path]:
    """The .mcap files of a bag: a file itself, or a directory's (metadata.yaml order if any).

    What is wrong with ``metadata.yaml`` (unparsable, not a rosbag2 one, naming files that are
    missing, leaving out .mcap files that are there) is appended to ``problems``; the files are
    then taken from the directory in split-index order.
    """
    p = Path(path)
    problems = problems if problems is not None else []
    if not p.exists():
        raise UserError(f"bag {p}: no such file or directory")
    if p.is_file():
        if p.suffix != ".mcap":
            raise UserError(f"bag {p}: expected a .mcap file or a rosbag2 directory")
        return [p]

    def index(f: Path) -> tuple[int, str]:
        tail = f.stem.rsplit("_", 1)[-1]
        return (int(tail) if tail.isdigit() else 0, f.name)

    present = sorted(p.glob("*.mcap"), key=index)
    meta = p / "metadata.yaml"
    files: list[Path] = []
    if meta.is_file():
        listed = _listed_files(meta, problems)
        missing = [f for f in listed if not (p / f).is_file()]
        if missing:
            problems.append(Problem("metadata.yaml", -1, f"lists files that are not there: {missing}"))
        files = [p / f for f in listed if (p / f).is_file()]
        extra = [f.name for f in present if f not in files]
        if listed and extra:
            problems.append(Problem("metadata.yaml", -1, f"does not list {extra} (read anyway)"))
            files += [p / f for f in extra]
    if not files:
        files = present
    if not files:
        raise UserError(f"bag {p}: directory holds no .mcap file")
    return files


def _listed_files(meta: Path, problems: list[Problem]) -> list[str]:
    """``relative_file_paths`` of a metadata.yaml (names only), problems appended."""
    try:
        data = yaml.safe_load(meta.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        problems.append(Problem("metadata.yaml", -1, f"unreadable{where}: "
                                f"{getattr(exc, 'problem', None) or type(exc).__name__}"))
        return []
    info = data.get("rosbag2_bagfile_information") if isinstance(data, dict) else None
    if not isinstance(info, dict):
        problems.append(Problem("metadata.yaml", -1, "has no rosbag2_bagfile_information mapping"))
        return []
    paths = info.get("relative_file_paths")
    if not isinstance(paths, list) or not all(isinstance(x, str) for x in paths):
        problems.append(Problem("metadata.yaml", -1, "relative_file_paths is not a list of file names"))
        return []
    return [Path(x).name for x in paths]


def _metadata_count(path: Path) -> int | None:
    """``message_count`` of a readable metadata.yaml, else None."""
    try:
        info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        return int(info["message_count"])
    except Exception:  # noqa: BLE001 - unreadable metadata is reported by bag_files
        return None


def _describe(exc: BaseException) -> str:
    from mcap.exceptions import EndOfFile, InvalidMagic

    if isinstance(exc, EndOfFile):
        return "file ends before its footer (truncated, or the recorder was killed)"
    if isinstance(exc, InvalidMagic):
        return "not an MCAP file (it does not start with the MCAP magic bytes)"
    text = str(exc) or type(exc).__name__
    return f"{type(exc).__name__}: {text}"


class BagReader:
    """Reads a bag lazily. ``summary()`` scans it; ``messages()`` yields in log-time order."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.metadata_problems: list[Problem] = []
        self.files = bag_files(self.path, self.metadata_problems)
        self._summary: BagSummary | None = None

    # ---- per-file access ---------------------------------------------------------------
    @staticmethod
    def _indexed_summary(fh: Any) -> Any:
        """mcap Summary of a finished file, or None (no footer/summary, or unreadable)."""
        from mcap.reader import SeekingReader

        try:
            reader = SeekingReader(fh)
            summary = reader.get_summary()
        except Exception:  # noqa: BLE001 - any failure means: scan it instead
            return None
        if summary is None or summary.statistics is None:
            return None
        return summary

    def _stream(self, file: Path, problems: list[Problem]) -> Iterator[Any]:
        """Records of ``file`` from its start until the first damage (appended to problems)."""
        from mcap.stream_reader import StreamReader

        with open(file, "rb") as fh:
            reader = StreamReader(fh, validate_crcs=True, record_size_limit=2**31)
            try:
                for record in reader.records:
                    yield record
            except GeneratorExit:
                raise
            except Exception as exc:  # noqa: BLE001 - damage of any kind ends the scan
                at_end = fh.tell() >= file.stat().st_size
                what = _describe(exc)
                if at_end and "truncated" not in what:
                    what = f"file ends inside a record (truncated, or the recorder was killed): {what}"
                problems.append(Problem(file.name, fh.tell(), what))

    def _topic_from(self, channel: Any, schema: Any) -> TopicInfo:
        qos: list[dict[str, Any]] = []
        meta = dict(channel.metadata or {})
        try:
            qos = parse_offered_qos_profiles(meta.get("offered_qos_profiles", ""))
        except (ValueError, yaml.YAMLError):
            qos = []
        return TopicInfo(
            name=channel.topic, type_name=schema.name if schema else "",
            message_encoding=channel.message_encoding,
            schema_encoding=schema.encoding if schema else "",
            schema_text=schema.data.decode("utf-8", "replace") if schema else "",
            offered_qos=qos, type_hash=meta.get("topic_type_hash", ""))

    # ---- summary -------------------------------------------------------------------------
    def summary(self) -> BagSummary:
        """Topics with counts, first/last log times and sizes; problems of every file."""
        if self._summary is not None:
            return self._summary
        from mcap.records import Channel, Header, Message, Metadata, Schema

        topics: dict[str, TopicInfo] = {}
        problems: list[Problem] = list(self.metadata_problems)
        indexed = True
        first_meta: dict[str, Any] | None = None
        profile = ""
        for file in self.files:
            with open(file, "rb") as fh:
                summ = self._indexed_summary(fh)
            if summ is not None:
                for cid, ch in summ.channels.items():
                    t = topics.setdefault(
                        ch.topic, self._topic_from(ch, summ.schemas.get(ch.schema_id)))
                    st = summ.statistics
                    n = st.channel_message_counts.get(cid, 0)
                    t.message_count += n
                    t.lost += n  # until a readable chunk shows the message
                if first_meta is None:
                    first_meta = self._metadata_record(file)
                self._times_from_index(file, summ, topics, problems)
                profile = profile or self._profile(file)
                continue
            indexed = False
            schemas: dict[int, Any] = {}
            channels: dict[int, TopicInfo] = {}
            for rec in self._stream(file, problems):
                if isinstance(rec, Header):
                    profile = profile or rec.profile
                elif isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = topics.setdefault(
                        rec.topic, self._topic_from(rec, schemas.get(rec.schema_id)))
                elif isinstance(rec, Message):
                    t = channels.get(rec.channel_id)
                    if t is not None:
                        self._count(t, rec.log_time, len(rec.data))
                elif isinstance(rec, Metadata) and rec.name == "rosbag2" and first_meta is None:
                    first_meta = self._parse_meta(rec.metadata)
            if not problems or problems[-1].file != file.name:
                problems.append(Problem(file.name, file.stat().st_size,
                                        "no summary section; read sequentially"))
        for t in topics.values():
            t.message_count -= t.lost
        lost = sum(t.lost for t in topics.values())
        if lost:
            problems.append(Problem(self.files[0].name if len(self.files) == 1 else str(self.path), -1,
                                    f"{lost} messages lost in corrupted chunks"))
        expected = _metadata_count(self.path) if self.path.is_dir() else None
        total = sum(t.message_count + t.lost for t in topics.values())
        if expected is not None and indexed and expected != total:
            problems.append(Problem("metadata.yaml", -1, f"message_count {expected}, the files hold {total}"))
        size = sum(f.stat().st_size for f in self.files)
        self._summary = BagSummary(path=self.path, files=self.files, topics=topics,
                                   size_bytes=size, problems=problems, indexed=indexed,
                                   metadata=first_meta, profile=profile)
        return self._summary

    @staticmethod
    def _count(t: TopicInfo, log_time: int, nbytes: int) -> None:
        t.message_count += 1
        t.data_bytes += nbytes
        t.first_ns = log_time if t.first_ns is None else min(t.first_ns, log_time)
        t.last_ns = log_time if t.last_ns is None else max(t.last_ns, log_time)

    def _times_from_index(self, file: Path, summ: Any, topics: dict[str, TopicInfo],
                          problems: list[Problem]) -> None:
        """First/last log time and bytes per topic, reading every chunk (damage reported).

        Files over ``FULL_SCAN_LIMIT`` bytes use the chunk indexes only (times per
        chunk, no per-topic sizes, no CRC check, lost messages not counted) so that info on
        big bags stays fast. ``TopicInfo.lost`` goes down by one per message read.
        """
        if file.stat().st_size > FULL_SCAN_LIMIT:
            for cid, n in summ.statistics.channel_message_counts.items():
                ch = summ.channels.get(cid)
                if ch is not None:
                    topics[ch.topic].lost -= n  # not verified for big files (no chunk read)
            for ci in summ.chunk_indexes:
                for cid in ci.message_index_offsets:
                    ch = summ.channels.get(cid)
                    if ch is None:
                        continue
                    t = topics[ch.topic]
                    t.first_ns = ci.message_start_time if t.first_ns is None else min(
                        t.first_ns, ci.message_start_time)
                    t.last_ns = ci.message_end_time if t.last_ns is None else max(
                        t.last_ns, ci.message_end_time)
            return
        with open(file, "rb") as fh:
            for ch, _schema, msg in self._indexed_records(fh, summ, file, problems):
                t = topics[ch.topic]
                t.lost -= 1
                t.data_bytes += len(msg.data)
                t.first_ns = msg.log_time if t.first_ns is None else min(t.first_ns, msg.log_time)
                t.last_ns = msg.log_time if t.last_ns is None else max(t.last_ns, msg.log_time)

    @staticmethod
    def _indexed_records(fh: Any, summ: Any, file: Path, problems: list[Problem],
                         wanted: set[str] | None = None, start_ns: int | None = None,
                         end_ns: int | None = None) -> Iterator[tuple[Any, Any, Any]]:
        """(channel, schema, message) of a summarized file in log-time order.

        Chunks are read one by one (CRC checked); a damaged chunk is reported and
        skipped, the others still play. Messages of overlapping chunks are merged.
        """
        from mcap.data_stream import ReadDataStream
        from mcap.records import Chunk, Message
        from mcap.stream_reader import breakup_chunk

        cids = None
        if wanted is not None:
            cids = {cid for cid, ch in summ.channels.items() if ch.topic in wanted}
        chunks = sorted(summ.chunk_indexes, key=lambda c: (c.message_start_time,
                                                           c.chunk_start_offset))
        chunks = [c for c in chunks
                  if (cids is None or not c.message_index_offsets
                      or cids & set(c.message_index_offsets))
                  and (end_ns is None or c.message_start_time < end_ns)
                  and (start_ns is None or c.message_end_time >= start_ns)]
        heap: list[tuple[int, int, Any]] = []
        order = 0
        for i, ci in enumerate(chunks):
            try:
                fh.seek(ci.chunk_start_offset + 1 + 8)
                records = breakup_chunk(Chunk.read(ReadDataStream(fh)), validate_crc=True)
            except Exception as exc:  # noqa: BLE001 - report the chunk, keep the rest
                problems.append(Problem(file.name, ci.chunk_start_offset,
                                        f"chunk unreadable, skipped: {_describe(exc)}"))
                records = []
            for rec in records:
                if not isinstance(rec, Message):
                    continue
                if cids is not None and rec.channel_id not in cids:
                    continue
                if (start_ns is not None and rec.log_time < start_ns) or (
                        end_ns is not None and rec.log_time >= end_ns):
                    continue
                heapq.heappush(heap, (rec.log_time, order, rec))
                order += 1
            horizon = chunks[i + 1].message_start_time if i + 1 < len(chunks) else None
            while heap and (horizon is None or heap[0][0] < horizon):
                msg = heapq.heappop(heap)[2]
                ch = summ.channels.get(msg.channel_id)
                if ch is None:
                    continue
                yield ch, summ.schemas.get(ch.schema_id), msg

    @staticmethod
    def _profile(file: Path) -> str:
        from mcap.reader import SeekingReader

        with open(file, "rb") as fh:
            try:
                return SeekingReader(fh).get_header().profile
            except Exception:  # noqa: BLE001
                return ""

    def _metadata_record(self, file: Path) -> dict[str, Any] | None:
        from mcap.reader import SeekingReader

        with open(file, "rb") as fh:
            try:
                for m in SeekingReader(fh).iter_metadata():
                    if m.name == "rosbag2":
                        return self._parse_meta(m.metadata)
            except Exception:  # noqa: BLE001
                return None
        return None

    @staticmethod
    def _parse_meta(meta: dict[str, str]) -> dict[str, Any] | None:
        try:
            return yaml.safe_load(meta.get("serialized_metadata", "")) or None
        except yaml.YAMLError:
            return None

    # ---- messages ------------------------------------------------------------------------
    def messages(self, *, topics: Iterable[str] | None = None, start_ns: int | None = None,
                 end_ns: int | None = None, problems: list[Problem] | None = None,
                 reorder_window: int = 4096) -> Iterator[BagMessage]:
        """Messages of the selected topics with start_ns <= log time < end_ns, log-time order.

        Damaged files are read up to the damage (appended to ``problems``); their
        messages are put in order within a window of ``reorder_window`` messages.
        """
        wanted = set(topics) if topics is not None else None
        problems = problems if problems is not None else []
        for file in self.files:
            with open(file, "rb") as fh:
                summ = self._indexed_summary(fh)
                if summ is not None and summ.chunk_indexes:
                    yield from self._indexed_messages(fh, summ, file, wanted, start_ns, end_ns,
                                                      problems)
                    continue
            yield from self._ordered(self._scanned_messages(file, wanted, start_ns, end_ns,
                                                            problems), reorder_window)

    def _indexed_messages(self, fh: Any, summ: Any, file: Path, wanted: set[str] | None,
                          start_ns: int | None, end_ns: int | None,
                          problems: list[Problem]) -> Iterator[BagMessage]:
        infos: dict[int, TopicInfo] = {}
        for ch, schema, msg in self._indexed_records(fh, summ, file, problems, wanted,
                                                     start_ns, end_ns):
            t = infos.get(ch.id)
            if t is None:
                t = infos[ch.id] = self._topic_from(ch, schema)
            yield BagMessage(t, msg.log_time, msg.publish_time, msg.data)

    def _scanned_messages(self, file: Path, wanted: set[str] | None, start_ns: int | None,
                          end_ns: int | None, problems: list[Problem]) -> Iterator[BagMessage]:
        from mcap.records import Channel, Message, Schema

        schemas: dict[int, Any] = {}
        infos: dict[int, TopicInfo] = {}
        for rec in self._stream(file, problems):
            if isinstance(rec, Schema):
                schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                infos[rec.id] = self._topic_from(rec, schemas.get(rec.schema_id))
            elif isinstance(rec, Message):
                t = infos.get(rec.channel_id)
                if t is None or (wanted is not None and t.name not in wanted):
                    continue
                if (start_ns is not None and rec.log_time < start_ns) or (
                        end_ns is not None and rec.log_time >= end_ns):
                    continue
                yield BagMessage(t, rec.log_time, rec.publish_time, rec.data)

    @staticmethod
    def _ordered(it: Iterator[BagMessage], window: int) -> Iterator[BagMessage]:
        heap: list[tuple[int, int, BagMessage]] = []
        for i, m in enumerate(it):
            heapq.heappush(heap, (m.log_time, i, m))
            if len(heap) > window:
                yield heapq.heappop(heap)[2]
        while heap:
            yield heapq.heappop(heap)[2]

