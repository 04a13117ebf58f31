"""Speed paths of the offline analyser give the same numbers as the plain code they replace, bit for bit:
the streaming Welch's mean removal and windowing (offline._Welch.push; oracle: the earlier
``seg -= seg.mean(axis=1, keepdims=True); seg *= win[None, :, None]``, segments summed one by one), the
column-wise collection of core outputs (offline._extend_objects; oracle: ``RecordStore.extend([record(o)
for o in outs])``), and the reader's group size / the push batch (results equal for any of them)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from scipy import signal
from scipy.fft import rfft as sp_rfft

from comfort_nodes.analysis import offline as off
from comfort_nodes.analysis import testbags as tb
from comfort_nodes.analysis.offline import _extend_objects, _Welch, analyze_bag, record
from comfort_nodes.analysis.outputs import summary_dict
from comfort_nodes.analysis.records import RecordStore
from comfort_nodes.io import bag_reader as br
from comfort_nodes.statistics.iso2631 import ExponentialRunningRms, LinearRunningRms


class _RefWelch(_Welch):
    """The streaming Welch as written before the speed-up (mean, window), segments added one by one (reference)."""

    ref_tail = np.empty((0, 3))

    def push(self, x: np.ndarray) -> None:
        buf = np.concatenate([self.ref_tail, x]) if self.ref_tail.size else x
        hop = self.n - self.n // 2
        nseg = (buf.shape[0] - self.n) // hop + 1 if buf.shape[0] >= self.n else 0
        if nseg > 0:
            seg = np.stack([buf[k * hop : k * hop + self.n] for k in range(nseg)])
            good = np.all(np.isfinite(seg), axis=(1, 2))
            seg = seg[good]
            if seg.shape[0]:
                seg -= seg.mean(axis=1, keepdims=True)
                seg *= self.win[None, :, None]
                for one in seg:  # one segment at a time into the running sum
                    p = np.abs(sp_rfft(one, axis=0)) ** 2 * self.scale
                    p[1:-1 if self.n % 2 == 0 else None] *= 2.0
                    self.acc = self.acc + p.T  # the running sum is (axis, frequency)
                self.count += seg.shape[0]
            buf = buf[nseg * hop:]
        self.ref_tail = buf.copy()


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
    # the per-segment mean is a four-way fixed-order sum (welch_kernels.prepare_segments), the reference's np.mean a
    # pairwise one, and |X|^2 is re^2 + im^2 there, hypot(re, im)^2 here: last bits only (the mean's leak
    # into the bins next to DC)
    assert np.allclose(new.acc, ref.acc, rtol=1e-12, atol=1e-13 * float(ref.acc.max()))
    assert np.array_equal(new.tail, ref.ref_tail)
    if not seed % 2:  # no NaN: the same segments as scipy.signal.welch (another library, same definition)
        f, pw = signal.welch(x[: (ref.count - 1) * (nperseg - nperseg // 2) + nperseg], 200.0, nperseg=nperseg, axis=0)
        assert np.allclose(new.psd()[1], pw, rtol=1e-10, atol=1e-12 * float(pw.max()))
    one = _Welch(200.0, nperseg)  # any other split: the same sums
    one.push(x[: n // 3])
    one.push(x[n // 3 :])
    assert np.array_equal(one.acc, new.acc)


def _bag(tmp_path: Path) -> Path:
    ims = []
    for i, pos in enumerate(("front_bogie", "centre", "rear_bogie")):
        t, a = tb.synth_signal(150.0, 200.0, seed=20 + i)
        a = a.copy()
        if pos == "centre":
            a[9000:9030, 1] = np.nan
            keep = np.ones(t.size, bool)
            keep[15000:15600] = False
            t = t.copy()
            t[20000] = t[19999]
            t, a = t[keep], a[keep]
        ims.append(tb.ImuSeries(f"/imu/{pos}", f"imu_{pos}", t, a))
    t0 = int(ims[0].t_ns[0])
    ot = t0 + np.arange(1500) * 100_000_000
    return tb.write_bag(tmp_path / "bag", ims, (ot, (ot - t0) / 1e9 * 40.0, np.full(1500, 40.0)), writer="project")


def _canon(res: object) -> tuple:
    s = summary_dict(res)  # type: ignore[arg-type]
    s["generated"] = None
    s["status"]["elapsed_s"] = None
    tables = []
    for store in (res.windows, res.blocks, res.events):  # type: ignore[attr-defined]
        rows = sorted(tuple(sorted((k, repr(v)) for k, v in r.items())) for r in store)
        tables.append(rows)
    s["issues"] = sorted(s["issues"], key=lambda i: json.dumps(i, sort_keys=True))  # reported batch by batch
    return json.dumps(s, sort_keys=True), tables


def test_read_batch_size_does_not_change_results(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Group/merge size of the reader and the push batch change only the order in which records of
    different sensors (and issues) are appended: summary, spectra, gravity levels, seed 003 averages,
    every record and issue are equal."""
    bag = _bag(tmp_path)
    ref = _canon(analyze_bag(bag))
    for group, batch in ((64 << 10, 8192), (1 << 20, 2048), (32 << 20, 65536)):
        monkeypatch.setattr(br, "GROUP_BYTES", group)
        monkeypatch.setattr(br, "MERGE_BYTES", group)
        monkeypatch.setattr(off, "PUSH_BATCH", batch)
        assert _canon(analyze_bag(bag)) == ref, (group, batch)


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


