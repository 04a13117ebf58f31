"""Speed paths of the offline analyser give the same numbers as the plain code they replace, bit for bit:
the streaming Welch's mean removal and windowing (offline._Welch.push; oracle: the earlier
``seg -= seg.mean(axis=1, keepdims=True); seg *= win[None, :, None]``), and the column-wise collection
of core outputs (offline._extend_objects; oracle: ``RecordStore.extend([record(o) for o in outs])``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from scipy.fft import rfft as sp_rfft

from comfort_nodes.analysis.offline import _extend_objects, _Welch, record
from comfort_nodes.analysis.records import RecordStore


class _RefWelch(_Welch):
    """The streaming Welch as it was written before the speed-up (reference)."""

    def push(self, x: np.ndarray) -> None:
        buf = np.concatenate([self.tail, x]) if self.tail.size else x
        hop = self.n - self.n // 2
        nseg = (buf.shape[0] - self.n) // hop + 1 if buf.shape[0] >= self.n else 0
        if nseg > 0:
            seg = np.stack([buf[k * hop : k * hop + self.n] for k in range(nseg)])
            good = np.all(np.isfinite(seg), axis=(1, 2))
            seg = seg[good]
            if seg.shape[0]:
                seg -= seg.mean(axis=1, keepdims=True)
                seg *= self.win[None, :, None]
                spec = np.abs(sp_rfft(seg, axis=1)) ** 2
                p = spec.sum(axis=0) * self.scale
                p[1:-1 if self.n % 2 == 0 else None] *= 2.0
                self.acc += p
                self.count += seg.shape[0]
            buf = buf[nseg * hop:]
        self.tail = buf.copy()


@pytest.mark.parametrize(("nperseg", "seed"), [(7200, 0), (7200, 1), (1001, 2), (64, 3)])
def test_welch_push_equals_reference(nperseg: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 30 * nperseg
    x = rng.normal(size=(n, 3)) * rng.uniform(0.05, 3.0, 3) + np.array([0.3, -0.1, 9.81])
    if seed % 2:
        x[rng.integers(0, n, 4)] = np.nan  # segments with NaN are skipped
    new, ref = _Welch(200.0, nperseg), _RefWelch(200.0, nperseg)
    pos = 0
    while pos < n:
        step = int(rng.integers(1, 3 * nperseg))
        new.push(x[pos : pos + step])
        ref.push(x[pos : pos + step])
        pos += step
    assert new.count == ref.count > 0
    assert np.array_equal(new.acc, ref.acc)  # bit for bit
    assert np.array_equal(new.tail, ref.tail)


@dataclass(frozen=True)
class _Win:
    position: str
    kind: str
    index: int
    t_end_ns: int
    cc_x: float
    valid: bool
    reasons: tuple[str, ...]
    extra: object = None


@dataclass(frozen=True)
class _Typed:
    type: str
    value: float


def _runs() -> list[list[object]]:
    rng = np.random.default_rng(7)
    wins = [_Win("centre", "P", i, 10**18 + i, float(rng.random()), bool(i % 3), () if i % 4 else ("gap", "nonfinite"))
            for i in range(50)]
    odd = [_Win("front", "P", i, 10**18 + i, np.float64(0.5) if i == 3 else 0.25, True, (), np.int64(i) if i % 2 else None)
           for i in range(10)]  # numpy scalars: record() converts or keeps them
    big = [_Win("rear", "P", 2**63 + i if i == 2 else i, i, 1.0, True, ("x",)) for i in range(5)]
    typed = [_Typed("whatever", float(i)) for i in range(4)]
    return [wins, odd, big, typed, wins[:1], []]


@pytest.mark.parametrize("case", range(6))
def test_extend_objects_equals_records(case: int) -> None:
    runs = _runs()
    objs = runs[case]
    for prefill in (False, True):
        a, b = RecordStore(), RecordStore()
        if prefill and objs:
            first = record(objs[0])
            a.append(first)
            b.append(first)
        assert _extend_objects(a, list(objs))
        b.extend([record(o) for o in objs])
        assert a == b and len(a) == len(b)
        assert list(a) == list(b)  # row dicts: same keys, order, values and value types
        assert [type(v) for r in a for v in r.values()] == [type(v) for r in b for v in r.values()]
        assert {k: getattr(c, "typecode", "obj") for k, c in a._cols.items()} == \
            {k: getattr(c, "typecode", "obj") for k, c in b._cols.items()}  # noqa: SLF001


def test_extend_objects_refuses_mixed_runs() -> None:
    st = RecordStore()
    assert not _extend_objects(st, [_Typed("a", 1.0), _Win("c", "P", 0, 0, 0.0, True, ())])
    assert not _extend_objects(st, [{"a": 1}])
    assert len(st) == 0
