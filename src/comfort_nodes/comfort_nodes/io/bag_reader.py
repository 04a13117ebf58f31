"""Read rosbag2 bags (MCAP or SQLite3 storage) and bare ``.mcap`` files, chunk by chunk.

:func:`open_bag` accepts a rosbag2 directory (with or without ``metadata.yaml``: a recorder killed
mid-run leaves none), one ``.mcap`` or ``.db3`` file. The MCAP reader is a small streaming parser
of the MCAP v0 record format (https://mcap.dev/spec): it reads one top-level record at a time
(a chunk is at most a few MB), checks chunk CRCs, uses the chunk's MessageIndex records to find
messages without walking them in Python, and keeps going after damage:

* a truncated file ends the scan at the last whole record;
* a chunk whose CRC does not match, or that fails to decompress, is skipped;
* a corrupt record header makes the reader jump to the next chunk listed in the summary section
  (if the footer is intact) or to the next plausible chunk record;
* channels with a missing or unknown schema are reported and their messages skipped.

Every such event becomes a :class:`ReadIssue` (file, byte offset, topics, log-time range) in
``BagSource.issues``, and iterators yield a :class:`ReadBreak` marker in-stream so callers can
mark the affected time span invalid. Nothing here raises on bad data except :class:`BagOpenError`
when a path holds no bag at all.

SQLite3 storage (rosbag2 ``.db3``) is read with the standard ``sqlite3`` module, which needs no
``metadata.yaml``.
"""

from __future__ import annotations

import array
import bisect
import os
import sqlite3
import struct
import sys
import zlib
from collections.abc import Generator, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import numpy.typing as npt
import yaml

from comfort_nodes.io.imu_cdr import (
    IMU_MSGTYPE,
    ODOMETRY_MSGTYPE,
    ImuArrays,
    OdometryArrays,
    decode_imu_buffer,
    decode_odometry_buffer,
)
from comfort_nodes.io.record_kernels import (
    DECODE_IMU,
    DECODE_ODOMETRY,
    MSG_HEAD,
    MSG_MIN_LEN,
    STOP_ROOM,
    WALK_HEADER_CUT,
    WALK_OK,
    ChunkReader,
    ScanRows,
    group_by_channel,
)

try:  # ISA-L's CRC-32 (same polynomial and result as zlib.crc32, ~8x faster on 4 MB chunks)
    from isal.isal_zlib import crc32 as _crc32
except ImportError:  # pragma: no cover - optional speed-up; zlib gives the same values
    _crc32 = zlib.crc32

MCAP_MAGIC = b"\x89MCAP0\r\n"
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: metadata.yaml in ~3 ms, not ~30
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
_OP_CHUNK, _OP_MSG_INDEX, _OP_CHUNK_INDEX, _OP_DATA_END = 0x06, 0x07, 0x08, 0x0F
_OP_STATISTICS = 0x0B
_MAX_WALK_CHUNK = 256 << 20  # larger chunks are read by the per-chunk path (their own buffer)
_MAX_RECORD = 1 << 34  # 16 GiB: anything larger is a corrupt length field
_KNOWN_COMPRESSION = ("", "zstd", "lz4")


