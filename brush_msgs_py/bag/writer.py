"""MCAP bag writer in the layout of rosbag2's MCAP storage (Jazzy); no ROS graph needed.

A bag is a directory ``NAME/`` holding ``NAME_0.mcap`` (``NAME_1.mcap``, ... after
splits) and, once finished, ``metadata.yaml``. Each file has profile ``ros2``, one
``ros2msg`` schema per type (:mod:`brush_msgs_py.schema`), one ``cdr`` channel per
topic with metadata ``offered_qos_profiles`` (Jazzy YAML) and ``topic_type_hash``,
messages with log and publish times in ns, zstd chunks, and a ``rosbag2``
metadata record written when the file is finished.

Crash safety: a chunk is closed when it holds ``chunk_size`` bytes or is
``max_chunk_interval`` old, and the file is flushed to the OS after every chunk,
so a killed writer loses at most the open chunk. An OSError while writing (disk
full) truncates the file back to the end of the last complete chunk, so it stays
readable, and raises :class:`BagWriteError`.

Why this is not rosbags' ``rosbag2.Writer`` or a bare ``mcap.writer.Writer``: the records
themselves are written by mcap's Writer, but neither library closes chunks by age, flushes per
chunk, cuts a failed file back to its last complete chunk, or counts the messages lost that way
(:attr:`TopicHandle.lost`, which the recorder reports as drops). Schemas are the installed
``.msg`` text (:mod:`brush_msgs_py.schema`, byte-identical to what rosbag2 writes, comments
included), with the rosbags typestore's ``generate_msgdef`` for types that are not installed.
"""

from __future__ import annotations

import io
import os
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Literal

from brush_msgs_py.qos_yaml import dump_offered_qos_profiles, profile_dict
from brush_msgs_py.schema import SchemaNotFoundError, message_definition, type_hash as installed_hash
from brush_msgs_py.bag.metadata import (FileRecord, TopicRecord, bag_metadata,
                                      dump_metadata_yaml, dump_serialized_metadata)
from brush_sim.errors import UserError

__all__ = ["WriterOptions", "BagWriter", "BagWriteError", "TopicHandle", "PROVENANCE_KEY",
           "provenance_custom_data"]

LIBRARY = "brush_cell bag writer (python mcap 1.6)"
_NAME_RE = re.compile(r"^[A-Za-z0-9_.\-]+$")
_RECORD_OVERHEAD = 31  # bytes of an MCAP Message record besides its data


def _typestore_definition(type_name: str) -> tuple[str, str] | None:
    """``ros2msg`` text of ``type_name`` from the rosbags Jazzy typestore (``generate_msgdef``), for
    types whose ``.msg`` is not installed; None if rosbags does not know it either. Comments are
    not kept (rosbags strips them), so installed definitions are preferred: they give the text
    rosbag2 itself writes, byte for byte."""
    try:
        from rosbags.typesys import Stores, get_typestore

        text, _md5 = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(type_name, ros_version=2)
    except Exception:  # noqa: BLE001 - unknown type (or no rosbags): the caller warns
        return None
    return "ros2msg", text


PROVENANCE_KEY = "brush_cell.provenance"


def provenance_custom_data() -> dict[str, str]:
    """The bag's provenance (:func:`brush_sim.provenance.provenance`: package version, git commit,
    numpy and warp versions, host, time) as rosbag2 ``custom_data`` (string values): one JSON string
    under :data:`PROVENANCE_KEY`."""
    import json

    from brush_sim.provenance import provenance

    return {PROVENANCE_KEY: json.dumps(provenance(), sort_keys=True)}


class BagWriteError(RuntimeError):
    """Writing failed (e.g. disk full); the file is readable up to the last complete chunk."""


