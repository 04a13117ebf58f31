"""ctypes bindings of the compiled kernels in ``_native.c`` (built with the package, see setup.py).

Each wrapper checks dtypes, contiguity and sizes before handing raw pointers to C, so a wrong call
raises ``ValueError`` instead of touching memory it should not. What each kernel implements is in
``_native.c`` and in the docstrings of the modules that use them (io.record_kernels,
statistics.welch_kernels, statistics.iso2631.running_ms_max).
"""

from __future__ import annotations

import ctypes
import importlib
import sys
from ctypes import c_double, c_int64, c_void_p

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
    ("ck_group_by_channel", [_P, _I, _P, _I, _P, _P, _P, _I], c_int64),
    ("ck_running_ms_max", [_P, _I, _I, _P, _P, _I, _P, _P, _D, _D, _P, _P], c_int64),
    ("ck_prepare_segments", [_P, _I, _I, _P, _I, _I, _P, _P, _P], None),
    ("ck_add_periodograms", [_P, _I, _I, _P, _I, _P, _D, _I], c_int64),
):
    _fn = getattr(_lib, _name)
    _fn.argtypes, _fn.restype = _args, _ret


def _need(a: np.ndarray, dtype: type, ndim: int, what: str) -> None:
    if a.dtype != dtype or a.ndim != ndim or not a.flags.c_contiguous:
        raise ValueError(f"{what}: expected a C-contiguous {ndim}-D {np.dtype(dtype).name} array, "
                         f"got {a.dtype} shape {a.shape} (contiguous: {a.flags.c_contiguous})")


def scan_records(buf: npt.NDArray[np.uint8], lo: int, hi: int, decode: npt.NDArray[np.uint8],
                 rows: npt.NDArray[np.int64], acc: npt.NDArray[np.float64], n: int,
                 others: npt.NDArray[np.int64]) -> tuple[int, int, int, int]:
    """io.record_kernels.scan_records on ``buf[lo:hi]``; returns (n, k, status, stop)."""
    _need(buf, np.uint8, 1, "scan_records buf")
    _need(decode, np.uint8, 1, "scan_records decode")
    _need(rows, np.int64, 2, "scan_records rows")
    _need(acc, np.float64, 2, "scan_records acc")
    _need(others, np.int64, 2, "scan_records others")
    cap = rows.shape[1]
    if not (0 <= lo <= hi <= buf.shape[0]) or decode.shape[0] < 65536 or rows.shape[0] != 8 \
            or acc.shape != (cap, 3) or n + (hi - lo) // 31 + 1 > cap or (hi - lo) // 9 + 1 > others.shape[0] \
            or others.shape[1] != 3:
        raise ValueError(f"scan_records: no room or bad bounds (lo {lo}, hi {hi}, size {buf.shape[0]}, n {n}, cap {cap})")
    res = np.zeros(4, np.int64)
    _lib.ck_scan_records(buf.ctypes.data, buf.shape[0], lo, hi, decode.ctypes.data, rows.ctypes.data, cap,
                         acc.ctypes.data, n, others.ctypes.data, 0, res.ctypes.data)
    return int(res[0]), int(res[1]), int(res[2]), int(res[3])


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