def _fmt_ns(ns: int) -> str:
    """UTC ISO 8601 for epoch stamps, seconds otherwise."""
    if ns > 10**17:
        import datetime as _dt

        return _dt.datetime.fromtimestamp(ns / 1e9, tz=_dt.UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"
    return f"{ns / 1e9:.3f} s"


class BagOpenError(OSError):
    """The path holds no readable bag (missing, not a bag, no storage files)."""


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag, as ``ros2 bag info`` lists it."""

    name: str
    msgtype: str
    offered_qos_profiles: str = ""
    message_count: int = -1  # -1: unknown until a full scan
    serialization_format: str = "cdr"


@dataclass(frozen=True)
class RawMessage:
    """One serialized message; ``data`` is the CDR payload untouched."""

    topic: str
    msgtype: str
    data: bytes
    log_time_ns: int
    publish_time_ns: int


@dataclass(frozen=True)
class ReadIssue:
    """Damage found while reading: where (file, byte offset), what (kind, message), which topics and
    log-time span (``start_ns``/``end_ns``, None if unknown)."""

    file: str
    kind: str
    message: str
    offset: int = -1
    topics: tuple[str, ...] = ()
    start_ns: int | None = None
    end_ns: int | None = None

    def describe(self) -> str:
        where = f"{self.file}" + (f" @byte {self.offset}" if self.offset >= 0 else "")
        span = ""
        if self.start_ns is not None:
            span = f", log time {_fmt_ns(self.start_ns)}" + (f" .. {_fmt_ns(self.end_ns)}" if self.end_ns is not None else "")
        tops = f", topics {', '.join(self.topics)}" if self.topics else ""
        return f"{where}: {self.kind}: {self.message}{tops}{span}"


@dataclass(frozen=True)
class ReadBreak:
    """In-stream marker: data may be missing here (see ``issue``)."""

    issue: ReadIssue


@dataclass
class ImuBatch:
    """Decoded IMU messages of one topic from one chunk; ``log_time_ns`` per message."""

    topic: str
    imu: ImuArrays
    log_time_ns: npt.NDArray[np.int64]


@dataclass
class _Channel:
    id: int
    topic: str
    msgtype: str
    encoding: str
    qos: str
    count: int = 0


@dataclass
class _Chunk:
    """An uncompressed group of records: ``buf`` and per channel the message record columns."""

    buf: npt.NDArray[np.uint8]
    records: dict[int, tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.int64]]]
    # channel id -> (log_time_ns, publish_time_ns, data_offset, data_length)
    decoded: dict[int, tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64]]] = field(default_factory=dict)
    # channel id -> (stamp_ns, values (n, 3), frame_id length) of every message (same order as records)
    # when the record scan decoded all of them (record_kernels.ScanRows.scan): Imu linear_acceleration,
    # or Odometry (chainage, speed, 0)


def _str(b: bytes | memoryview, p: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", b, p)
    return bytes(b[p + 4 : p + 4 + n]).decode("utf-8", "replace"), p + 4 + n


def _map(b: bytes | memoryview, p: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from("<I", b, p)
    end = p + 4 + n
    p += 4
    out: dict[str, str] = {}
    while p < end:
        k, p = _str(b, p)
        v, p = _str(b, p)
        out[k] = v
    return out, end


class _McapFile:
    """Streaming reader of one MCAP file."""

    def __init__(self, path: Path, hints: dict[str, TopicInfo]) -> None:
        self.path = path
        self.name = str(path)
        self.hints = hints
        self.schemas: dict[int, tuple[str, str]] = {}
        self.channels: dict[int, _Channel] = {}
        self.issues: list[ReadIssue] = []
        self._warned_channels: set[int] = set()
        self.size = path.stat().st_size
        self.summary_counts: dict[int, int] | None = None
        self.chunk_offsets: array.array[int] = array.array("Q")  # 8 bytes a chunk (a list of ints: ~36)
        self._group: list[tuple[int, dict[int, bytes], int, int, int]] = []  # (offset in _gbuf, indexes, pos, start, end)
        self._group_bytes = 0
        self._gbuf: npt.NDArray[np.uint8] | None = None  # the current group's decompressed bytes
        self._zstd: Any = None  # zstandard.ZstdDecompressor, created on the first zstd chunk
        self._rows: ScanRows | None = None  # the current group's message records, scanned chunk by chunk
        self._spare: npt.NDArray[np.uint8] | None = None  # the last group's buffer, reused when free
        self._spare_rows: ScanRows | None = None  # the last group's row table (group_by_channel copied it out)
        self._decode = np.zeros(65536, np.uint8)  # channel id -> what the record scan decodes (Imu, Odometry in CDR)
        self._reader = ChunkReader(self.size) if ChunkReader.available else None  # compiled block walk
        self._read_summary()

    # -- summary (optional: a killed recorder leaves none) -------------------------------------
    def _read_summary(self) -> None:
        try:
            with self.path.open("rb") as f:
                if f.read(8) != MCAP_MAGIC:
                    raise BagOpenError(f"{self.name}: not an MCAP file (bad magic)")
                if self.size < 8 + 9 + 20 + 8:
                    return
                f.seek(self.size - 8 - 29)
                tail = f.read(29 + 8)
                if tail[-8:] != MCAP_MAGIC or tail[0] != _OP_FOOTER:
                    return
                summary_start, _summary_offset_start, _crc = struct.unpack_from("<QQI", tail, 9)
                if not 8 < summary_start < self.size:
                    return
                f.seek(summary_start)
                blob = f.read(self.size - 8 - 29 - summary_start)
        except OSError as exc:
            raise BagOpenError(f"{self.name}: cannot read: {exc}") from exc
        p = 0
        counts: dict[int, int] = {}
        try:
            while p + 9 <= len(blob):
                op, ln = blob[p], struct.unpack_from("<Q", blob, p + 1)[0]
                body = memoryview(blob)[p + 9 : p + 9 + ln]
                if len(body) != ln:
                    break
                if op == _OP_SCHEMA:
                    self._schema(body)
                elif op == _OP_CHANNEL:
                    self._channel(body)
                elif op == _OP_CHUNK_INDEX:
                    self.chunk_offsets.append(struct.unpack_from("<Q", body, 16)[0])
                elif op == _OP_STATISTICS:
                    # message_count u64, schema/channel/attachment/metadata/chunk counts u16+4*u32,
                    # start/end time 2*u64, then the channel_message_counts map at byte 42
                    (nmap,) = struct.unpack_from("<I", body, 42)
                    q = 46
                    while q < 46 + nmap:
                        cid, cnt = struct.unpack_from("<HQ", body, q)
                        counts[cid] = cnt
                        q += 10
                p += 9 + ln
        except (struct.error, UnicodeDecodeError):
            return
        if counts:
            self.summary_counts = counts
        if any(a > b for a, b in zip(self.chunk_offsets, self.chunk_offsets[1:], strict=False)):
            self.chunk_offsets = array.array("Q", sorted(self.chunk_offsets))

    def _schema(self, body: bytes | memoryview) -> None:
        (sid,) = struct.unpack_from("<H", body, 0)
        name, p = _str(body, 2)
        enc, p = _str(body, p)
        self.schemas[sid] = (name, enc)

    def _channel(self, body: bytes | memoryview) -> None:
        cid, sid = struct.unpack_from("<HH", body, 0)
        topic, p = _str(body, 4)
        enc, p = _str(body, p)
        meta, p = _map(body, p)
        if cid in self.channels:
            return
        msgtype = self.schemas.get(sid, ("", ""))[0]
        if not msgtype and topic in self.hints:
            msgtype = self.hints[topic].msgtype
        self.channels[cid] = _Channel(cid, topic, msgtype, enc, meta.get("offered_qos_profiles", ""))
        if enc == "cdr":
            self._decode[cid] = {IMU_MSGTYPE: DECODE_IMU, ODOMETRY_MSGTYPE: DECODE_ODOMETRY}.get(msgtype, 0)
        if not msgtype:
            self.issues.append(ReadIssue(self.name, "missing schema",
                                         f"channel {cid} has schema id {sid}, which is not in the file; its messages are skipped",
                                         topics=(topic,)))

    # -- record scan --------------------------------------------------------------------------
    def _resync(self, f: BinaryIO, bad_at: int) -> int | None:
        """Offset of the next chunk after ``bad_at``: from the summary's chunk index, else by search."""
        k = bisect.bisect_right(self.chunk_offsets, bad_at)  # the first chunk after bad_at (sorted)
        if k < len(self.chunk_offsets):
            return int(self.chunk_offsets[k])
        pos = bad_at + 1
        block = 1 << 20
        while pos < self.size:
            f.seek(pos)
            data = f.read(block + 64)
            i = data.find(b"\x06")
            while i != -1 and i + 45 <= len(data):
                ln = struct.unpack_from("<Q", data, i + 1)[0]
                start, end, usize = struct.unpack_from("<QQQ", data, i + 9)
                (clen,) = struct.unpack_from("<I", data, i + 37)
                if (ln < self.size - pos - i and start <= end and usize < _MAX_RECORD and clen <= 4
                        and data[i + 41 : i + 41 + clen].decode("latin1") in _KNOWN_COMPRESSION):
                    return pos + i
                i = data.find(b"\x06", i + 1)
            pos += block
        return None

    def iter_chunks(self) -> Iterator[_Chunk | ReadBreak]:
        """Top-level scan: yields chunks (with their message columns) and breaks where data is lost."""
        with self.path.open("rb", buffering=1 << 16) as f:
            f.seek(8)
            pos = 8
            pending: tuple[int, bytes] | None = None  # (offset, chunk body) waiting for its indexes
            indexes: dict[int, bytes] = {}
            loose: list[tuple[int, bytes]] = []  # top-level (unchunked) message records
            skip, backoff = 0, 16  # chunks left for the per-record path before the compiled walk is tried again
            while True:
                head = f.read(9)
                if len(head) == 0:
                    break
                if len(head) < 9:
                    self._issue("truncated", f"file ends inside a record header ({len(head)} of 9 bytes)", pos)
                    break
                op = head[0]
                (ln,) = struct.unpack_from("<Q", head, 1)
                if op == 0x89 and head[:8] == MCAP_MAGIC[:8][: len(head)]:  # trailing magic
                    break
                bad_len = ln > _MAX_RECORD or pos + 9 + ln > self.size
                if bad_len or op == 0 or op > 0x10:
                    truncated = bad_len and op in (_OP_CHUNK, _OP_MESSAGE, _OP_MSG_INDEX) and ln <= _MAX_RECORD
                    if pending is not None:
                        yield from self._finish_chunk(*pending, indexes)
                        pending, indexes = None, {}
                    nxt = self._resync(f, pos)
                    kind = "truncated" if truncated and nxt is None else "corrupt record"
                    msg = (f"record (opcode 0x{op:02x}) claims {ln} bytes but the file ends at byte {self.size}"
                           if truncated else f"invalid record header (opcode 0x{op:02x}, length {ln})")
                    salvage = op == _OP_CHUNK and ln <= _MAX_RECORD
                    issue = self._issue(kind, msg + ("; complete messages of this chunk salvaged (CRC not checkable)" if salvage else "")
                                        + ("; skipping to the next chunk" if nxt else "; nothing readable after it"), pos)
                    yield from self._flush_group()
                    yield ReadBreak(issue)
                    if salvage:
                        f.seek(pos + 9)
                        yield from self._salvage(pos, f.read((nxt if nxt is not None else self.size) - pos - 9))
                    if nxt is None:
                        break
                    f.seek(nxt)
                    pos = nxt
                    continue
                if op == _OP_MSG_INDEX and pending is not None:
                    body = f.read(ln)
                    (cid,) = struct.unpack_from("<H", body, 0)
                    indexes[cid] = body
                    pos += 9 + ln
                    continue
                if pending is not None:
                    yield from self._finish_chunk(*pending, indexes)
                    pending, indexes = None, {}
                if op == _OP_CHUNK and self._reader is not None and not loose:
                    if skip:  # the walk stopped at a chunk lately: this many chunks per record first
                        skip -= 1
                    else:
                        got = yield from self._walk_block(f, pos)
                        if got:
                            pos, backoff = pos + got, 16
                            f.seek(pos)
                            continue
                        f.seek(pos + 9)
                        skip, backoff = backoff, min(2 * backoff, 1 << 16)
                if op == _OP_CHUNK:
                    pending = (pos, f.read(ln))
                elif op == _OP_MESSAGE:
                    loose.append((pos, head + f.read(ln)))
                    if len(loose) >= 4096:
                        yield from self._loose(loose)
                        loose = []
                elif op in (_OP_SCHEMA, _OP_CHANNEL):
                    rec = memoryview(f.read(ln))
                    if loose:
                        yield from self._loose(loose)
                        loose = []
                    try:
                        (self._schema if op == _OP_SCHEMA else self._channel)(rec)
                    except (struct.error, UnicodeDecodeError):
                        self._issue("corrupt record", f"unreadable {'schema' if op == _OP_SCHEMA else 'channel'} record", pos)
                elif op in (_OP_DATA_END, _OP_FOOTER):
                    break  # the summary was read up front
                else:
                    f.seek(ln, os.SEEK_CUR)
                pos += 9 + ln
            if pending is not None:
                yield from self._finish_chunk(*pending, indexes)
            if loose:
                yield from self._loose(loose)
            yield from self._flush_group()

    def _walk_block(self, f: BinaryIO, pos: int) -> Generator[_Chunk | ReadBreak, None, int]:
        """The compiled walk (native.ChunkReader: chunks decompressed, CRC-checked and scanned in one call
        per file block) from ``pos``; returns the bytes it consumed, 0 when the record at ``pos`` is
        one for the per-record path (any other record, a bad length, a frame that is not right, ...)."""
        assert self._reader is not None
        for room in (1 << 20, 0):
            if self._gbuf is None:
                self._group_slot(max(room, self._reader.need))  # a new group buffer (GROUP_BYTES + that)
            assert self._gbuf is not None
            if self._rows is None:
                self._rows = self._new_rows(self._gbuf.shape[0])
            consumed, gused, nc, k, status, stop, reason = self._reader.read(
                f, pos, self._gbuf, self._group_bytes, GROUP_BYTES, self._decode, self._rows)
            if consumed or reason != STOP_ROOM or not room or self._reader.need > _MAX_WALK_CHUNK:
                break
            # a chunk larger than the room left in the group buffer: the group so far goes out, and the
            # next buffer is made large enough for it
            if self._group:
                yield from self._flush_group()
            else:
                self._gbuf = None
        if nc:
            assert self._gbuf is not None and self._rows is not None
            table = self._reader.chunks[:nc].tolist()
            self._group.extend((lo, {}, cpos, start, end) for lo, _n, cpos, start, end in table)
            self._group_bytes = gused
            if k or status != WALK_OK:
                _lo, _n, cpos, start, end = table[-1]
                yield from self._after_scan(self._gbuf, self._rows, k, status, stop, cpos, start, end)
            if self._group_bytes >= GROUP_BYTES:
                yield from self._flush_group()
        return int(consumed)

    def _issue(self, kind: str, message: str, offset: int = -1, topics: tuple[str, ...] = (),
               start_ns: int | None = None, end_ns: int | None = None) -> ReadIssue:
        issue = ReadIssue(self.name, kind, message, offset, topics, start_ns, end_ns)
        self.issues.append(issue)
        return issue

    def _loose(self, recs: list[tuple[int, bytes]]) -> Iterator[_Chunk | ReadBreak]:
        buf = np.frombuffer(b"".join(r for _, r in recs), np.uint8)
        yield from self._flush_group()
        yield from self._parse_chunk(buf, recs[0][0])

    def _finish_chunk(self, pos: int, body: bytes, indexes: dict[int, bytes]) -> Iterator[_Chunk | ReadBreak]:
        try:
            start, end, usize, crc = struct.unpack_from("<QQQI", body, 0)
            comp, p = _str(body, 28)
            (csize,) = struct.unpack_from("<Q", body, p)
            data = memoryview(body)[p + 8 : p + 8 + csize]
        except (struct.error, UnicodeDecodeError):
            yield from self._flush_group()
            yield ReadBreak(self._issue("corrupt chunk", "unreadable chunk header; chunk skipped", pos))
            return
        # fast path: decompress (or copy) straight into the group buffer, no per-chunk bytes object
        slot = None
        if comp == "" and len(data) == usize:
            slot = self._group_slot(usize)
            slot[:] = np.frombuffer(data, np.uint8)
        elif comp == "zstd":
            slot = self._zstd_into(data, usize)
        if slot is not None and not (crc and _crc32(slot.data) != crc):
            yield from self._add_to_group(indexes, pos, start, end, usize)
            return
        # anything unusual: the plain path below, which names the problem
        topics = tuple(sorted(self.channels[c].topic for c in indexes if c in self.channels))
        try:
            if comp == "":
                raw = bytes(data)
            elif comp == "zstd":
                if self._zstd is None:
                    import zstandard

                    self._zstd = zstandard.ZstdDecompressor()  # one per file: reused for every chunk
                raw = self._zstd.decompress(data, max_output_size=usize)
            elif comp == "lz4":
                import lz4.frame

                raw = lz4.frame.decompress(data)
            else:
                yield from self._flush_group()
                yield ReadBreak(self._issue("unsupported compression", f"chunk compression {comp!r}; chunk skipped",
                                            pos, topics, start, end))
                return
        except Exception as exc:  # noqa: BLE001 - corrupt compressed data raises library-specific errors
            yield from self._flush_group()
            yield ReadBreak(self._issue("corrupt chunk", f"decompression failed ({type(exc).__name__}: {exc}); chunk skipped",
                                        pos, topics, start, end))
            return
        if len(raw) != usize or (crc and _crc32(raw) != crc):
            what = "size mismatch" if len(raw) != usize else "CRC mismatch"
            yield from self._flush_group()
            yield ReadBreak(self._issue("corrupt chunk", f"{what} in chunk data; chunk skipped", pos, topics, start, end))
            return
        self._group_slot(len(raw))[:] = np.frombuffer(raw, np.uint8)
        yield from self._add_to_group(indexes, pos, start, end, len(raw))

    def _group_slot(self, n: int) -> npt.NDArray[np.uint8]:
        """``n`` writable bytes after the current group's data in its buffer (grown by a copy if needed)."""
        used = self._group_bytes
        if self._gbuf is None and self._spare is not None and self._spare.shape[0] >= GROUP_BYTES + n \
                and sys.getrefcount(self._spare) == 2:  # no chunk, view or batch of an earlier group holds it
            self._gbuf = self._spare  # written pages, no page faults (~-10 % of the read time)
        self._spare = None
        if self._gbuf is None or used + n > self._gbuf.shape[0]:
            cap = max(GROUP_BYTES + n, used + n, 2 * self._gbuf.shape[0] if self._gbuf is not None else 0)
            new = np.empty(cap, np.uint8)
            if used and self._gbuf is not None:
                new[:used] = self._gbuf[:used]
            self._gbuf = new
        return self._gbuf[used : used + n]

    def _new_rows(self, nbytes: int) -> ScanRows:
        """A row table for a group of ``nbytes`` (the last group's when it is large enough)."""
        rows, self._spare_rows = self._spare_rows, None
        if rows is None or rows.cap < nbytes // 31 + 1:
            rows = ScanRows(nbytes)
        return rows

    def _zstd_into(self, data: memoryview, usize: int) -> npt.NDArray[np.uint8] | None:
        """The zstd frame ``data`` decompressed into the group buffer; None if it is not exactly one
        well-formed frame of ``usize`` bytes (the caller then takes the plain path, which reports why)."""
        import zstandard

        if self._zstd is None:
            self._zstd = zstandard.ZstdDecompressor()  # one per file: reused for every chunk
        try:
            if usize >= _MAX_RECORD or zstandard.frame_content_size(data) != usize:
                return None
            slot = self._group_slot(usize)
            out = slot.data
            got = 0
            with self._zstd.stream_reader(data) as reader:
                while got < usize:
                    k = reader.readinto(out[got:])
                    if not k:
                        break
                    got += k
                if got != usize or reader.read(1):
                    return None
        except zstandard.ZstdError:
            return None
        return slot

    def _add_to_group(self, indexes: dict[int, bytes], pos: int, start: int, end: int, n: int) -> Iterator[_Chunk | ReadBreak]:
        assert self._gbuf is not None
        if self._rows is None:
            self._rows = self._new_rows(max(GROUP_BYTES, self._gbuf.shape[0]))
        lo = self._group_bytes
        self._group.append((lo, indexes, pos, start, end))
        self._group_bytes += n
        # scanned now, while the chunk just decompressed is in the cache
        yield from self._scan(self._gbuf, lo, lo + n, self._rows, pos, start, end)
        if self._group_bytes >= GROUP_BYTES:
            yield from self._flush_group()

    def _scan(self, buf: npt.NDArray[np.uint8], lo: int, hi: int, rows: ScanRows, pos: int, start: int | None,
              end: int | None, quiet_tail: bool = False) -> Iterator[ReadBreak]:
        """Add the message records of the chunk ``buf[lo:hi]`` to ``rows``; read its schema and channel
        records; a record that is cut short or overruns the chunk ends the walk with an issue."""
        k, status, stop = rows.scan(buf, lo, hi, self._decode)
        yield from self._after_scan(buf, rows, k, status, stop, pos, start, end, quiet_tail)

    def _after_scan(self, buf: npt.NDArray[np.uint8], rows: ScanRows, k: int, status: int, stop: int, pos: int,
                    start: int | None, end: int | None, quiet_tail: bool = False) -> Iterator[ReadBreak]:
        """The schema and channel records a chunk's scan found, and an issue if its walk did not end cleanly."""
        raw = buf.data
        for op, off, ln in rows.others[:k].tolist():
            if op not in (_OP_SCHEMA, _OP_CHANNEL):
                continue
            try:
                (self._schema if op == _OP_SCHEMA else self._channel)(raw[off + 9 : off + 9 + ln])
            except (struct.error, UnicodeDecodeError):
                yield ReadBreak(self._issue("corrupt chunk", f"unreadable record (opcode 0x{op:02x}) in chunk", pos,
                                            start_ns=start, end_ns=end))
        if status != WALK_OK and not quiet_tail:
            msg = ("record header cut short inside chunk" if status == WALK_HEADER_CUT else
                   f"record (opcode 0x{int(buf[stop]):02x}) overruns the chunk; rest of chunk skipped")
            yield ReadBreak(self._issue("corrupt chunk", msg, pos, start_ns=start, end_ns=end))

    def _flush_group(self) -> Iterator[_Chunk | ReadBreak]:
        """The chunks gathered so far as one buffer and one set of message columns (fewer, larger
        numpy calls downstream)."""
        if not self._group or self._gbuf is None or self._rows is None:
            return
        group, self._group = self._group, []
        self._spare = self._gbuf  # reused for a later group once nothing refers to it any more (_group_slot)
        buf, self._gbuf = self._gbuf[: self._group_bytes], None
        rows, self._rows = self._rows, None
        self._group_bytes = 0
        yield from self._columns(buf, rows, group[0][2])
        rows.clear()
        self._spare_rows = rows

    def _salvage(self, pos: int, body: bytes) -> Iterator[_Chunk | ReadBreak]:
        """Complete records of a cut-off chunk (the file ends, or the next chunk starts, inside it)."""
        yield from self._flush_group()
        try:
            start, end, usize, _crc = struct.unpack_from("<QQQI", body, 0)
            comp, p = _str(body, 28)
            data = body[p + 8 :]
            if comp == "":
                raw = data
            elif comp == "zstd":
                import zstandard

                raw = b""
                try:
                    dobj = zstandard.ZstdDecompressor().decompressobj()
                    raw = dobj.decompress(data)
                except zstandard.ZstdError:
                    pass
            elif comp == "lz4":
                import lz4.frame

                raw = b""
                try:
                    raw = lz4.frame.LZ4FrameDecompressor().decompress(data)
                except RuntimeError:
                    pass
            else:
                return
        except (struct.error, UnicodeDecodeError):
            return
        raw = raw[:usize]
        if len(raw) >= 9:
            yield from self._parse_chunk(np.frombuffer(raw, np.uint8), pos, start, end, quiet_tail=True)

    def _parse_chunk(self, buf: npt.NDArray[np.uint8], pos: int, start: int | None = None, end: int | None = None,
                     quiet_tail: bool = False) -> Iterator[_Chunk | ReadBreak]:
        """Message columns of one buffer of records (loose top-level messages, a salvaged chunk)."""
        rows = ScanRows(buf.shape[0])
        yield from self._scan(buf, 0, buf.shape[0], rows, pos, start, end, quiet_tail)
        yield from self._columns(buf, rows, pos)

    def _columns(self, buf: npt.NDArray[np.uint8], rows: ScanRows, pos: int) -> Iterator[_Chunk]:
        """The scanned message records by channel: log-time order within a channel (file order where
        log times tie), and the Imu / Odometry messages the scan decoded."""
        if not rows.n:
            return
        r_all, acc_all, groups = group_by_channel(rows.rows, rows.acc, rows.n)
        records = {}
        decoded = {}
        for cid, a, b in groups.tolist():
            r = r_all[:, a:b]
            lt = r[3]
            cnt = b - a
            if cid not in self.channels:
                if cid not in self._warned_channels:
                    self._warned_channels.add(cid)
                    self._issue("unknown channel", f"{cnt}+ messages on channel id {cid}, which has no channel record; skipped",
                                pos, start_ns=int(lt[0]))
                continue
            acc = acc_all[a:b]
            if cnt > 1 and not bool(np.all(lt[1:] >= lt[:-1])):
                o = np.argsort(lt, kind="stable")
                r, acc = r[:, o], acc[o]
                lt = r[3]
            records[cid] = (lt, r[4], r[0] + MSG_HEAD, r[1] - MSG_MIN_LEN)
            if bool(r[7].all()):
                decoded[cid] = (r[5], acc, r[6])
            self.channels[cid].count += cnt
        yield _Chunk(buf, records, decoded)


GROUP_BYTES = 8 << 20  # parse several small decompressed chunks at once (= MERGE_BYTES: one group is one decode batch, no second copy)
MERGE_BYTES = 8 << 20  # decode the IMU messages of several small chunks at once (crash-safe recorders close a chunk every 0.5 s)
# 8 MiB (was 4): ~14 k samples per IMU topic and group on recorder bags, so each read batch reaches the
# analyser's PUSH_BATCH alone (no queue concatenation) and the per-group Python and numpy overhead is paid
# half as often: ~-12 % CPU of the whole 1-hour analysis (A/B at load 11); +15 MB scan peak (16 MiB: +47 MB)


def _merge(chunks: list[_Chunk]) -> _Chunk | None:
    """One chunk-like view of several consecutive chunks (records of each channel concatenated in order)."""
    if not chunks:
        return None
    if len(chunks) == 1:
        return chunks[0]
    buf = np.concatenate([c.buf for c in chunks])
    base = np.cumsum([0] + [c.buf.shape[0] for c in chunks[:-1]])
    records: dict[int, list[tuple[Any, ...]]] = {}
    for c, b0 in zip(chunks, base.tolist(), strict=True):
        for cid, (lt, pt, do, dl) in c.records.items():
            records.setdefault(cid, []).append((lt, pt, do + b0, dl))
    merged = {cid: tuple(np.concatenate([p[k] for p in parts]) for k in range(4)) for cid, parts in records.items()}
    decoded = {cid: tuple(np.concatenate([c.decoded[cid][k] for c in chunks if cid in c.records]) for k in range(3))
               for cid in merged if all(cid in c.decoded for c in chunks if cid in c.records)}
    return _Chunk(buf, merged, decoded)  # type: ignore[arg-type]


def _scanned_imu(buf: npt.NDArray[np.uint8], data_off: npt.NDArray[np.int64], t_ns: npt.NDArray[np.int64],
                 acc: npt.NDArray[np.float64], flen: npt.NDArray[np.int64]) -> ImuArrays:
    """ImuArrays of messages the record scan decoded; frame ids as decode_imu_buffer reports them
    (one per frame_id length, ascending)."""
    one = int(flen[0]) == int(flen.min()) == int(flen.max())
    first = [0] if one else [int(np.argmax(flen == k)) for k in np.unique(flen).tolist()]
    raw = buf.data
    ids = {bytes(raw[data_off[i] + 16 : data_off[i] + 16 + int(flen[i]) - 1]).decode("utf-8", "replace"): None for i in first}
    return ImuArrays(t_ns=t_ns, linear_acceleration=acc, frame_ids=tuple(ids))


class BagSource:
    """A bag opened for reading: ``topics``, ``messages()``, ``iter_imu_batches()``, ``imu_arrays()``.

    ``issues`` collects every :class:`ReadIssue` found so far (it grows while iterating).
    """

    def __init__(self, path: Path, files: list[Path], storage: str, hints: dict[str, TopicInfo],
                 metadata_present: bool) -> None:
        self.path = path
        self.files = files
        self.storage = storage
        self.metadata_present = metadata_present
        self._hints = hints
        self._issues: list[ReadIssue] = []
        self._mcaps: list[_McapFile] = []
        self._topics: list[TopicInfo] | None = None
        if storage == "mcap":
            for p in files:
                try:
                    self._mcaps.append(_McapFile(p, hints))
                except BagOpenError as exc:
                    self._issues.append(ReadIssue(str(p), "unreadable file", str(exc)))
            if not self._mcaps:
                raise BagOpenError(f"{path}: no readable MCAP file ({'; '.join(i.message for i in self._issues)})")

    @property
    def issues(self) -> list[ReadIssue]:
        out = list(self._issues)
        for m in self._mcaps:
            out.extend(m.issues)
        return out

    # -- topics ---------------------------------------------------------------------------------
    @property
    def topics(self) -> list[TopicInfo]:
        """Topics with type, QoS and message count (from the summary, ``metadata.yaml`` or a scan)."""
        if self._topics is None:
            self._topics = self._load_topics()
        return self._topics

    def _load_topics(self) -> list[TopicInfo]:
        if self.storage == "sqlite3":
            out: dict[str, TopicInfo] = {}
            for db in self.files:
                for t in _sqlite_topics(db):
                    prev = out.get(t.name)
                    cnt = t.message_count + (prev.message_count if prev else 0)
                    out[t.name] = TopicInfo(t.name, t.msgtype, t.offered_qos_profiles, cnt, t.serialization_format)
            return list(out.values())
        counts: dict[str, int] = {}
        info: dict[str, _Channel] = {}
        need_scan = any(m.summary_counts is None for m in self._mcaps)
        if need_scan and self._hints and self.metadata_present:
            return list(self._hints.values())
        if need_scan:
            for m in self._mcaps:
                if m.summary_counts is None:
                    for _ in m.iter_chunks():
                        pass
        for m in self._mcaps:
            for cid, ch in m.channels.items():
                info.setdefault(ch.topic, ch)
                n = m.summary_counts.get(cid, 0) if m.summary_counts is not None else ch.count
                counts[ch.topic] = counts.get(ch.topic, 0) + n
            if m.summary_counts is None:
                for ch in m.channels.values():
                    ch.count = 0
        return [TopicInfo(t, ch.msgtype, ch.qos, counts[t], ch.encoding) for t, ch in info.items()]

    def topics_of_type(self, msgtype: str) -> list[str]:
        return [t.name for t in self.topics if t.msgtype == msgtype]

    # -- raw messages ---------------------------------------------------------------------------
    def messages(self, topics: Iterable[str] | None = None, start_ns: int | None = None,
                 with_breaks: bool = False) -> Iterator[RawMessage]:
        """Serialized messages in file order (log-time order within each chunk).

        ``topics`` selects topic names, ``start_ns`` drops messages logged earlier. With
        ``with_breaks`` the iterator also yields :class:`ReadBreak` markers where data was lost.
        """
        want = set(topics) if topics is not None else None
        if self.storage == "sqlite3":
            for db in self.files:
                yield from _sqlite_messages(db, want, start_ns)  # type: ignore[misc]
            return
        for m in self._mcaps:
            for item in m.iter_chunks():
                if isinstance(item, ReadBreak):
                    if with_breaks:
                        yield item  # type: ignore[misc]
                    continue
                rows = []
                for cid, (lt, pt, do, dl) in item.records.items():
                    ch = m.channels[cid]
                    if (want is not None and ch.topic not in want) or not ch.msgtype:
                        continue
                    for i in range(lt.shape[0]):
                        if start_ns is not None and lt[i] < start_ns:
                            continue
                        rows.append((int(lt[i]), int(do[i]), int(dl[i]), int(pt[i]), ch))
                rows.sort(key=lambda r: (r[0], r[1]))
                raw = item.buf.data
                for lt_i, o, n, pt_i, ch in rows:
                    yield RawMessage(ch.topic, ch.msgtype, bytes(raw[o : o + n]), lt_i, pt_i)

    # -- fast paths -----------------------------------------------------------------------------
    def iter_batches(self, topics: Iterable[str] | None = None) -> Iterator[ImuBatch | tuple[str, OdometryArrays] | ReadBreak]:
        """Chunk by chunk: decoded :class:`ImuBatch` for ``sensor_msgs/Imu`` topics, ``(topic,
        OdometryArrays)`` for ``nav_msgs/Odometry`` topics, and :class:`ReadBreak` markers."""
        want = set(topics) if topics is not None else None
        if self.storage == "sqlite3":
            yield from self._sqlite_batches(want)
            return
        for m in self._mcaps:
            pending: list[_Chunk] = []
            size = 0
            for item in m.iter_chunks():
                if isinstance(item, ReadBreak):
                    yield from self._decode(m, _merge(pending), want)
                    pending, size = [], 0
                    yield item
                    continue
                pending.append(item)
                size += item.buf.shape[0]
                item = None  # type: ignore[assignment]  # (the reader reuses a group buffer nothing refers to)
                if size >= MERGE_BYTES:
                    yield from self._decode(m, _merge(pending), want)
                    pending, size = [], 0
            yield from self._decode(m, _merge(pending), want)

    def _decode(self, m: _McapFile, item: _Chunk | None, want: set[str] | None) -> Iterator[ImuBatch | tuple[str, OdometryArrays] | ReadBreak]:
        if item is None:
            return
        # odometry first, so a consumer has the chainage before the IMU samples of these chunks
        recs = sorted(item.records.items(), key=lambda kv: m.channels[kv[0]].msgtype != ODOMETRY_MSGTYPE)
        for cid, (lt, _pt, do, dl) in recs:
            ch = m.channels[cid]
            if want is not None and ch.topic not in want:
                continue
            if ch.msgtype in (IMU_MSGTYPE, ODOMETRY_MSGTYPE) and ch.encoding != "cdr":
                if cid not in m._warned_channels:
                    m._warned_channels.add(cid)
                    yield ReadBreak(m._issue("unsupported encoding", f"{ch.msgtype} in message encoding {ch.encoding!r} "
                                             "(only 'cdr' is decoded); topic skipped", topics=(ch.topic,),
                                             start_ns=int(lt[0])))
                continue
            if ch.msgtype == IMU_MSGTYPE:
                pre = item.decoded.get(cid)
                imu = decode_imu_buffer(item.buf, do, dl) if pre is None else _scanned_imu(item.buf, do, *pre)
                if imu.bad_index.size:
                    yield ReadBreak(m._issue("undecodable message", f"{imu.bad_index.size} malformed sensor_msgs/Imu message(s) skipped",
                                             topics=(ch.topic,), start_ns=int(lt[imu.bad_index[0]])))
                    keep = np.setdiff1d(np.arange(lt.shape[0]), imu.bad_index)
                    lt = lt[keep]
                yield ImuBatch(ch.topic, imu, lt)
            elif ch.msgtype == ODOMETRY_MSGTYPE:
                pre = item.decoded.get(cid)
                yield ch.topic, (decode_odometry_buffer(item.buf, do, dl) if pre is None else
                                 OdometryArrays(pre[0], np.ascontiguousarray(pre[1][:, 0]), np.ascontiguousarray(pre[1][:, 1])))

    def _sqlite_batches(self, want: set[str] | None) -> Iterator[ImuBatch | tuple[str, OdometryArrays] | ReadBreak]:
        pend: dict[str, list[RawMessage]] = {}

        def flush(topic: str) -> Iterator[ImuBatch | tuple[str, OdometryArrays]]:
            msgs = pend.pop(topic, [])
            if not msgs:
                return
            lens = np.array([len(x.data) for x in msgs], np.int64)
            offs = np.concatenate([[0], np.cumsum(lens)[:-1]]).astype(np.int64)
            buf = b"".join(x.data for x in msgs)
            if msgs[0].msgtype == IMU_MSGTYPE:
                imu = decode_imu_buffer(buf, offs, lens)
                lt = np.array([x.log_time_ns for x in msgs], np.int64)
                if imu.bad_index.size:
                    lt = np.delete(lt, imu.bad_index)
                yield ImuBatch(topic, imu, lt)
            else:
                yield topic, decode_odometry_buffer(buf, offs, lens)

        for db in self.files:
            try:
                for msg in _sqlite_messages(db, want, None):
                    if msg.msgtype not in (IMU_MSGTYPE, ODOMETRY_MSGTYPE):
                        continue
                    pend.setdefault(msg.topic, []).append(msg)
                    if len(pend[msg.topic]) >= 8192:
                        yield from flush(msg.topic)
            except (sqlite3.Error, BagOpenError) as exc:
                for t in list(pend):
                    yield from flush(t)
                issue = ReadIssue(str(db), "corrupt database", f"SQLite3 error while reading: {exc}; rest of file skipped")
                self._issues.append(issue)
                yield ReadBreak(issue)
        for t in list(pend):
            yield from flush(t)

    def iter_imu_batches(self, topic: str) -> Iterator[ImuBatch]:
        """Decoded batches of one ``sensor_msgs/Imu`` topic, chunk by chunk (bounded memory)."""
        for b in self.iter_batches([topic]):
            if isinstance(b, ImuBatch):
                yield b

    def imu_arrays(self, topic: str) -> ImuArrays:
        """The whole ``sensor_msgs/Imu`` topic as arrays (t_ns = header stamp, linear_acceleration)."""
        parts = list(self.iter_imu_batches(topic))
        if not parts:
            return ImuArrays(t_ns=np.empty(0, np.int64), linear_acceleration=np.empty((0, 3)))
        return ImuArrays(
            t_ns=np.concatenate([p.imu.t_ns for p in parts]),
            linear_acceleration=np.concatenate([p.imu.linear_acceleration for p in parts]),
            frame_ids=tuple(dict.fromkeys(f for p in parts for f in p.imu.frame_ids)),
        )

    def close(self) -> None:
        """Nothing stays open between iterations; kept for the context-manager protocol."""

    def __enter__(self) -> BagSource:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# -- SQLite3 storage ------------------------------------------------------------------------------
def _sqlite_connect(db: Path) -> sqlite3.Connection:
    return sqlite3.connect(f"file:{db}?mode=ro", uri=True)


def _sqlite_topics(db: Path) -> list[TopicInfo]:
    try:
        con = _sqlite_connect(db)
        try:
            cols = [r[1] for r in con.execute("PRAGMA table_info(topics)")]
            qos = "offered_qos_profiles" if "offered_qos_profiles" in cols else "''"
            rows = con.execute(f"SELECT id, name, type, serialization_format, {qos} FROM topics").fetchall()
            counts = dict(con.execute("SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id").fetchall())
        finally:
            con.close()
    except sqlite3.Error as exc:
        raise BagOpenError(f"{db}: unreadable SQLite3 bag: {exc}") from exc
    return [TopicInfo(name, typ, q or "", int(counts.get(i, 0)), fmt) for i, name, typ, fmt, q in rows]


def _sqlite_messages(db: Path, want: set[str] | None, start_ns: int | None) -> Iterator[RawMessage]:
    try:
        con = _sqlite_connect(db)
    except sqlite3.Error as exc:
        raise BagOpenError(f"{db}: unreadable SQLite3 bag: {exc}") from exc
    try:
        topics = {i: (n, t) for i, n, t in con.execute("SELECT id, name, type FROM topics")}
        cur = con.execute("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id")
        while True:
            rows = cur.fetchmany(4096)
            if not rows:
                break
            for tid, ts, data in rows:
                name, typ = topics.get(tid, ("", ""))
                if not name or (want is not None and name not in want) or (start_ns is not None and ts < start_ns):
                    continue
                yield RawMessage(name, typ, bytes(data), int(ts), int(ts))
    finally:
        con.close()


# -- opening --------------------------------------------------------------------------------------
def _metadata_hints(meta: dict[str, Any]) -> dict[str, TopicInfo]:
    info = meta.get("rosbag2_bagfile_information", meta)
    out = {}
    for entry in info.get("topics_with_message_count", []) or []:
        tm = entry.get("topic_metadata", {})
        qos = tm.get("offered_qos_profiles", "")
        if not isinstance(qos, str):  # libyaml's emitter: the same text as safe_dump (31 profiles checked), 4x faster
            qos = yaml.dump(qos, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper))
        out[tm.get("name", "")] = TopicInfo(tm.get("name", ""), tm.get("type", ""), qos,
                                            int(entry.get("message_count", -1)), tm.get("serialization_format", "cdr"))
    return out


