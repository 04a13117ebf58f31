"""Crash-safe rosbag2 MCAP bag writer (plain Python, no rclpy).

Writes what ``ros2 bag record -s mcap`` writes on Jazzy: a directory ``NAME/`` holding
``metadata.yaml`` (rosbag2 version 9, see ``metadata.py``) and ``NAME_0.mcap``, ``NAME_1.mcap``...
split by size and duration. Each file follows the MCAP specification and its ``ros2`` profile:
Header(profile "ros2"), Schema(name ``pkg/msg/Type``, encoding ``ros2msg``, definition with
dependencies), Channel(message_encoding ``cdr``, metadata ``offered_qos_profiles`` +
``topic_type_hash``), zstd-compressed Chunks of Message records (log_time = receive time,
publish_time = publish time), one MessageIndex per channel after each chunk, the ``rosbag2``
Metadata record (``serialized_metadata``, ``ros_distro``), DataEnd, and a summary with Schema,
Channel, Statistics, ChunkIndex and MetadataIndex groups plus SummaryOffsets and the Footer.
Record serialisation is the ``mcap`` library's (``mcap.records``); this module adds the part the
library writer does not give: a known-good file offset after every chunk, so that a failure (disk
full) can truncate back to it and still finish the file, and time-based chunk closing.

Crash safety: a chunk is closed and handed to the kernel (``os.write``, no user-space buffer) as
soon as its messages span ``flush_interval_s`` of message time, or its first message is
``flush_interval_s`` old in wall time (a background thread checks every 50 ms), or it reaches
``chunk_size_bytes``, and at every file rollover. A SIGKILL therefore loses at most the open chunk:
under one second of data with the default 0.5 s. ``fsync=True`` also survives power loss, at a cost.
``recover.recover_bag`` rebuilds summaries and ``metadata.yaml`` from what is on disk.

Clean shutdown (done by the recorder node, documented here): install SIGINT/SIGTERM handlers that
stop the executor and then call ``BagWriter.close()`` from the main thread; ``close()`` is idempotent
and exception-safe, so it may also sit in a ``finally`` or ``atexit`` hook.
"""

from __future__ import annotations

import atexit
import errno
import os
import struct
import threading
import time
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import LIBRARY_IDENTIFIER

from .metadata import BagInfo, FileInfo, TopicInfo, serialized_metadata, write_metadata_yaml
from .schemas import MessageSchema, SchemaError, message_schema

__all__ = ["BagWriteError", "BagWriter", "McapFileWriter", "LIBRARY", "MAGIC"]

MAGIC = b"\x89MCAP0\r\n"
LIBRARY = f"comfort_nodes.io.mcap_writer; {LIBRARY_IDENTIFIER}"
_MSG_HEADER = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log, publish
_CHUNK_HEADER = struct.Struct("<QQQI")  # message start, end, uncompressed size, crc
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_MAX_TIME = 2**64 - 1

_os_write = os.write  # indirection so tests can simulate a full disk


class BagWriteError(OSError):
    """Writing the bag failed; the message names the file and the topic/time of the failure."""


def _compressor(compression: str) -> Any:
    if compression == "zstd":
        import zstandard

        return zstandard.ZstdCompressor(level=3).compress
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.compress
    if compression in ("", "none"):
        return None
    raise ValueError(f"compression must be 'zstd', 'lz4' or 'none', not {compression!r}")


def _record(rec: Any) -> bytes:
    builder = RecordBuilder()
    rec.write(builder)
    return bytes(builder.end())


