"""Streaming window chainage (analysis/chainage.py) equals the old end-of-bag np.interp over all
odometry, bit for bit, and keeps only a bounded slice of odometry in memory."""

from __future__ import annotations

import numpy as np
import pytest

from comfort_nodes.analysis.chainage import StreamingChainage
from comfort_nodes.analysis.records import RecordStore
from comfort_nodes.io.imu_cdr import OdometryArrays

T0 = 1_700_000_000_000_000_000


def _old(ot: np.ndarray, oc: np.ndarray, ov: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The analyser's computation before the streaming one (offline.py _finish, be6b3b0)."""
    if ot.size > 1 and bool((np.diff(ot) < 0).any()):
        order = np.argsort(ot, kind="stable")
        ot, oc, ov = ot[order], oc[order], ov[order]
    orel = (ot - ot[0]).astype(np.float64)
    inside = (e >= ot[0]) & (e <= ot[-1])
    rel = (e - ot[0]).astype(np.float64)
    return (np.where(inside, np.interp(rel, orel, oc), np.nan), np.where(inside, np.interp(rel, orel, ov), np.nan))


def _trace_old(ot: np.ndarray, oc: np.ndarray, ov: np.ndarray) -> dict[str, list[float]]:
    if ot.size > 1 and bool((np.diff(ot) < 0).any()):
        order = np.argsort(ot, kind="stable")
        ot, oc, ov = ot[order], oc[order], ov[order]
    step = max(1, ot.size // 5000)
    return {"t_s": (ot[::step] / 1e9).tolist(), "chainage_m": oc[::step].tolist(), "speed_mps": ov[::step].tolist()}


def _case(rng: np.random.Generator, kind: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = int(rng.integers(20, 30000))
    hz = float(rng.choice([1.0, 10.0, 50.0]))
    dt = np.full(n, 1e9 / hz)
    if kind in ("jitter", "dup", "back", "nan"):
        dt = dt * rng.uniform(0.5, 1.5, n)
    t = T0 + int(rng.integers(-5, 5) * 1e9) + np.cumsum(dt).round().astype(np.int64)
    if kind == "dup":
        k = rng.integers(0, n, 20)
        t[k] = t[np.maximum(k - 1, 0)]
        t = np.maximum.accumulate(t)
    if kind == "back":
        k = int(rng.integers(1, n))
        t[k] = t[k - 1] - 1000
    c = np.cumsum(rng.uniform(0, 40, n) / hz) + rng.uniform(-100, 100)
    v = rng.uniform(0, 40, n)
    if kind == "nan":
        c[rng.integers(0, n, 5)] = np.nan
    return t, c, v


@pytest.mark.parametrize("kind", ["plain", "jitter", "dup", "back", "nan"])
def test_streaming_equals_end_of_bag_interp(kind: str) -> None:
    rng = np.random.default_rng(sum(map(ord, kind)))
    for _case_i in range(12):
        ot, oc, ov = _case(rng, kind)
        span = int(ot[-1] - ot[0])
        # records: 3 positions, ends spread over the odometry span and beyond, emitted near "now"
        # (up to a block late), some exactly on odometry stamps
        m = int(rng.integers(50, 3000))
        e = np.sort(ot[0] - span // 10 + rng.integers(0, span + span // 5, m)).astype(np.int64)
        on = rng.integers(0, m, m // 10)
        e[on] = ot[rng.integers(0, ot.size, on.size)]
        e = np.sort(e)
        e_rows = e + 0  # row order: slightly shuffled (positions interleave)
        sw = rng.integers(0, m - 1, m // 5)
        e_rows[sw], e_rows[sw + 1] = e[sw + 1], e[sw]
        # release: each row up to a 5-min block after its end (rows in release order, as the core emits them)
        rel_t = e_rows + rng.integers(0, int(300e9), m)
        order = np.argsort(rel_t, kind="stable")
        e_rows, rel_t = e_rows[order], rel_t[order]
        windows, blocks = RecordStore(), RecordStore()
        sc = StreamingChainage()
        one_push = kind == "plain" and _case_i == 0  # the whole odometry in one push (SQLite-like): still exact
        step_ns = int(rng.integers(1, 60) * 1e9)  # a chunk group holds up to a minute of odometry
        edges = [0] if one_push else np.searchsorted(ot, np.arange(ot[0], ot.max(), step_ns)).tolist()
        pieces = np.split(np.arange(ot.size), sorted(set(edges) - {0}))
        j = 0
        for idx in pieces:
            if idx.size:
                sc.push(OdometryArrays(ot[idx], oc[idx], ov[idx]))
                now = int(ot[idx].max())
                while j < m and rel_t[j] <= now:
                    store = windows if j % 7 else blocks
                    store.extend([{"t_start_ns": int(e_rows[j]) - 1, "t_end_ns": int(e_rows[j]), "x": 1.0}])
                    j += 1
                sc.update(windows, blocks)
        for jj in range(j, m):
            (windows if jj % 7 else blocks).append({"t_start_ns": int(e_rows[jj]) - 1, "t_end_ns": int(e_rows[jj]), "x": 1.0})
        # the streaming path was taken (no fallback) unless the stamps go backwards
        assert sc.sorted == (kind != "back")
        assert all(st.exact for st in sc._st.values()) or kind == "back"  # noqa: SLF001
        got, want = sc.trace(), _trace_old(ot, oc, ov)
        assert got.keys() == want.keys()
        for k in want:
            assert np.array_equal(np.array(got[k]), np.array(want[k]), equal_nan=True)
        sc.finish([windows, blocks])
        for store in (windows, blocks):
            if not len(store):
                continue
            ch, sp = _old(ot, oc, ov, store.column("t_end_ns"))
            assert np.array_equal(store.column("chainage_m"), ch, equal_nan=True)
            assert np.array_equal(store.column("speed_mps"), sp, equal_nan=True)
        sc.close()


def test_streaming_keeps_a_bounded_slice_and_no_fallback() -> None:
    """10 h of 10 Hz odometry with windows every second: the kept slice stays ~keep_s, every store exact."""
    sc = StreamingChainage(keep_s=600.0)
    windows = RecordStore()
    n_h = 10 * 3600
    biggest = 0
    for blk in range(0, n_h, 20):  # 20 s per push, as a chunk group
        t = T0 + (np.arange(blk * 10, (blk + 20) * 10) * 100_000_000).astype(np.int64)
        sc.push(OdometryArrays(t, 40.0 * (t - T0) / 1e9, np.full(t.size, 40.0)))
        windows.extend([{"t_end_ns": T0 + int(s * 1e9), "valid": True} for s in range(max(0, blk - 20), blk)])
        sc.update(windows)
        biggest = max(biggest, sc.bt.size)
        assert sc._st[id(windows)].exact  # noqa: SLF001
    assert biggest <= 600 * 10 + 2048 + 2 * 200
    sc.finish([windows])
    e = windows.column("t_end_ns")
    assert np.allclose(windows.column("chainage_m"), 40.0 * (e - T0) / 1e9, rtol=0, atol=1e-9)
    sc.close()


def test_no_odometry_leaves_stores_alone() -> None:
    sc = StreamingChainage()
    w = RecordStore([{"t_end_ns": T0, "valid": True}])
    sc.update(w)
    assert sc.trace() == {}
    sc.finish([w])
    assert "chainage_m" not in w.keys()
    sc.close()