@dataclass(frozen=True, kw_only=True)
class WriterOptions:
    """How files are written.

    compression: chunk compression, ``zstd`` (default; the mcap library's level 3), ``lz4``
        (3.1x faster, 2.8x larger on LLTS-like float data: see docs/ros.md) or ``none``.
    chunk_size: uncompressed bytes after which a chunk is closed [B].
    max_chunk_interval: age after which an open chunk is closed [s] (bounds what a
        hard kill loses).
    split_size: start a new file after this many bytes [B]; None = never.
    split_duration: start a new file after this much log time [s]; None = never.
    """

    compression: Literal["zstd", "lz4", "none"] = "zstd"
    chunk_size: int = 1024 * 1024
    max_chunk_interval: float = 0.5
    split_size: int | None = None
    split_duration: float | None = None

    def __post_init__(self) -> None:
        if self.compression not in ("zstd", "lz4", "none"):
            raise UserError(f"compression {self.compression!r}: expected zstd, lz4 or none")
        if self.chunk_size < 1024:
            raise UserError(f"chunk_size {self.chunk_size} B: expected >= 1024 B")
        if not self.max_chunk_interval > 0:
            raise UserError(f"max_chunk_interval {self.max_chunk_interval} s: expected > 0 s")
        if self.split_size is not None and self.split_size < 64 * 1024:
            raise UserError(f"split_size {self.split_size} B: expected >= 64 KiB")
        if self.split_duration is not None and not self.split_duration > 0:
            raise UserError(f"split_duration {self.split_duration} s: expected > 0 s")


@dataclass
class TopicHandle:
    """A topic registered with a writer (pass it to :meth:`BagWriter.write`)."""

    record: TopicRecord
    schema_encoding: str
    schema_text: str
    channel_id: int = 0  # in the current file
    file_count: int = 0  # messages in the current file
    chunk_count: int = 0  # messages in the open chunk
    lost: int = 0  # messages accepted but lost when a failed file was cut back