class McapFileWriter:
    """One chunked MCAP file written with ``os.write`` and a known-good offset after every record group.

    Statistics and indexes only count what is on disk (``committed``); the open chunk is separate,
    so after a failed write the file can be truncated to ``good_offset`` and finished consistently.
    """

    def __init__(
        self,
        path: Path,
        *,
        profile: str = "ros2",
        library: str = LIBRARY,
        compression: str = "zstd",
        fsync: bool = False,
    ) -> None:
        self.path = Path(path)
        self.compression = "" if compression in ("", "none") else compression
        self._compress = _compressor(compression)
        self._fsync = fsync
        self._data_open = True
        self._fd: int | None = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        self.offset = 0
        self.good_offset = 0
        self._data_crc = 0  # MCAP data section CRC: every byte from the magic up to DataEnd
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, Channel] = {}
        #: ChunkIndex records of the committed chunks, serialized as they go into the summary (~150 bytes a
        #: chunk instead of ~2.6 KiB as Python objects: a 24 h file of 40 000 chunks holds 6 MiB, not 100)
        self._chunk_index_records = bytearray()
        self.chunk_count = 0
        self.metadata_indexes: list[MetadataIndex] = []
        self.channel_counts: dict[int, int] = {}
        self.message_count = 0
        self.message_start_time = 0
        self.message_end_time = 0
        self._reset_chunk()
        try:
            self._append(MAGIC + _record(Header(profile=profile, library=library)))
        except OSError:
            os.close(self._fd)
            self._fd = None
            self.path.unlink(missing_ok=True)
            raise

    # -- low level ---------------------------------------------------------------------------
    def _append(self, data: bytes | bytearray | memoryview) -> None:
        """Write all of ``data`` at the end of the file, then mark it as the new good offset."""
        if self._fd is None:
            raise ValueError(f"{self.path}: file is closed")
        view = memoryview(data)
        crc = zlib.crc32(view, self._data_crc) if self._data_open else 0
        while view.nbytes:
            written = _os_write(self._fd, view)
            if written <= 0:  # pragma: no cover - os.write raises instead
                raise OSError(errno.EIO, "short write", str(self.path))
            self.offset += written
            view = view[written:]
        if self._fsync:
            os.fsync(self._fd)
        self.good_offset = self.offset
        if self._data_open:
            self._data_crc = crc

    def _reset_chunk(self) -> None:
        self._buf = bytearray()
        self._index: dict[int, list[tuple[int, int]]] = {}
        self._pending_counts: dict[int, int] = {}
        self.pending_messages = 0
        self.pending_start = _MAX_TIME
        self.pending_end = 0

    @property
    def pending_bytes(self) -> int:
        return len(self._buf)

    @property
    def closed(self) -> bool:
        return self._fd is None

    # -- records -----------------------------------------------------------------------------
    def add_schema(self, schema_id: int, name: str, encoding: str, data: bytes) -> None:
        """Write a Schema record now, outside chunks (on disk before any message uses it), and repeat it
        in the next chunk, where the chunk CRC protects it (identical duplicates are allowed by the spec)."""
        schema = Schema(id=schema_id, name=name, encoding=encoding, data=data)
        rec = _record(schema)
        self._append(rec)
        self._buf += rec
        self.schemas[schema_id] = schema

    def add_channel(
        self, channel_id: int, schema_id: int, topic: str, message_encoding: str, metadata: Mapping[str, str]
    ) -> None:
        """Write a Channel record now (outside chunks) and repeat it in the next chunk, as for schemas."""
        channel = Channel(
            id=channel_id, topic=topic, message_encoding=message_encoding,
            metadata=dict(metadata), schema_id=schema_id,
        )
        rec = _record(channel)
        self._append(rec)
        self._buf += rec
        self.channels[channel_id] = channel
        self.channel_counts.setdefault(channel_id, 0)

    def add_message(
        self, channel_id: int, log_time: int, publish_time: int, data: bytes | bytearray | memoryview,
        sequence: int = 0,
    ) -> None:
        """Append a Message record to the open chunk (in memory until ``flush_chunk``)."""
        buf = self._buf
        idx = self._index.get(channel_id)
        if idx is None:
            idx = self._index[channel_id] = []
            self._pending_counts[channel_id] = 0
        idx.append((log_time, len(buf)))
        self._pending_counts[channel_id] += 1
        buf += _MSG_HEADER.pack(Opcode.MESSAGE, 22 + len(data), channel_id, sequence, log_time, publish_time)
        buf += data
        self.pending_messages += 1
        if log_time < self.pending_start:
            self.pending_start = log_time
        if log_time > self.pending_end:
            self.pending_end = log_time

    def flush_chunk(self) -> None:
        """Close the open chunk: one write of the Chunk record and its MessageIndex records."""
        if not self.pending_messages:
            return
        raw = bytes(self._buf)
        compressed = self._compress(raw) if self._compress else raw
        comp = self.compression.encode()
        body_len = _CHUNK_HEADER.size + 4 + len(comp) + 8 + len(compressed)
        chunk = b"".join((
            bytes((Opcode.CHUNK,)), _U64.pack(body_len),
            _CHUNK_HEADER.pack(self.pending_start, self.pending_end, len(raw), zlib.crc32(raw)),
            _U32.pack(len(comp)), comp, _U64.pack(len(compressed)), compressed,
        ))
        chunk_start = self.offset
        index_start = chunk_start + len(chunk)
        builder = RecordBuilder()
        offsets: dict[int, int] = {}
        for cid, records in self._index.items():
            offsets[cid] = index_start + builder.count
            MessageIndex(channel_id=cid, records=records).write(builder)
        indexes = builder.end()
        self._append(chunk + indexes)
        # committed: on disk
        self.add_chunk_index(ChunkIndex(
            message_start_time=self.pending_start, message_end_time=self.pending_end,
            chunk_start_offset=chunk_start, chunk_length=len(chunk),
            message_index_offsets=offsets, message_index_length=len(indexes),
            compression=self.compression, compressed_size=len(compressed), uncompressed_size=len(raw),
        ))
        if self.message_count == 0:
            self.message_start_time, self.message_end_time = self.pending_start, self.pending_end
        else:
            self.message_start_time = min(self.message_start_time, self.pending_start)
            self.message_end_time = max(self.message_end_time, self.pending_end)
        self.message_count += self.pending_messages
        for cid, n in self._pending_counts.items():
            self.channel_counts[cid] = self.channel_counts.get(cid, 0) + n
        self._reset_chunk()

    def add_chunk_index(self, index: ChunkIndex) -> None:
        """Keep the ChunkIndex of a chunk that is on disk, for the summary (serialized at once)."""
        self._chunk_index_records += _record(index)
        self.chunk_count += 1

    def add_chunk_record(
        self, record: bytes, *, start: int, end: int, compression: str, compressed_size: int,
        uncompressed_size: int, index: Mapping[int, list[tuple[int, int]]],
    ) -> None:
        """Copy a complete, already verified Chunk record (opcode, length, body) verbatim.

        ``index`` maps channel id to (log_time, offset in the uncompressed chunk) of its messages; the
        MessageIndex records and the ChunkIndex are written/kept as for chunks built here.
        """
        self.flush_chunk()
        chunk_start = self.offset
        builder = RecordBuilder()
        offsets: dict[int, int] = {}
        for cid, records in index.items():
            offsets[cid] = chunk_start + len(record) + builder.count
            MessageIndex(channel_id=cid, records=list(records)).write(builder)
        indexes = builder.end()
        self._append(record + indexes)
        self.add_chunk_index(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_start,
            chunk_length=len(record), message_index_offsets=offsets, message_index_length=len(indexes),
            compression=compression, compressed_size=compressed_size, uncompressed_size=uncompressed_size,
        ))
        n = sum(len(r) for r in index.values())
        if self.message_count == 0:
            self.message_start_time, self.message_end_time = start, end
        else:
            self.message_start_time = min(self.message_start_time, start)
            self.message_end_time = max(self.message_end_time, end)
        self.message_count += n
        for cid, records in index.items():
            self.channel_counts[cid] = self.channel_counts.get(cid, 0) + len(records)

    def _summary_and_footer(self, metadata: list[tuple[str, dict[str, str]]]) -> bytes:
        """Metadata records, DataEnd, summary, Footer and magic, laid out from ``self.offset``."""
        out = bytearray()
        metadata_indexes = list(self.metadata_indexes)
        for name, values in metadata:
            rec = _record(Metadata(name=name, metadata=values))
            metadata_indexes.append(MetadataIndex(offset=self.offset + len(out), length=len(rec), name=name))
            out += rec
        out += _record(DataEnd(data_section_crc=zlib.crc32(out, self._data_crc)))
        summary_start = self.offset + len(out)
        builder = RecordBuilder()
        groups: list[SummaryOffset] = []

        def group(opcode: Opcode, records: list[Any]) -> None:
            if not records:
                return
            start = builder.count
            for rec in records:
                rec.write(builder)
            groups.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                        group_length=builder.count - start))

        stats = Statistics(
            message_count=self.message_count, schema_count=len(self.schemas),
            channel_count=len(self.channels), attachment_count=0, metadata_count=len(metadata_indexes),
            chunk_count=self.chunk_count, message_start_time=self.message_start_time,
            message_end_time=self.message_end_time, channel_message_counts=dict(self.channel_counts),
        )
        group(Opcode.SCHEMA, list(self.schemas.values()))
        group(Opcode.CHANNEL, list(self.channels.values()))
        group(Opcode.STATISTICS, [stats])
        if self._chunk_index_records:
            groups.append(SummaryOffset(group_opcode=Opcode.CHUNK_INDEX, group_start=summary_start + builder.count,
                                        group_length=len(self._chunk_index_records)))
            builder.write(self._chunk_index_records)
        group(Opcode.METADATA_INDEX, metadata_indexes)
        offsets_start = summary_start + builder.count
        for offset in groups:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, offsets_start), crc)
        out += summary
        out += _record(Footer(summary_start=summary_start, summary_offset_start=offsets_start, summary_crc=crc))
        out += MAGIC
        return bytes(out)

    def finish(self, metadata: Sequence[tuple[str, dict[str, str]]] = (), *, sync: bool = True) -> int | None:
        """Close the open chunk, write metadata records and the summary, fsync and close the file.

        ``sync=False`` leaves the fsync to the caller: the file is complete (every byte handed to the kernel,
        which is all a SIGKILL needs) and the still open descriptor is returned for ``os.fsync`` + ``os.close``.
        """
        self.flush_chunk()
        tail = self._summary_and_footer(list(metadata))
        self._data_open = False
        self._append(tail)
        assert self._fd is not None
        fd: int | None = self._fd
        if sync:
            os.fsync(self._fd)
            os.close(self._fd)
            fd = None
        self._fd = None
        # The chunk index is on disk now (summary section). A finished file keeps only its statistics
        # (BagWriter keeps finished files for metadata.yaml), so a split bag's memory stays bounded by
        # one file's index (~1 MiB per hour of log time at the 0.5 s flush interval).
        self._chunk_index_records = bytearray()
        self.metadata_indexes = []
        self._release()
        return fd

    def _release(self) -> None:
        """Drop what only an open file needs. The compressor matters: a ``zstandard.ZstdCompressor`` holds
        its native context (~0.8 MiB after the first chunk), and BagWriter keeps every finished file for
        ``metadata.yaml``, so each split added 0.84 MiB of RSS for good (60 splits in-process: +45 MiB)."""
        self._compress = None
        self._reset_chunk()
        # Schema and Channel records are in the summary; a finished file keeps only its counts (the IMU schema
        # text alone is ~4 KiB: with the default hourly split that was ~5 KiB a file, ~45 MiB a year)
        self.schemas = {}
        self.channels = {}

    def finish_after_error(self, metadata: Sequence[tuple[str, dict[str, str]]] = ()) -> bool:
        """After a failed write: drop the open chunk, truncate to the good offset, try to finish.

        Returns True when the file was finished (summary written), False when even that failed; the
        file then ends at its last complete chunk and ``recover_bag`` can finish it later.
        """
        if self._fd is None:
            return False
        self._reset_chunk()
        finished = False
        try:
            os.ftruncate(self._fd, self.good_offset)
            os.lseek(self._fd, self.good_offset, os.SEEK_SET)  # ftruncate leaves the position past the end
            self.offset = self.good_offset
            tail = self._summary_and_footer(list(metadata))
            self._data_open = False
            self._append(tail)
            finished = True
        except OSError:
            try:
                os.ftruncate(self._fd, self.good_offset)
            except OSError:
                pass
        finally:
            try:
                os.close(self._fd)
            except OSError:
                pass
            self._fd = None
            self._release()
        return finished

    def file_info(self) -> FileInfo:
        """Committed statistics of this file (receive times)."""
        n = self.message_count
        return FileInfo(
            path=self.path.name,
            starting_time_ns=self.message_start_time if n else 0,
            duration_ns=(self.message_end_time - self.message_start_time) if n else 0,
            message_count=n,
        )