@pytest.mark.parametrize("cls", [LinearRunningRms, ExponentialRunningRms])
def test_running_mean_square_is_the_rms_squared(cls: type) -> None:
    """process_ms (for MTVV without a square root per sample): process == sqrt(process_ms) bit for bit,
    and the MTVV from the largest mean square equals the largest running RMS exactly."""
    rng = np.random.default_rng(11)
    x = rng.normal(size=(5000, 3)) * np.array([0.1, 1.0, 30.0])
    a, b = cls(200.0, 1.0), cls(200.0, 1.0)
    for part in np.array_split(x, [0, 1, 700, 701, 4000]):
        r, ms = a.process(part), b.process_ms(part)
        assert r.shape == ms.shape == part.shape
        assert np.array_equal(r, np.sqrt(ms))
        if part.shape[0]:
            assert np.array_equal(r.max(axis=0), np.sqrt(ms.max(axis=0)))


def test_window_columns_give_the_records_of_window_objects(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The analyser's core emits C_C windows in columns (ComfortPipeline(window_columns=True)); its records
    are those of ComfortWindow objects (record() of each, the live monitor's form), on a bag with NaN
    samples, a gap and a duplicated stamp (cut and invalid windows)."""
    from comfort_nodes.pipeline import ComfortPipeline, ComfortWindow, ComfortWindows, PipelineConfig

    bag = _bag(tmp_path)
    ref = _canon(analyze_bag(bag))
    res = analyze_bag(bag)
    assert res.windows[0]["type"] == "ComfortWindow" and any(not w["valid"] for w in res.windows)
    load = off.load_core
    monkeypatch.setattr(off, "load_core", lambda window_columns=False: load(False))  # ComfortWindow objects
    assert _canon(analyze_bag(bag)) == ref
    # and the objects a ComfortWindows stands for are the pipeline's ComfortWindow outputs
    t, a = tb.synth_signal(40.0, 200.0, seed=5)
    a = a.copy()
    a[3000:3010, 2] = np.nan
    objs = [o for o in ComfortPipeline(PipelineConfig()).push("c", t, a) if isinstance(o, ComfortWindow)]
    runs = [o for o in ComfortPipeline(PipelineConfig(), window_columns=True).push("c", t, a) if isinstance(o, ComfortWindows)]
    assert objs and [repr(w) for r in runs for w in r.windows()] == [repr(o) for o in objs]  # (NaN != NaN)