class BagWriter:
    """Writes one bag directory; use as a context manager or call :meth:`finish`.

    ``opener(path) -> binary file`` exists for tests (e.g. a file that fills up).
    ``custom_data`` goes into the metadata's custom data beside the provenance.
    """

    def __init__(self, path: str | os.PathLike, options: WriterOptions | None = None, *,
                 overwrite: bool = False, custom_data: dict[str, str] | None = None,
                 opener: Callable[[Path], Any] | None = None) -> None:
        self.options = options or WriterOptions()
        self.path = Path(path)
        if self.path.suffix == ".mcap":
            raise UserError(f"bag path {self.path}: give a directory name (rosbag2 layout "
                            f"NAME/NAME_0.mcap), not a .mcap file")
        if not _NAME_RE.match(self.path.name):
            raise UserError(f"bag path {self.path}: name may use only letters, digits, '_', '.', '-'")
        if self.path.exists():
            if not overwrite:
                raise UserError(f"bag path {self.path} exists; choose another name or --overwrite")
            if not self.path.is_dir():
                raise UserError(f"bag path {self.path} exists and is not a directory")
            for old in list(self.path.glob("*.mcap")) + [self.path / "metadata.yaml"]:
                old.unlink(missing_ok=True)
        try:
            self.path.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserError(f"bag path {self.path}: cannot create the directory ({exc.strerror})") from None
        self._opener = opener or (lambda p: open(p, "wb"))
        self._custom = {**provenance_custom_data(), **(custom_data or {})}
        self._topics: dict[str, TopicHandle] = {}
        self._files: list[FileRecord] = []
        self._writer: Any = None
        self._fh: Any = None
        self._schema_ids: dict[str, int] = {}
        self._finished = False
        self.error: str | None = None
        self.message_count = 0
        self.warnings: list[str] = []
        self._finished_bytes = 0  # sizes of the files already finished
        self._good_offset = 0
        self._open_file()

    # ---- files and chunks -------------------------------------------------------------
    def _open_file(self) -> None:
        from mcap.writer import CompressionType, Writer

        index = len(self._files)
        rel = f"{self.path.name}_{index}.mcap"
        self._files.append(FileRecord(path=rel))
        self._file_path = self.path / rel
        fh = self._opener(self._file_path)
        if isinstance(fh, io.RawIOBase):  # one buffer we control (mcap would add its own)
            fh = io.BufferedWriter(fh)
        self._fh = fh
        compression = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                       "none": CompressionType.NONE}[self.options.compression]
        # Chunks are closed by this class (size or age), never by mcap's own size rule.
        self._writer = Writer(self._fh, chunk_size=2**62, compression=compression)
        self._guard(lambda: self._writer.start(profile="ros2", library=LIBRARY))
        self._schema_ids = {}
        self._chunk_bytes = 0
        self._chunk_started = time.monotonic()
        self._file_start_log: int | None = None
        self._file_end_log = 0
        self._guard(self._writer.flush)
        self._good_offset = self._tell()
        for handle in self._topics.values():
            handle.file_count = 0
            self._register(handle)

    def _tell(self) -> int:
        try:
            return int(self._fh.tell())
        except (OSError, ValueError):
            return 0

    def _guard(self, fn: Callable[[], Any]) -> Any:
        """Run a write step; on OSError cut the file back to its last complete chunk and raise."""
        if self.error:
            raise BagWriteError(self.error)
        try:
            return fn()
        except OSError as exc:
            current = self._files[-1].path if self._files else "?"
            self._cut_back()
            self.error = (f"writing {self.path / current} failed ({exc.strerror or exc}); "
                          f"the file is kept up to its last complete chunk "
                          f"({self._good_offset_or_zero()} B, {self.message_count} messages); "
                          f"`brush-cell bag recover` makes it a finished bag")
            raise BagWriteError(self.error) from exc

    def _good_offset_or_zero(self) -> int:
        return self._good_offset

    @property
    def bytes_written(self) -> int:
        """Bytes handed to the OS in complete chunks and finished files [B]."""
        return self._finished_bytes + self._good_offset

    def _cut_back(self) -> None:
        for h in self._topics.values():  # the open chunk's messages are gone
            h.lost += h.chunk_count
            h.record.message_count -= h.chunk_count
            h.file_count -= h.chunk_count
            self.message_count -= h.chunk_count
            h.chunk_count = 0
        try:  # close first (it may flush more of the failed chunk), then cut
            self._fh.close()
        except (OSError, ValueError):
            pass
        try:
            os.truncate(self._file_path, self._good_offset_or_zero())
        except OSError:
            pass

    def _close_chunk(self) -> None:
        """Close the open chunk (if it has messages) and hand the bytes to the OS."""
        if self._chunk_bytes == 0:
            return
        self._flush_writer()  # finishes the chunk, writes it, flushes the file
        self._good_offset = self._tell()
        self._chunk_bytes = 0
        self._chunk_started = time.monotonic()
        for h in self._topics.values():
            h.chunk_count = 0

    def _flush_writer(self, fn: Callable[[], Any] | None = None) -> None:
        """Run mcap's flush (or ``fn``), cutting the file back on failure."""
        self._guard(fn or self._writer.flush)

    def flush_if_due(self) -> None:
        """Close the open chunk if it is older than ``max_chunk_interval`` (call when idle)."""
        if self._chunk_bytes and (time.monotonic() - self._chunk_started
                                  >= self.options.max_chunk_interval):
            self._close_chunk()

    def _finish_file(self) -> None:
        self._close_chunk()
        rec = self._files[-1]
        rec.message_count = sum(h.file_count for h in self._topics.values())
        rec.start_ns = self._file_start_log or 0
        rec.duration_ns = max(0, self._file_end_log - rec.start_ns) if rec.message_count else 0
        meta = self._metadata()
        self._guard(lambda: self._writer.add_metadata(
            "rosbag2", {"serialized_metadata": dump_serialized_metadata(meta)}))
        self._flush_writer(self._writer.finish)
        self._guard(self._fh.flush)
        self._finished_bytes += self._tell()
        self._good_offset = 0
        self._fh.close()

    def _metadata(self) -> dict[str, Any]:
        return bag_metadata(topics=[h.record for h in self._topics.values()], files=self._files,
                            custom_data=self._custom)

    # ---- topics and messages ------------------------------------------------------------
    def add_topic(self, name: str, type_name: str, *, offered_qos: list[Any] | None = None,
                  type_hash: str = "", schema: tuple[str, str] | None = None) -> TopicHandle:
        """Register a topic (idempotent by name). ``offered_qos``: rclpy profiles or Jazzy dicts.

        ``type_hash`` '' = the installed type's hash (what discovery would report).
        ``schema`` (encoding, text) overrides the installed definition (copying a bag);
        without it a type with no installed definition gets an empty schema and a warning
        in :attr:`warnings`.
        """
        if name in self._topics:
            return self._topics[name]
        if schema is None:
            try:
                schema = message_definition(type_name)
            except (SchemaNotFoundError, ValueError) as exc:
                schema = _typestore_definition(type_name)
                if schema is None:
                    self.warnings.append(f"topic {name}: no definition of {type_name} ({exc}); "
                                         "schema left empty")
                    schema = ("", "")
        if not type_hash:
            try:
                type_hash = installed_hash(type_name)
            except ValueError:
                type_hash = ""
        record = TopicRecord(name=name, type_name=type_name,
                             offered_qos=[profile_dict(p) for p in (offered_qos or [])],
                             type_hash=type_hash)
        handle = TopicHandle(record=record, schema_encoding=schema[0], schema_text=schema[1])
        self._topics[name] = handle
        self._register(handle)
        return handle

    def _register(self, handle: TopicHandle) -> None:
        rec = handle.record
        sid = self._schema_ids.get(rec.type_name)
        if sid is None:
            sid = self._guard(lambda: self._writer.register_schema(
                name=rec.type_name, encoding=handle.schema_encoding,
                data=handle.schema_text.encode("utf-8")))
            self._schema_ids[rec.type_name] = sid
        handle.channel_id = self._guard(lambda: self._writer.register_channel(
            topic=rec.name, message_encoding=rec.serialization_format, schema_id=sid,
            metadata={"offered_qos_profiles": dump_offered_qos_profiles(rec.offered_qos),
                      "topic_type_hash": rec.type_hash}))

    def write(self, handle: TopicHandle, log_time_ns: int, data: bytes,
              publish_time_ns: int | None = None, sequence: int = 0) -> None:
        """Append one serialized (CDR) message. Raises BagWriteError after a write failure."""
        if self._finished:
            raise BagWriteError(f"bag {self.path} is finished; cannot write to it")
        self._maybe_split(log_time_ns)
        log_time_ns = int(log_time_ns)
        self._guard(lambda: self._writer.add_message(
            channel_id=handle.channel_id, log_time=log_time_ns, data=data,
            publish_time=int(publish_time_ns if publish_time_ns is not None else log_time_ns),
            sequence=int(sequence) & 0xFFFFFFFF))
        handle.record.message_count += 1
        handle.file_count += 1
        handle.chunk_count += 1
        self.message_count += 1
        if self._file_start_log is None or log_time_ns < self._file_start_log:
            self._file_start_log = log_time_ns
        self._file_end_log = max(self._file_end_log, log_time_ns)
        self._chunk_bytes += len(data) + _RECORD_OVERHEAD
        if (self._chunk_bytes >= self.options.chunk_size
                or time.monotonic() - self._chunk_started >= self.options.max_chunk_interval):
            try:
                self._close_chunk()
            except BagWriteError:
                handle.lost -= 1  # this message is reported by the raise, not as lost
                raise

    def _maybe_split(self, log_time_ns: int) -> None:
        o = self.options
        if self._file_start_log is None:
            return
        by_size = o.split_size is not None and (self._tell() + self._chunk_bytes) >= o.split_size
        by_time = (o.split_duration is not None
                   and log_time_ns - self._file_start_log >= o.split_duration * 1e9)
        if by_size or by_time:
            self._finish_file()
            self._open_file()

    def files(self) -> list[Path]:
        """Paths of the bag's .mcap files so far."""
        return [self.path / f.path for f in self._files]

    def finish(self) -> None:
        """Close the last file and write metadata.yaml; idempotent. Raises BagWriteError if
        the file could not be finished (it is then cut back to its last complete chunk)."""
        if self._finished:
            return
        self._finished = True
        if self.error:
            raise BagWriteError(self.error)
        self._finish_file()
        try:
            (self.path / "metadata.yaml").write_text(dump_metadata_yaml(self._metadata()))
        except OSError as exc:
            self.error = f"writing {self.path / 'metadata.yaml'} failed ({exc.strerror or exc})"
            raise BagWriteError(self.error) from exc

    def abandon(self) -> None:
        """Stop without finishing (what a crash leaves): the open chunk is lost."""
        self._finished = True
        try:
            self._fh.close()
        except OSError:
            pass

    def __enter__(self) -> "BagWriter":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.finish()
