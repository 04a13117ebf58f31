"""ctypes bindings of the compiled kernels in ``_native.c`` (built with the package, see setup.py).

Each wrapper checks dtypes, contiguity and sizes before handing raw pointers to C, so a wrong call
raises ``ValueError`` instead of touching memory it should not. What each kernel implements is in
``_native.c`` and in the docstrings of the modules that use them (io.record_kernels,
statistics.welch_kernels, statistics.iso2631.running_ms_max).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import importlib
import sys
from ctypes import c_double, c_int64, c_void_p
from typing import Any, BinaryIO

import numpy as np
import numpy.typing as npt

if sys.byteorder != "little":  # pragma: no cover - the kernels read little-endian fields natively
    raise ImportError("comfort_nodes.native: little-endian host required")

try:
    _native = importlib.import_module("comfort_nodes._native")
except ImportError as exc:  # pragma: no cover - a source tree whose extension was not built
    raise ImportError("comfort_nodes._native is not built: run `bash scripts/setup.sh` "
                      "(or `pip install -e src/comfort_nodes`), which compiles comfort_nodes/_native.c") from exc

_lib = ctypes.CDLL(_native.__file__)
_P, _I, _D = c_void_p, c_int64, c_double
for _name, _args, _ret in (
    ("ck_scan_records", [_P, _I, _I, _I, _P, _P, _I, _P, _I, _P, _I, _P], None),
    ("ck_read_chunks", [_P, _I, _I, _I, _P, _P, _P, _P, _P, _P, _I, _I, _I, _P, _P, _I, _P, _I, _P, _I, _P, _I, _P], None),
    ("ck_group_by_channel", [_P, _I, _P, _I, _P, _P, _P, _I], c_int64),
    ("ck_running_ms_max", [_P, _I, _I, _P, _P, _I, _P, _P, _D, _D, _P, _P], c_int64),
    ("ck_prepare_segments", [_P, _I, _I, _P, _I, _I, _P, _P, _P], None),
    ("ck_add_periodograms", [_P, _I, _I, _P, _I, _P, _D, _I], c_int64),
    ("ck_sosfilt_channels", [_P, _I, _I, _P, _P, _P], None),
):
    try:
        _fn = getattr(_lib, _name)
    except AttributeError as exc:  # pragma: no cover - an extension built from an older _native.c
        raise ImportError(f"comfort_nodes._native has no {_name}: it was built from an older _native.c; "
                          "run `bash scripts/setup.sh` (or `pip install -e src/comfort_nodes`) to rebuild it") from exc
    _fn.argtypes, _fn.restype = _args, _ret


def _need(a: np.ndarray, dtype: type, ndim: int, what: str) -> None:
    if a.dtype != dtype or a.ndim != ndim or not a.flags.c_contiguous:
        raise ValueError(f"{what}: expected a C-contiguous {ndim}-D {np.dtype(dtype).name} array, "
                         f"got {a.dtype} shape {a.shape} (contiguous: {a.flags.c_contiguous})")


def _addr(a: np.ndarray) -> int:
    return int(a.ctypes.data)


class ScanRows:
    """The row table the record scan fills (``_native.c: ck_scan_records`` layout: an (8, cap) int64 table
    of columns offset, length, channel id, log_time, publish_time, stamp_ns, frame_id length, decoded;
    (cap, 3) float64 values; an (ocap, 3) table of the other records), with the addresses of its arrays
    looked up once: numpy's ``.ctypes.data`` costs ~3 us per array, ~20 us per call of a scan that runs
    once per (0.5 s) chunk and takes ~10 us itself."""

    def __init__(self, nbytes: int) -> None:
        self.n = 0
        self._buf: np.ndarray | None = None
        self._buf_addr = 0
        self._decode: np.ndarray | None = None
        self._decode_addr = 0
        self._res = np.zeros(4, np.int64)
        self._res_addr = _addr(self._res)
        self.others = np.empty((0, 3), np.int64)
        self._others_addr = _addr(self.others)
        self._set(np.empty((8, nbytes // 31 + 1), np.int64), np.empty((nbytes // 31 + 1, 3)))

    def _set(self, rows: npt.NDArray[np.int64], acc: npt.NDArray[np.float64]) -> None:
        self.rows, self.acc = rows, acc
        self._rows_addr, self._acc_addr = _addr(rows), _addr(acc)

    def clear(self) -> None:
        """Empty, for the next group (the arrays are kept; the last buffer is let go)."""
        self.n = 0
        self._buf, self._buf_addr = None, 0

    @property
    def cap(self) -> int:
        return int(self.rows.shape[1])

    def reserve(self, nbytes: int) -> None:
        """Room for the records of ``nbytes`` more bytes (a record is at least 31 bytes, any record 9)."""
        need = self.n + nbytes // 31 + 1
        if need > self.cap:
            cap = max(need, 2 * self.cap)
            rows, acc = np.empty((8, cap), np.int64), np.empty((cap, 3))
            rows[:, : self.n], acc[: self.n] = self.rows[:, : self.n], self.acc[: self.n]
            self._set(rows, acc)
        if nbytes // 9 + 1 > self.others.shape[0]:
            self.others = np.empty((nbytes // 9 + 1, 3), np.int64)
            self._others_addr = _addr(self.others)

    def bind(self, buf: npt.NDArray[np.uint8], decode: npt.NDArray[np.uint8]) -> None:
        """The buffer the rows' offsets point into and the channel table, each checked and its address
        looked up once while it stays the same (the rows keep the buffer alive)."""
        if buf is not self._buf:
            _need(buf, np.uint8, 1, "scan_records buf")
            self._buf, self._buf_addr = buf, _addr(buf)
        if decode is not self._decode:
            _need(decode, np.uint8, 1, "scan_records decode")
            if decode.shape[0] < 65536:
                raise ValueError(f"scan_records: decode table of {decode.shape[0]} channel ids (65536 needed)")
            self._decode, self._decode_addr = decode, _addr(decode)

    def scan(self, buf: npt.NDArray[np.uint8], lo: int, hi: int, decode: npt.NDArray[np.uint8]) -> tuple[int, int, int]:
        """io.record_kernels.scan_records on ``buf[lo:hi]`` with the channel table ``decode``, appending
        to the rows (room made first). Returns (k other records, status, stop)."""
        self.reserve(hi - lo)
        self.bind(buf, decode)
        if not 0 <= lo <= hi <= buf.shape[0]:
            raise ValueError(f"scan_records: bad bounds (lo {lo}, hi {hi}, size {buf.shape[0]})")
        _lib.ck_scan_records(self._buf_addr, buf.shape[0], lo, hi, self._decode_addr, self._rows_addr, self.cap,
                             self._acc_addr, self.n, self._others_addr, 0, self._res_addr)
        res = self._res.tolist()
        self.n = res[0]
        return res[1], res[2], res[3]


STOP_BLOCK_END, STOP_RECORD, STOP_CHUNK, STOP_GROUP_FULL, STOP_AFTER_CHUNK, STOP_TABLE_FULL, STOP_ROOM = range(7)


def _chunk_codecs() -> tuple[Any, int, int, int, int] | None:
    """(libzstd, ZSTD_decompressDCtx, ZSTD_getFrameContentSize, ZSTD_isError, crc32_gzip_refl) addresses
    for ck_read_chunks, or None when either library is not there (the reader then takes its
    per-chunk path: python-zstandard and isal from Python, same results).

    libzstd.so.1 is the system zstd (Debian's dpkg depends on it); crc32_gzip_refl is ISA-L's CRC-32
    exported by python-isal's extension (the same function ``isal_zlib.crc32`` calls)."""
    try:
        import isal.isal_zlib as isal_zlib

        zstd = ctypes.CDLL(ctypes.util.find_library("zstd") or "libzstd.so.1")
        isal = ctypes.CDLL(isal_zlib.__file__)
        zstd.ZSTD_createDCtx.restype = c_void_p
        zstd.ZSTD_freeDCtx.argtypes = [c_void_p]
        crc = isal.crc32_gzip_refl
        crc.restype, crc.argtypes = ctypes.c_uint32, [ctypes.c_uint32, c_void_p, ctypes.c_uint64]
        probe = np.frombuffer(b"123456789", np.uint8)
        if crc(0, probe.ctypes.data, 9) != 0xCBF43926:  # the CRC-32 check value (zlib.crc32(b"123456789"))
            return None
        addr = [ctypes.cast(f, c_void_p).value for f in
                (zstd.ZSTD_decompressDCtx, zstd.ZSTD_getFrameContentSize, zstd.ZSTD_isError, crc)]
    except (ImportError, OSError, AttributeError):
        return None
    return (zstd, *addr)  # type: ignore[return-value]


_CODECS = _chunk_codecs()


class ChunkReader:
    """ck_read_chunks for one file (its own zstd decompression context: one per reader, never shared
    between threads). ``available`` is False when libzstd or ISA-L's CRC cannot be loaded."""

    available = _CODECS is not None

    def __init__(self, file_size: int, block_bytes: int = 4 << 20, max_chunks: int = 4096) -> None:
        if _CODECS is None:
            raise RuntimeError("ChunkReader: libzstd or ISA-L's crc32 not available")
        self._zstd = _CODECS[0]
        self._fns = _CODECS[1:]
        self._dctx = self._zstd.ZSTD_createDCtx()
        if not self._dctx:
            raise MemoryError("ZSTD_createDCtx failed")
        self.file_size = file_size
        self.block = np.empty(block_bytes, np.uint8)
        self._block_addr = _addr(self.block)
        self.chunks = np.empty((max_chunks, 5), np.int64)
        self._chunks_addr = _addr(self.chunks)
        self._res = np.zeros(9, np.int64)
        self._res_addr = _addr(self._res)
        self._blk_pos, self._blen = -1, 0
        self.need = 0
        """After a STOP_ROOM: the uncompressed size of the chunk that did not fit the group buffer."""

    def __del__(self) -> None:
        if getattr(self, "_dctx", None):
            self._zstd.ZSTD_freeDCtx(self._dctx)
            self._dctx = None

    def read(self, f: BinaryIO, pos: int, gbuf: npt.NDArray[np.uint8], gused: int, gstop: int,
             decode: npt.NDArray[np.uint8], rows: ScanRows) -> tuple[int, int, int, int, int, int, int]:
        """Walk the file ``f`` from byte ``pos`` (a record header) through its block buffer: chunks into
        ``gbuf[gused:]`` and ``rows``, their table in ``self.chunks``. Returns (consumed bytes, new gused,
        chunks, k other records of the last chunk, its walk status, its walk stop, reason). The file
        position of ``f`` is left anywhere: seek before reading it."""
        rows.bind(gbuf, decode)  # the group buffer the chunks go into
        if not 0 <= gused <= gbuf.shape[0] or not 0 <= pos <= self.file_size:
            raise ValueError(f"read_chunks: bad bounds (pos {pos}, gused {gused}, gbuf {gbuf.shape[0]})")
        rows.reserve(1 << 20)  # room for the records of a chunk of 1 MiB (more on demand: STOP_ROOM below)
        refill = False
        for _attempt in range(3):
            off = pos - self._blk_pos
            if refill or not 0 <= off < self._blen:  # (re)fill the block from pos
                f.seek(pos)
                self._blen = f.readinto(self.block) or 0  # type: ignore[attr-defined]
                self._blk_pos, off, refill = pos, 0, False
            _lib.ck_read_chunks(self._block_addr + off, self._blen - off, pos, self.file_size, self._dctx, *self._fns,
                                rows._buf_addr, gbuf.shape[0], gused, gstop, rows._decode_addr, rows._rows_addr, rows.cap,
                                rows._acc_addr, rows.n, rows._others_addr, rows.others.shape[0], self._chunks_addr,
                                self.chunks.shape[0], self._res_addr)
            consumed, gused_new, n, nc, k, status, stop, reason, self.need = self._res.tolist()
            rows.n = n
            if not consumed and reason == STOP_ROOM and self.need <= gbuf.shape[0] - gused \
                    and (rows.cap < rows.n + self.need // 31 + 1 or rows.others.shape[0] < self.need // 9 + 1):
                rows.reserve(self.need)  # a larger chunk than the row table had room for: once more
                continue
            if not consumed and reason == STOP_BLOCK_END and off:
                refill = True  # the record crosses the block's end: read the block from it
                continue
            return consumed, gused_new, nc, k, status, stop, reason
        return 0, gused, 0, 0, 0, 0, STOP_BLOCK_END  # pragma: no cover - each retry removes its cause


def group_by_channel(rows: npt.NDArray[np.int64], acc: npt.NDArray[np.float64], n: int
                     ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """The first ``n`` scanned rows reordered by channel id (stable), and the groups (channel, start, end)."""
    _need(rows, np.int64, 2, "group_by_channel rows")
    _need(acc, np.float64, 2, "group_by_channel acc")
    cap = rows.shape[1]
    if rows.shape[0] != 8 or acc.shape != (cap, 3) or not 0 <= n <= cap:
        raise ValueError(f"group_by_channel: rows {rows.shape}, acc {acc.shape}, n {n}")
    if n and int(rows[2, :n].min()) < 0:
        raise ValueError("group_by_channel: negative channel id")
    out = np.empty((8, n), np.int64)
    out_acc = np.empty((n, 3))
    gcap = 16
    while True:
        groups = np.empty((gcap, 3), np.int64)
        ng = _lib.ck_group_by_channel(rows.ctypes.data, cap, acc.ctypes.data, n, out.ctypes.data, out_acc.ctypes.data,
                                      groups.ctypes.data, gcap)
        if ng >= 0:
            return out, out_acc, groups[:ng]
        if ng == -1 - (2**31 - 1):
            raise MemoryError("group_by_channel: no memory for the channel counts")
        gcap = -ng


def running_ms_max(x: npt.NDArray[np.float64], ok: npt.NDArray[np.bool_] | None, tail: npt.NDArray[np.float64],
                   s: npt.NDArray[np.float64], zi: npt.NDArray[np.float64], b0: float, a1: float
                   ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], int]:
    """statistics.iso2631's one-pass running mean squares of a (ch, n) block: (lin max, exp max, n_ok);
    ``tail`` (ch, nw), ``s`` (ch,), ``zi`` (ch, 1) updated in place."""
    _need(x, np.float64, 2, "running_ms_max x")
    _need(tail, np.float64, 2, "running_ms_max tail")
    _need(s, np.float64, 1, "running_ms_max s")
    _need(zi, np.float64, 2, "running_ms_max zi")
    ch, n = x.shape
    if tail.shape[0] != ch or s.shape != (ch,) or zi.shape != (ch, 1) or tail.shape[1] < 1:
        raise ValueError(f"running_ms_max: x {x.shape}, tail {tail.shape}, s {s.shape}, zi {zi.shape}")
    okp = None
    if ok is not None:
        okv = np.ascontiguousarray(ok, dtype=np.uint8)
        if okv.shape != (n,):
            raise ValueError(f"running_ms_max: ok {okv.shape} for {n} samples")
        okp = okv.ctypes.data
    lin, ex = np.empty(ch), np.empty(ch)
    n_ok = _lib.ck_running_ms_max(x.ctypes.data, ch, n, okp, tail.ctypes.data, tail.shape[1], s.ctypes.data,
                                  zi.ctypes.data, float(b0), float(a1), lin.ctypes.data, ex.ctypes.data)
    return lin, ex, int(n_ok)


SOS_MAX_CHANNELS = 8
SOS_MAX_SECTIONS = 8


class SosChannels:
    """Several channels, each through its own second-order sections (``sos[c]`` (nsec_c, 6), a0 == 1),
    filtered in place in one call (``_native.c: ck_sosfilt_channels``: scipy.signal.sosfilt's arithmetic
    per channel, bit-identical; the channels advanced together). Coefficients are checked and their
    addresses taken once; the states' addresses are looked up again only when a state array is replaced
    (a live push of one segment costs a few us, not the ~60 us of per-call checks and lookups)."""

    def __init__(self, sos: list[npt.NDArray[np.float64]]) -> None:
        ch = len(sos)
        if not 1 <= ch <= SOS_MAX_CHANNELS:
            raise ValueError(f"SosChannels: {ch} channels (1..{SOS_MAX_CHANNELS})")
        self._sos = [np.array(s, dtype=np.float64, order="C") for s in sos]  # own copies: addresses stay valid
        for s in self._sos:
            if s.ndim != 2 or s.shape[1] != 6 or not 1 <= s.shape[0] <= SOS_MAX_SECTIONS or np.any(s[:, 3] != 1.0):
                raise ValueError(f"SosChannels: sos {s.shape} (1..{SOS_MAX_SECTIONS} sections of 6, a0 == 1)")
        self.channels = ch
        self.sections = tuple(int(s.shape[0]) for s in self._sos)
        self._nsec = np.array(self.sections, np.int64)
        self._ps = np.array([_addr(s) for s in self._sos], np.int64)
        self._pz = np.zeros(ch, np.int64)
        self._zi: list[Any] = [None] * ch
        self._args = (_addr(self._ps), _addr(self._nsec), _addr(self._pz))

    def run(self, x: npt.NDArray[np.float64], zi: list[npt.NDArray[np.float64]]) -> None:
        """Filter the rows of ``x`` (channels, n; C-contiguous float64, modified) from the states ``zi[c]``
        (nsec_c x 2 float64, C-contiguous, updated in place)."""
        if type(x) is not np.ndarray or x.dtype != np.float64 or x.ndim != 2 or x.shape[0] != self.channels \
                or not x.flags.c_contiguous or not x.flags.writeable:
            raise ValueError(f"SosChannels.run: x must be a writable C-contiguous float64 ({self.channels}, n) "
                             f"array, got {getattr(x, 'dtype', type(x))} shape {getattr(x, 'shape', None)}")
        cached = self._zi
        for c in range(self.channels):
            z = zi[c]
            if z is not cached[c]:
                if type(z) is not np.ndarray or z.dtype != np.float64 or z.size != 2 * self.sections[c] \
                        or not z.flags.c_contiguous or not z.flags.writeable:
                    raise ValueError(f"SosChannels.run: state {c} must be a writable C-contiguous float64 array "
                                     f"of {2 * self.sections[c]} values")
                self._pz[c] = _addr(z)
                cached[c] = z
        if x.shape[1]:
            ps, ns, pz = self._args
            _lib.ck_sosfilt_channels(x.ctypes.data, self.channels, x.shape[1], ps, ns, pz)


def prepare_segments(x: npt.NDArray[np.float64], starts: npt.NDArray[np.int64], n: int, win: npt.NDArray[np.float64]
                     ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """statistics.welch_kernels.prepare_segments (see there)."""
    _need(x, np.float64, 2, "prepare_segments x")
    _need(starts, np.int64, 1, "prepare_segments starts")
    _need(win, np.float64, 1, "prepare_segments win")
    ch, m = x.shape
    k = starts.shape[0]
    if win.shape[0] != n or (k and (int(starts.min()) < 0 or int(starts.max()) + n > m)):
        raise ValueError(f"prepare_segments: {k} segments of {n} in {m} samples, window {win.shape[0]}")
    out = np.empty((k, ch, n))
    good = np.empty(k, np.uint8)
    _lib.ck_prepare_segments(x.ctypes.data, ch, m, starts.ctypes.data, k, n, win.ctypes.data, out.ctypes.data,
                             good.ctypes.data)
    return out, good.view(np.bool_)


def add_periodograms(acc: npt.NDArray[np.float64], spec: npt.NDArray[np.complex128], good: npt.NDArray[np.bool_],
                     scale: float, n: int) -> int:
    """statistics.welch_kernels.add_periodograms (see there)."""
    _need(acc, np.float64, 2, "add_periodograms acc")
    _need(spec, np.complex128, 3, "add_periodograms spec")
    k, ch, nf = spec.shape
    g = np.ascontiguousarray(good, dtype=np.uint8)
    if acc.shape != (ch, nf) or g.shape != (k,):
        raise ValueError(f"add_periodograms: acc {acc.shape}, spec {spec.shape}, good {g.shape}")
    return int(_lib.ck_add_periodograms(acc.ctypes.data, ch, nf, spec.ctypes.data, k, g.ctypes.data, float(scale), n))
