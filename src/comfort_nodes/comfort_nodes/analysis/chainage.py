"""Chainage and speed of window / block records, interpolated as the records arrive.

The analyser used to keep every odometry sample of the bag and, at the end, give each record the
chainage and speed at its ``t_end_ns`` by ``np.interp`` over all odometry (stably sorted by stamp,
NaN outside the odometry's time span). That is ~0.9 MB per hour of log held until the end (and an
odometry-sized transient at the end). :class:`StreamingChainage` gives the same numbers, bit for bit,
keeping only the last ``keep_s`` of odometry:

* while odometry stamps do not decrease, the full record is sorted as received, so a record with
  ``t_end < t_last`` (the newest stamp so far) has its bracket ``j`` (largest ``j`` with
  ``t[j] <= t_end``) and ``j + 1`` already received, and no later sample can change either; ``np.interp``
  over any slice of the record that holds ``j`` and ``j + 1`` computes the same expression (same
  ``j``, same slope ``(c[j+1] - c[j]) / (t[j+1] - t[j])`` on times relative to the first stamp) as over
  the whole record. Records with ``t_end >= t_last`` wait; at the end the kept slice is a suffix of the
  whole record, so they too get what the whole record gives (the right end is the same);
* records before the first stamp get NaN; after the last one NaN (at the end);
* every odometry sample is also appended to an anonymous temporary file (24 bytes a sample, page
  cache rather than the process's memory) for the decimated trace ``BagResult.odom`` (every
  ``N // 5000``-th sample, ``N`` known only at the end) and for the exact old computation, which is
  used whenever the streaming one cannot be exact: odometry stamps that decrease (the old code's
  stable sort reorders them), a record older than the kept slice, a ``t_end_ns`` column that is not
  plain int64.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from typing import IO, Any

import numpy as np
import numpy.typing as npt

from comfort_nodes.io.imu_cdr import OdometryArrays

KEEP_S = 600.0  # odometry kept behind the newest stamp (records are emitted within a block, 300 s, of their end)
TRIM_MIN = 2048  # odometry samples droppable before the kept slice is copied
TRACE_POINTS = 5000  # BagResult.odom: every (N // 5000)-th sample
_REC = np.dtype([("t", "<i8"), ("c", "<f8"), ("v", "<f8")])


@dataclass
class _StoreState:
    seen: int = 0  # rows of the store looked at
    chain: npt.NDArray[np.float64] = field(default_factory=lambda: np.empty(1024))
    speed: npt.NDArray[np.float64] = field(default_factory=lambda: np.empty(1024))
    pend_i: npt.NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))  # rows waiting
    pend_e: npt.NDArray[np.int64] = field(default_factory=lambda: np.empty(0, np.int64))
    exact: bool = True  # False: the old computation at the end


class StreamingChainage:
    """Odometry in (:meth:`push`), record stores updated as rows arrive (:meth:`update`),
    columns ``chainage_m`` / ``speed_mps`` and the decimated trace at the end (:meth:`finish`)."""

    def __init__(self, keep_s: float = KEEP_S) -> None:
        self.keep_ns = int(keep_s * 1e9)
        self.n = 0
        self.sorted = True
        self.t0 = 0
        self.t_last = np.iinfo(np.int64).min
        self._spill: IO[bytes] | None = None
        self.bt = np.empty(0, np.int64)  # kept odometry (a contiguous slice of the whole record)
        self.bc = np.empty(0)
        self.bv = np.empty(0)
        self._st: dict[int, _StoreState] = {}

    # -- odometry ------------------------------------------------------------------------------------
    def push(self, arr: OdometryArrays) -> None:
        t = np.asarray(arr.t_ns, np.int64)
        if not t.size:
            return
        c = np.asarray(arr.chainage_m, np.float64)
        v = np.asarray(arr.speed_mps, np.float64)
        rec = np.empty(t.size, _REC)
        rec["t"], rec["c"], rec["v"] = t, c, v
        if self._spill is None:
            self._spill = tempfile.TemporaryFile(prefix="comfort_odom_")
            self.t0 = int(t[0])
        self._spill.write(rec.tobytes())
        self.n += t.size
        if self.sorted and (int(t[0]) < self.t_last or (t.size > 1 and bool((np.diff(t) < 0).any()))):
            self.sorted = False  # the old stable sort would reorder: exact path at the end
            self.bt, self.bc, self.bv = np.empty(0, np.int64), np.empty(0), np.empty(0)
        self.t_last = max(self.t_last, int(t[-1]))
        if not self.sorted:
            return
        self.bt = np.concatenate([self.bt, t])
        self.bc = np.concatenate([self.bc, c])
        self.bv = np.concatenate([self.bv, v])

    def _trim(self) -> None:
        cut = self.t_last - self.keep_ns
        for s in self._st.values():
            if s.exact and s.pend_e.size:
                cut = min(cut, int(s.pend_e.min()))
        k = int(np.searchsorted(self.bt, cut, side="right")) - 1  # the bracket of cut stays
        if k >= TRIM_MIN:  # copy the slice only now and then (a few kB kept extra)
            self.bt, self.bc, self.bv = self.bt[k:].copy(), self.bc[k:].copy(), self.bv[k:].copy()

    # -- records -------------------------------------------------------------------------------------
    def _interp(self, e: npt.NDArray[np.int64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        orel = (self.bt - self.t0).astype(np.float64)
        rel = (e - self.t0).astype(np.float64)
        return np.interp(rel, orel, self.bc), np.interp(rel, orel, self.bv)

    def update(self, *stores: Any) -> None:
        """Take the rows added to ``stores`` since the last call, resolve those that can be resolved,
        then drop the odometry no pending or future row needs (older than ``keep_s`` behind the newest)."""
        if not self.n:
            return  # rows before the first odometry are taken when it comes (no state for bags without it)
        for store in stores:
            s = self._st.setdefault(id(store), _StoreState())
            n = len(store)
            if n > s.seen:
                if s.exact:
                    e_new = store.int_column_since("t_end_ns", s.seen) if hasattr(store, "int_column_since") else None
                    if e_new is None:
                        self._inexact(s)
                    else:
                        s.pend_i = np.concatenate([s.pend_i, np.arange(s.seen, n, dtype=np.int64)])
                        s.pend_e = np.concatenate([s.pend_e, e_new])
                        if s.chain.size < n:
                            size = max(n, 2 * s.chain.size)
                            s.chain = np.concatenate([s.chain, np.empty(size - s.chain.size)])
                            s.speed = np.concatenate([s.speed, np.empty(size - s.speed.size)])
                s.seen = n
            if s.exact and self.sorted and s.pend_e.size:
                self._resolve(s, final=False)
        if self.sorted:
            self._trim()

    def _resolve(self, s: _StoreState, final: bool) -> None:
        e = s.pend_e
        ready = np.ones(e.size, bool) if final else e < self.t_last
        if not ready.any():
            return
        before = ready & (e < self.t0)
        inside = ready & ~before & (e <= self.t_last)
        after = ready & (e > self.t_last)  # only at the end
        if inside.any():
            if not self.bt.size or int(e[inside].min()) < int(self.bt[0]):
                self._inexact(s)  # a record older than the kept slice
                return
            ch, sp = self._interp(e[inside])
            rows = s.pend_i[inside]
            s.chain[rows], s.speed[rows] = ch, sp
        nan_rows = s.pend_i[before | after]
        s.chain[nan_rows] = np.nan
        s.speed[nan_rows] = np.nan
        keep = ~ready
        s.pend_i, s.pend_e = s.pend_i[keep], s.pend_e[keep]

    @staticmethod
    def _inexact(s: _StoreState) -> None:
        s.exact = False
        s.pend_i, s.pend_e = np.empty(0, np.int64), np.empty(0, np.int64)
        s.chain, s.speed = np.empty(0), np.empty(0)

    # -- end -----------------------------------------------------------------------------------------
    def _read_all(self) -> npt.NDArray[Any]:
        assert self._spill is not None
        self._spill.seek(0)
        return np.fromfile(self._spill, dtype=_REC, count=self.n)

    def trace(self) -> dict[str, list[float]]:
        """``BagResult.odom``: every ``max(1, N // 5000)``-th sample of the stably sorted odometry."""
        if not self.n:
            return {}
        step = max(1, self.n // TRACE_POINTS)
        if not self.sorted:
            rec = self._read_all()
            rec = rec[np.argsort(rec["t"], kind="stable")][::step]
        else:
            assert self._spill is not None
            self._spill.seek(0)
            parts = []
            block = (1 << 20) // step * step or step  # whole multiples of step per read
            for start in range(0, self.n, block):
                chunk = np.fromfile(self._spill, dtype=_REC, count=min(block, self.n - start))
                parts.append(chunk[::step].copy())
            rec = np.concatenate(parts)
        return {"t_s": (rec["t"] / 1e9).tolist(), "chainage_m": rec["c"].tolist(), "speed_mps": rec["v"].tolist()}

    def finish(self, stores: list[Any]) -> None:
        """Set ``chainage_m`` and ``speed_mps`` on each store (as the old end-of-bag interpolation did:
        stores that are empty, have no ``t_end_ns`` or already carry ``chainage_m`` are left alone)."""
        if not self.n:
            return
        full: tuple[npt.NDArray[Any], ...] | None = None
        todo = [st for st in stores if len(st) and "t_end_ns" in st.keys() and "chainage_m" not in st.keys()]
        self.update(*todo)  # all stores' last rows first: the trim keeps what any of them needs
        for store in todo:
            s = self._st[id(store)]
            if s.exact and self.sorted:
                self._resolve(s, final=True)
            if s.exact and self.sorted and not s.pend_e.size:
                store.set_column("chainage_m", s.chain[: len(store)].copy())
                store.set_column("speed_mps", s.speed[: len(store)].copy())
                continue
            if full is None:  # the old computation, on the whole record
                rec = self._read_all()
                ot, oc, ov = rec["t"].copy(), rec["c"].copy(), rec["v"].copy()
                del rec
                if ot.size > 1 and bool((np.diff(ot) < 0).any()):
                    order = np.argsort(ot, kind="stable")
                    ot, oc, ov = ot[order], oc[order], ov[order]
                full = (ot, oc, ov, (ot - ot[0]).astype(np.float64))
            ot, oc, ov, orel = full
            e = store.column("t_end_ns")
            inside = (e >= ot[0]) & (e <= ot[-1])
            rel = (e - ot[0]).astype(np.float64)
            store.set_column("chainage_m", np.where(inside, np.interp(rel, orel, oc), np.nan))
            store.set_column("speed_mps", np.where(inside, np.interp(rel, orel, ov), np.nan))

    def close(self) -> None:
        if self._spill is not None:
            self._spill.close()
            self._spill = None
        self._st = {}