@dataclass
class _Topic:
    name: str
    schema: MessageSchema
    serialization_format: str
    qos_yaml: str
    channel_id: int
    schema_id: int

    def channel_metadata(self) -> dict[str, str]:
        return {"offered_qos_profiles": self.qos_yaml, "topic_type_hash": self.schema.rihs01}


class BagWriter:
    """rosbag2 (Jazzy, metadata version 9) MCAP bag writer; use as a context manager.

    ``path`` is the bag directory to create (it must not exist); files are ``<name>_<i>.mcap``.
    ``max_bagfile_size_bytes`` / ``max_bagfile_duration_s`` split files as rosbag2 does (0: never);
    a file may exceed the size limit by one chunk. ``flush_interval_s`` bounds what a SIGKILL can lose
    (message time and wall time). ``write`` is thread-safe.
    """

    def __init__(
        self,
        path: Path | str,
        *,
        chunk_size_bytes: int = 768 * 1024,
        flush_interval_s: float = 0.5,
        max_bagfile_size_bytes: int = 0,
        max_bagfile_duration_s: float = 0.0,
        compression: str = "zstd",
        custom_data: Mapping[str, str] | None = None,
        fsync: bool = False,
        flush_thread: bool = True,
    ) -> None:
        self.path = Path(path)
        if not 0.0 < flush_interval_s <= 1.0:
            raise ValueError(f"flush_interval_s must be in (0, 1] s, got {flush_interval_s}")
        if chunk_size_bytes <= 0 or max_bagfile_size_bytes < 0 or max_bagfile_duration_s < 0:
            raise ValueError("chunk_size_bytes must be > 0, split limits >= 0")
        _compressor(compression)
        if self.path.exists():
            raise BagWriteError(errno.EEXIST, f"{self.path}: bag exists already, not overwriting")
        self._chunk_size = int(chunk_size_bytes)
        self._interval_ns = int(flush_interval_s * 1e9)
        self._interval_s = float(flush_interval_s)
        self._max_size = int(max_bagfile_size_bytes)
        self._max_duration_ns = int(max_bagfile_duration_s * 1e9)
        self._compression = compression
        self._fsync = fsync
        self.custom_data: dict[str, str] = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, int] = {}
        self._done_files: list[McapFileWriter] = []
        self._lock = threading.RLock()
        self._closed = False
        self._error: BagWriteError | None = None
        self._pending_since = 0.0
        self._file_first_log: int | None = None
        self._last_topic = ""
        #: file splits so far, and the wall time (s) the last one held the writer (finishing the old file)
        self.rollover_count = 0
        self.last_rollover_s = 0.0
        #: background fsyncs of finished files (close() waits for them), and how long the last one took (s)
        self._syncs: list[threading.Thread] = []
        self.last_sync_s = 0.0
        self.path.mkdir(parents=True)
        self._file = self._open_file(0)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if flush_thread:
            self._thread = threading.Thread(target=self._flush_loop, name=f"bag-flush:{self.path.name}",
                                            daemon=True)
            self._thread.start()
        atexit.register(self._close_at_exit)  # a bag left open is still finished at interpreter exit

    # -- files -----------------------------------------------------------------------------------
    def _open_file(self, index: int) -> McapFileWriter:
        f = McapFileWriter(self.path / f"{self.path.name}_{index}.mcap", compression=self._compression,
                           fsync=self._fsync)
        for topic in self._topics.values():
            self._register(f, topic)
        self._file_first_log = None
        return f

    def _register(self, f: McapFileWriter, topic: _Topic) -> None:
        if topic.schema_id not in f.schemas:
            f.add_schema(topic.schema_id, topic.schema.name, topic.schema.encoding, topic.schema.text.encode())
        f.add_channel(topic.channel_id, topic.schema_id, topic.name, topic.serialization_format,
                      topic.channel_metadata())

    def _files(self) -> list[McapFileWriter]:
        if self._file in self._done_files:
            return list(self._done_files)
        return [*self._done_files, self._file]

    def info(self) -> BagInfo:
        """What is on disk now (committed chunks), as ``metadata.yaml`` describes it."""
        with self._lock:
            files = self._files()
            topics = []
            for t in self._topics.values():
                count = sum(f.channel_counts.get(t.channel_id, 0) for f in files)
                topics.append(TopicInfo(t.name, t.schema.name, t.serialization_format, t.qos_yaml,
                                        t.schema.rihs01, count))
            return BagInfo(topics=topics, files=[f.file_info() for f in files],
                           custom_data=dict(self.custom_data))

    def _metadata_records(self) -> list[tuple[str, dict[str, str]]]:
        return [("rosbag2", {"serialized_metadata": serialized_metadata(self.info()), "ros_distro": "jazzy"})]

    def _rollover(self) -> None:
        """Finish the file and open the next one, in the writing thread; the fsync of the finished file runs
        in a background thread: in the 24 h soak it held the writer 1.78 s at the 1 GiB split (~13 000
        messages queued in DDS meanwhile), the rest of the rollover takes tens of ms."""
        t0 = time.perf_counter()
        old = self._file
        old.flush_chunk()  # so that the rosbag2 record counts every message of the file
        fd = old.finish(self._metadata_records(), sync=False)
        self._done_files.append(old)
        self._file = self._open_file(len(self._done_files))
        self.rollover_count += 1
        self.last_rollover_s = time.perf_counter() - t0
        if fd is not None:
            self._syncs = [t for t in self._syncs if t.is_alive()]
            th = threading.Thread(target=self._sync_finished, args=(fd, old.path), daemon=True,
                                  name=f"bag-sync:{old.path.name}")
            self._syncs.append(th)
            th.start()

    def _sync_finished(self, fd: int, path: Path) -> None:
        """fsync + close a finished file (background); a failure stops the bag like a failed write."""
        t0 = time.perf_counter()
        try:
            os.fsync(fd)
        except OSError as exc:
            with self._lock:
                if self._error is None and not self._closed:
                    try:
                        self._fail(exc, f"syncing the finished file {path.name}")
                    except BagWriteError:
                        pass  # kept in self._error, raised by the next write/close
        finally:
            try:
                os.close(fd)
            except OSError:
                pass
        self.last_sync_s = time.perf_counter() - t0

    def _join_syncs(self) -> None:
        for th in self._syncs:
            if th is not threading.current_thread():
                th.join()
        self._syncs = []

    # -- public API ------------------------------------------------------------------------------
    def add_topic(
        self,
        name: str,
        msgtype: str,
        qos_profiles_yaml: str | None = None,
        serialization_format: str = "cdr",
        *,
        schema: MessageSchema | None = None,
    ) -> None:
        """Register a topic (idempotent for the same name and type).

        ``qos_profiles_yaml`` is the offered-QoS YAML string (``metadata.qos_profiles_yaml``);
        ``schema`` overrides the definition lookup (``schemas.message_schema``).
        """
        with self._lock:
            self._check_open(name, None)
            try:
                sch = schema or message_schema(msgtype)
            except SchemaError as exc:
                raise BagWriteError(errno.EINVAL, f"{self.path}: topic {name!r}: {exc}") from exc
            existing = self._topics.get(name)
            if existing is not None:
                if existing.schema.name != sch.name:
                    raise BagWriteError(errno.EINVAL, f"{self.path}: topic {name!r} already recorded as "
                                        f"{existing.schema.name}, cannot add it as {sch.name}")
                return
            schema_id = self._schema_ids.setdefault(sch.name, len(self._schema_ids) + 1)
            topic = _Topic(name, sch, serialization_format, qos_profiles_yaml or "[]",
                           len(self._topics) + 1, schema_id)
            try:
                self._register(self._file, topic)
            except OSError as exc:
                self._fail(exc, f"registering topic {name!r}")
            self._topics[name] = topic

    def write(
        self, topic: str, data: bytes | bytearray | memoryview, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Record one serialized message; ``log_time_ns`` = receive time, ``publish_time_ns`` = publish time."""
        with self._lock:
            self._check_open(topic, log_time_ns)
            t = self._topics.get(topic)
            if t is None:
                raise BagWriteError(errno.EINVAL, f"{self.path}: topic {topic!r} was not added (add_topic)")
            log = int(log_time_ns)
            pub = log if publish_time_ns is None else int(publish_time_ns)
            if not (0 <= log <= _MAX_TIME and 0 <= pub <= _MAX_TIME):
                raise BagWriteError(errno.EINVAL, f"{self.path}: topic {topic!r}: timestamps must be "
                                    f"unsigned 64-bit ns, got log {log} publish {pub}")
            f = self._file
            self._last_topic = topic
            try:
                if self._file_first_log is not None and (
                    (self._max_size and f.offset >= self._max_size)
                    or (self._max_duration_ns and log - self._file_first_log >= self._max_duration_ns)
                ):
                    self._rollover()
                    f = self._file
                if f.pending_messages == 0:
                    self._pending_since = time.monotonic()
                if self._file_first_log is None:
                    self._file_first_log = log
                f.add_message(t.channel_id, log, pub, data)
                if (f.pending_end - f.pending_start >= self._interval_ns or f.pending_bytes >= self._chunk_size
                        or time.monotonic() - self._pending_since >= self._interval_s):
                    f.flush_chunk()
            except OSError as exc:
                self._fail(exc, f"writing a message on {topic!r} at log time {log} ns")

    def flush(self) -> None:
        """Close the open chunk now (it is then on disk, safe from a process crash)."""
        with self._lock:
            self._check_open(None, None)
            try:
                self._file.flush_chunk()
            except OSError as exc:
                self._fail(exc, "flushing")

    def close(self) -> BagInfo:
        """Finish the open file and write ``metadata.yaml``; idempotent, safe after a failure."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        atexit.unregister(self._close_at_exit)
        self._join_syncs()  # every finished file durable before close() returns
        with self._lock:
            if self._closed:
                return self.info()
            self._closed = True
            try:
                self._file.flush_chunk()
                self._file.finish(self._metadata_records())
                self._done_files.append(self._file)
            except OSError as exc:
                self._fail(exc, "closing the bag")
            write_metadata_yaml(self.path, self.info())
            return self.info()

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def error(self) -> BagWriteError | None:
        """The failure that closed the bag (e.g. disk full found by the flush thread), if any."""
        return self._error

    def _close_at_exit(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - nothing left to report to at exit
            pass

    # -- internals -------------------------------------------------------------------------------
    def _check_open(self, topic: str | None, log_time_ns: int | None) -> None:
        if self._error is not None:
            raise BagWriteError(self._error.errno or errno.EIO, f"{self._error} (bag closed after this failure; "
                                f"rejected topic {topic!r} at {log_time_ns} ns)") from self._error
        if self._closed:
            raise BagWriteError(errno.EBADF, f"{self.path}: bag is closed (topic {topic!r}, time {log_time_ns} ns)")

    def _fail(self, exc: OSError, what: str) -> None:
        """A write failed: leave every file closed and readable up to its last chunk, then raise."""
        f = self._file
        lost = f.pending_messages
        finished = f.closed or f.finish_after_error(self._metadata_records())
        if f not in self._done_files:
            self._done_files.append(f)
        self._closed = True
        info = self.info()
        meta_note = ""
        try:
            write_metadata_yaml(self.path, info)
        except OSError as meta_exc:
            meta_note = f"; metadata.yaml could not be written ({meta_exc.strerror})"
        end = info.end_time_ns
        state = ("closed and readable" if finished and not meta_note
                 else "truncated to its last complete chunk: run recover_bag / comfort-analyze --recover")
        error = BagWriteError(
            exc.errno or errno.EIO,
            f"{f.path}: {what} failed: {exc.strerror or exc}. The bag is {state}; it holds "
            f"{info.message_count} messages up to log time {end} ns, {lost} buffered messages were lost"
            f"{meta_note}",
        )
        self._error = error
        raise error from exc

    def _flush_loop(self) -> None:
        tick = min(0.05, self._interval_s / 4)
        while not self._stop.wait(tick):
            with self._lock:
                if self._closed:
                    return
                f = self._file
                if f.pending_messages and time.monotonic() - self._pending_since >= self._interval_s:
                    try:
                        f.flush_chunk()
                    except OSError as exc:
                        try:
                            self._fail(exc, f"flushing messages of {self._last_topic!r} up to log time "
                                       f"{f.pending_end} ns")
                        except BagWriteError:
                            return  # kept in self._error, raised by the next write/close

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if exc_type is None:
            self.close()
            return
        try:  # keep what was recorded, but let the original exception propagate
            self.close()
        except BagWriteError:
            pass