def _split_index(p: Path) -> tuple[int, str]:
    stem = p.stem
    tail = stem.rsplit("_", 1)[-1]
    return (int(tail) if tail.isdigit() else -1, p.name)


def open_bag(path: str | os.PathLike[str]) -> BagSource:
    """Open a rosbag2 directory (MCAP or SQLite3 storage, ``metadata.yaml`` optional), a bare
    ``.mcap`` or a ``.db3`` file. Raises :class:`BagOpenError` (naming the path) if there is no bag."""
    p = Path(path)
    if not p.exists():
        raise BagOpenError(f"{p}: no such file or directory")
    hints: dict[str, TopicInfo] = {}
    metadata_present = False
    if p.is_dir():
        files: list[Path] = []
        meta_path = p / "metadata.yaml"
        storage = ""
        if meta_path.exists():
            try:
                meta = yaml.load(meta_path.read_text(), Loader=_YAML_LOADER) or {}
                info = meta.get("rosbag2_bagfile_information", {})
                hints = _metadata_hints(meta)
                storage = str(info.get("storage_identifier", ""))
                files = [p / f for f in info.get("relative_file_paths", []) if (p / f).exists()]
                metadata_present = True
            except (yaml.YAMLError, AttributeError, TypeError, ValueError):
                hints, files = {}, []
        if not files:
            files = sorted(p.glob("*.mcap"), key=_split_index) or sorted(p.glob("*.db3"), key=_split_index)
        if not files:
            raise BagOpenError(f"{p}: no .mcap or .db3 storage file in this directory")
        if not storage or storage not in ("mcap", "sqlite3"):
            storage = "sqlite3" if files[0].suffix == ".db3" else "mcap"
        return BagSource(p, files, storage, hints, metadata_present)
    if p.suffix == ".db3":
        return BagSource(p, [p], "sqlite3", {}, False)
    with p.open("rb") as f:
        magic = f.read(8)
    if magic[:6] == b"SQLite":
        return BagSource(p, [p], "sqlite3", {}, False)
    if magic != MCAP_MAGIC:
        raise BagOpenError(f"{p}: neither an MCAP file (bad magic) nor a rosbag2 directory")
    return BagSource(p, [p], "mcap", {}, False)


def find_bags(paths: Iterable[str | os.PathLike[str]]) -> list[Path]:
    """Expand PATHs: a bag directory or file is itself; a folder of bags gives every bag inside."""
    import re

    out: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if not p.is_dir() or (p / "metadata.yaml").exists():
            out.append(p)
            continue
        files = sorted([*p.glob("*.mcap"), *p.glob("*.db3")], key=_split_index)
        split = re.compile(rf"{re.escape(p.name)}_\d+\.(mcap|db3)$")
        if files and all(split.match(f.name) for f in files):
            out.append(p)  # a rosbag2 directory whose metadata.yaml is missing (recorder killed)
        elif files or any(q.is_dir() for q in p.iterdir()):
            # a folder of bags: bare files and bag directories, each its own bag
            out.extend(files)
            out.extend(find_bags(sorted(q for q in p.iterdir() if q.is_dir())))
        else:
            out.append(p)
    return out


__all__ = [
    "BagOpenError",
    "BagSource",
    "ImuBatch",
    "RawMessage",
    "ReadBreak",
    "ReadIssue",
    "TopicInfo",
    "find_bags",
    "open_bag",
]

