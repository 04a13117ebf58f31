"""Offline analysis of recorded bags with the live monitor's core (``ComfortPipeline``).

One pass over each bag, chunk by chunk (bounded memory):

1. every ``sensor_msgs/msg/Imu`` topic is decoded with the numpy CDR path
   (:mod:`comfort_nodes.io.imu_cdr`), mapped to a position / kind / mounting rotation
   (:mod:`comfort_nodes.analysis.mapping`) and pushed, batch after batch and in header-stamp
   order, into one :class:`comfort_nodes.pipeline.ComfortPipeline` -- the same object with the same
   calls the live monitor makes, so the windows and values are the monitor's bit for bit;
2. ``nav_msgs/msg/Odometry`` on the odometry topic gives speed and chainage (interpolated at each
   window end);
3. unrelated topics are ignored;
4. one-third-octave spectra come from a streaming Welch PSD (Hann, 50 % overlap, mean removed per
   segment, seed 001 eq. 1-3) integrated over the bands of :mod:`comfort_nodes.statistics.octave`.

Data quality: read damage (truncation, CRC mismatch, corrupt records, unknown schema), NaN/Inf,
backwards or duplicated stamps and wrong units (gravity level ~1 instead of ~9.81: the data are
in g) become :class:`Issue` records naming file, topic and time. Windows whose span meets an issue
interval are marked invalid (``valid = False`` with the reason) in every output; nothing is
silently dropped or averaged.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy.fft import next_fast_len
from scipy.fft import rfft as sp_rfft

from comfort_nodes.analysis.chainage import StreamingChainage
from comfort_nodes.analysis.mapping import STANDARD_GRAVITY, Mapping, SensorMap, load_mapping
from comfort_nodes.analysis.records import RecordStore
from comfort_nodes.io.bag_reader import BagOpenError, BagSource, ImuBatch, ReadBreak, find_bags, open_bag
from comfort_nodes.io.imu_cdr import IMU_MSGTYPE, OdometryArrays
from comfort_nodes.statistics.welch_kernels import add_periodograms, prepare_segments

try:
    from comfort_nodes.pipeline import ComfortWindows
except ImportError:  # pragma: no cover - the stand-in core (load_core) gives no ComfortWindows
    ComfortWindows = None  # type: ignore[assignment,misc]

SCHEMA_VERSION = "1.0"
SCHEMA_ID = "comfort-analyze/summary"
GRAVITY_CHECK_S = 10.0  # seconds of data used to judge the gravity level (units check)
PUSH_BATCH = 65536  # samples per ComfortPipeline.push call (results do not depend on it): ~5.5 min at 200 Hz;
# 8192 -> 65536 cut the 1 h analysis by ~25 % (the core's per-push cost; 262144 is slower again: cache)
EVENT_AVERAGE_HALF_WIDTH_S = 2.0  # seed 003 averaging window around each event peak: +-2 s
EVENT_BUFFER_S = PUSH_BATCH / 100.0 + 2 * EVENT_AVERAGE_HALF_WIDTH_S + 5.0  # recent samples kept per sensor


# ------------------------------------------------------------------------------------------------
# core adapter (the real ComfortPipeline; a clearly marked stand-in until H2's module lands)
# ------------------------------------------------------------------------------------------------
class _StandInPipeline:
    """STAND-IN for ``comfort_nodes.pipeline.ComfortPipeline`` while it is being written.

    Mean-removed, UNWEIGHTED 5 s RMS per axis on windows aligned to multiples of 1 s of header time;
    N_MV-like block value every 300 s. These are NOT EN 12299 numbers; ``core_stand_in`` is True in
    every output made with it.
    """

    def __init__(self, config: Any = None) -> None:
        self._buf: dict[tuple[str, str], tuple[list[npt.NDArray[np.int64]], list[npt.NDArray[np.float64]]]] = {}
        self._next: dict[tuple[str, str], int] = {}
        self._blocks: dict[tuple[str, str], list[npt.NDArray[np.float64]]] = {}

    def push(self, position: str, t_ns: npt.NDArray[np.int64], acc_mps2: npt.NDArray[np.float64],
             kind: str = "P") -> list[dict[str, Any]]:
        key = (position, kind)
        ts, accs = self._buf.setdefault(key, ([], []))
        ts.append(np.asarray(t_ns, np.int64))
        accs.append(np.asarray(acc_mps2, np.float64))
        t = np.concatenate(ts)
        a = np.concatenate(accs)
        out: list[dict[str, Any]] = []
        nxt = self._next.setdefault(key, (int(t[0]) // 1_000_000_000 + 5) * 1_000_000_000)
        while t.size and t[-1] >= nxt:
            sel = (t > nxt - 5_000_000_000) & (t <= nxt)
            w = a[sel]
            rms = np.sqrt(np.mean((w - w.mean(axis=0)) ** 2, axis=0)) if w.shape[0] > 1 else np.full(3, np.nan)
            valid = bool(w.shape[0] > 1 and np.all(np.isfinite(rms)))
            out.append({"type": "ComfortWindow", "position": position, "kind": kind,
                        "t_start_ns": nxt - 5_000_000_000, "t_end_ns": nxt, "cc_x": float(rms[0]),
                        "cc_y": float(rms[1]), "cc_z": float(rms[2]), "valid": valid,
                        "reasons": "" if valid else "too few samples or NaN"})
            blk = self._blocks.setdefault(key, [])
            blk.append(rms)
            if len(blk) == 300:
                p95 = np.percentile(np.array(blk), 95, axis=0)
                out.append({"type": "NmvBlock", "position": position, "kind": kind,
                            "t_start_ns": nxt - 300_000_000_000, "t_end_ns": nxt,
                            "n_mv": float(6 * np.sqrt(np.sum(p95 ** 2))), "valid": bool(np.all(np.isfinite(p95)))})
                blk.clear()
            nxt += 1_000_000_000
        self._next[key] = nxt
        keep = t > nxt - 5_000_000_000
        self._buf[key] = ([t[keep]], [a[keep]])
        return out

    def summary(self) -> dict[str, Any]:
        return {"stand_in": True}


def load_core(window_columns: bool = False) -> tuple[Callable[[dict[str, Any]], Any], bool]:
    """Factory ``make(config_dict)`` of a fresh pipeline, and whether it is the stand-in;
    ``window_columns``: C_C windows as ComfortWindows (the analyser's form; the live monitor takes
    ComfortWindow objects), the same values."""
    try:
        from comfort_nodes.pipeline import ComfortPipeline, PipelineConfig
    except ImportError:
        return _StandInPipeline, True
    return (lambda cfg: ComfortPipeline(PipelineConfig.from_dict(cfg), window_columns=window_columns)), False


def nominal_rate_hz(fs_est_hz: float) -> float:
    """Estimated rate rounded to the nearest integer Hz (IMU drivers publish at integer rates)."""
    return float(max(1, round(fs_est_hz)))


# ------------------------------------------------------------------------------------------------
# results
# ------------------------------------------------------------------------------------------------
@dataclass
class Issue:
    """A data-quality finding: file, topic, time span (header time, ns) and a clear message."""

    file: str
    topic: str
    kind: str
    message: str
    start_ns: int | None = None
    end_ns: int | None = None
    severity: str = "warning"  # "warning": windows marked invalid; "error": topic/file unusable

    def describe(self) -> str:
        return describe_issue(vars(self))


END_OF_RECORD_NS = 2 ** 62


def fmt_time(ns: int | None) -> str:
    """Header time for messages: UTC ISO 8601 for epoch stamps, seconds otherwise."""
    if ns is None:
        return "?"
    if abs(ns) >= END_OF_RECORD_NS:
        return "end of record" if ns > 0 else "start of record"
    if ns > 10 ** 17:  # after 1973: an epoch stamp
        import datetime as _dt

        return _dt.datetime.fromtimestamp(ns / 1e9, tz=_dt.UTC).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"
    return f"{ns / 1e9:.3f} s"


def describe_issue(i: dict[str, Any]) -> str:
    """One line naming file, topic, time and what is wrong."""
    a, z = i.get("start_ns"), i.get("end_ns")
    span = "" if a is None else f" at {fmt_time(a)}" + (f" .. {fmt_time(z)}" if z is not None and z != a else "")
    return f"{i.get('file')}: {i.get('topic') or '(file)'}{span}: {i.get('kind')}: {i.get('message')}"


@dataclass
class BagResult:
    """Everything computed for one bag; :mod:`outputs` writes it, :mod:`fleet` aggregates it."""

    path: str
    storage: str = ""
    core_stand_in: bool = False
    sensors: list[dict[str, Any]] = field(default_factory=list)
    windows: RecordStore = field(default_factory=RecordStore)
    blocks: RecordStore = field(default_factory=RecordStore)
    events: RecordStore = field(default_factory=RecordStore)
    core_quality: list[dict[str, Any]] = field(default_factory=list)
    core_other: list[dict[str, Any]] = field(default_factory=list)
    core_summary: dict[str, Any] = field(default_factory=dict)
    issues: list[Issue] = field(default_factory=list)
    spectra: dict[str, dict[str, Any]] = field(default_factory=dict)
    odom: dict[str, list[float]] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    n_imu_messages: int = 0
    topics: list[dict[str, Any]] = field(default_factory=list)
    vehicle: str = ""
    line: str = ""
    sections: list[dict[str, Any]] = field(default_factory=list)
    elapsed_s: float = 0.0
    fatal: str = ""  # non-empty: nothing could be analysed
    core_config: dict[str, Any] = field(default_factory=dict)
    event_averages: dict[str, Any] = field(default_factory=dict)
    """seed 003 eq. 2 per "position/rule": u_s, mean_mps2 {x,y,z}, std_mps2, m, skipped (after the run)."""

    @property
    def has_warnings(self) -> bool:
        return bool(self.issues) or (len(self.windows) > 0 and not bool(np.all(self.windows.column("valid", True))))


@dataclass
class AnalysisResult:
    """Results of :func:`analyze` over one or more bags."""

    bags: list[BagResult]
    out: Path | None = None

    @property
    def exit_code(self) -> int:
        from comfort_nodes.analysis.outputs import exit_code

        return exit_code(self.bags)


# ------------------------------------------------------------------------------------------------
# record normalisation (core outputs are dataclasses; the stand-in gives dicts)
# ------------------------------------------------------------------------------------------------
def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if hasattr(v, "name") and hasattr(v, "value") and not isinstance(v, (str, int, float)):
        return v.name  # enums
    return v


class _NoCore:
    """Placeholder when no IMU data reached the core."""

    def summary(self) -> dict[str, Any]:
        return {}


_JSON_LEAVES = frozenset((str, int, bool, type(None)))


def jsonable(obj: Any) -> Any:
    """Nested dataclasses / numpy / tuples as plain JSON types (NaN and inf become None)."""
    t = type(obj)  # exact-type fast paths for the common leaves and containers (the summary has ~2500 nodes)
    if t is float:
        return obj if math.isfinite(obj) else None
    if t in _JSON_LEAVES:
        return obj
    if t is dict:
        return {str(k): jsonable(v) for k, v in obj.items()}
    if t is list or t is tuple:
        return [jsonable(v) for v in obj]
    if t is np.ndarray and (obj.dtype.kind in "iub" or (obj.dtype.kind == "f" and bool(np.isfinite(obj).all()))):
        return obj.tolist()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def record(obj: Any) -> dict[str, Any]:
    """A core output as a flat JSON-able dict with a ``type`` key (its class name)."""
    if isinstance(obj, dict):
        d = dict(obj)
        d.setdefault("type", "dict")
    else:
        d = dict(vars(obj)) if hasattr(obj, "__dict__") else {"value": obj}
        d["type"] = type(obj).__name__
    for k, v in d.items():
        if not isinstance(v, (str, int, float, bool)) and v is not None:
            d[k] = _plain(v)
    return d


_SIMPLE_TYPES = frozenset((str, int, float, bool, type(None)))


def _extend_objects(store: RecordStore, objs: list[Any]) -> bool:
    """``store.extend([record(o) for o in objs])`` for a run of instances of one class with a ``__dict__``
    (the core's frozen dataclasses), column by column; False (nothing done) for anything else."""
    if not objs:
        return True
    cls = type(objs[0])
    if cls is dict or not hasattr(objs[0], "__dict__") or any(type(o) is not cls for o in objs):
        return False
    dicts = [o.__dict__ for o in objs]
    d0 = dicts[0]
    nk = len(d0)
    if any(len(d) != nk for d in dicts):
        return False
    keys = list(d0)
    if "type" not in d0:
        keys.append("type")  # record() adds it last
    cols: dict[str, list[Any]] = {}
    for key in keys:
        if key == "type":
            cols[key] = [cls.__name__] * len(objs)
            continue
        vals = [d[key] for d in dicts]
        if not _SIMPLE_TYPES.issuperset(map(type, vals)):  # what record() converts
            vals = [v if v is None or isinstance(v, (str, int, float, bool)) else _plain(v) for v in vals]
        cols[key] = vals
    store.extend_columns(keys, cols, len(objs))
    return True


_WINDOW_KEYS = ("position", "kind", "index", "t_start_ns", "t_end_ns", "cc_x", "cc_y", "cc_z", "valid", "reasons",
                "comfort_class", "type")  # record() of a ComfortWindow: its fields in order, then the type


def _extend_windows(store: RecordStore, w: Any) -> None:
    """``store.extend([record(x) for x in w.windows()])`` of a ComfortWindows, from its columns."""
    k = len(w)
    if not k:
        return
    cc = w.cc_mps2
    lists: dict[tuple[str, ...], list[str]] = {}  # record() turns a reasons tuple into a list
    cols = {"position": [w.position] * k, "kind": [w.kind] * k, "index": np.asarray(w.index, np.int64),
            "t_start_ns": np.asarray(w.t_start_ns, np.int64), "t_end_ns": np.asarray(w.t_end_ns, np.int64),
            "cc_x": np.ascontiguousarray(cc[:, 0]), "cc_y": np.ascontiguousarray(cc[:, 1]),
            "cc_z": np.ascontiguousarray(cc[:, 2]), "valid": np.asarray(w.valid, np.bool_),
            "reasons": [lists.setdefault(r, list(r)) for r in w.reasons], "comfort_class": list(w.comfort_class),
            "type": ["ComfortWindow"] * k}
    store.extend_columns(_WINDOW_KEYS, cols, k)


def _category(rec: dict[str, Any]) -> str:
    t = str(rec.get("type", "")).lower()
    if "nmv" in t or "block" in t:
        return "block"
    if "event" in t:
        return "event"
    if "window" in t or "comfortupdate" in t or t == "comfort":
        return "window"
    if "quality" in t or "issue" in t or "health" in t:
        return "quality"
    return "other"


def _first(rec: dict[str, Any], *keys: str) -> Any:
    for k in keys:
        if k in rec and rec[k] is not None:
            return rec[k]
    return None


def span_of(rec: dict[str, Any]) -> tuple[int | None, int | None]:
    """(start, end) header time of a window/block/event record, ns."""
    end = _first(rec, "t_end_ns", "end_ns", "t_ns", "time_ns", "stamp_ns", "t_peak_ns")
    start = _first(rec, "t_start_ns", "start_ns", "t0_ns")
    if start is None and end is not None:
        dur = _first(rec, "duration_ns")
        start = int(end) - int(dur) if dur is not None else end
    return (int(start) if start is not None else None, int(end) if end is not None else None)


def _mark_invalid(rec: dict[str, Any], reason: str) -> None:
    """Mark a window / block / event invalid with ``reason`` (added to its ``reasons`` list)."""
    rec["valid"] = False
    reasons = rec.get("reasons")
    reasons = list(reasons) if isinstance(reasons, (list, tuple)) else ([reasons] if reasons else [])
    tag = reason.replace(" ", "_")
    if tag not in reasons:
        reasons.append(tag)
    rec["reasons"] = reasons
    if "comfort_class" in rec:
        rec["comfort_class"] = "invalid"


# ------------------------------------------------------------------------------------------------
# streaming Welch PSD (for one-third-octave spectra and Sperling Wz)
# ------------------------------------------------------------------------------------------------
class _Welch:
    """Running Welch average of the one-sided PSD of 3 axes ((m/s^2)^2/Hz): Hann window, 50 %
    overlap, mean removed per segment; segments containing NaN are skipped (scipy.signal.welch's
    definition; compiled steps in welch_kernels, the same sums for any split of the stream)."""

    def __init__(self, fs_hz: float, nperseg: int) -> None:
        self.fs = fs_hz
        self.n = nperseg
        self.win = np.hanning(nperseg + 1)[:-1] if nperseg > 1 else np.ones(1)
        self.scale = 1.0 / (fs_hz * float(np.sum(self.win ** 2)))
        self.acc = np.zeros((3, nperseg // 2 + 1))  # per axis
        self.count = 0
        self._tail = np.empty((3, 0))  # channel-major samples not yet in a complete segment

    @property
    def tail(self) -> npt.NDArray[np.float64]:
        """The samples held for the next segment, (n, 3)."""
        return self._tail.T

    def push(self, x: npt.NDArray[np.float64]) -> None:
        """Add samples (n, 3)."""
        self.push_channels(np.ascontiguousarray(np.asarray(x, dtype=np.float64).T))

    def push_channels(self, xa: npt.NDArray[np.float64]) -> None:
        """Add samples given channel-major, (3, n) C-contiguous (the layout the core filters in: the
        analyser transposes each batch once for both)."""
        buf = np.concatenate([self._tail, xa], axis=1) if self._tail.size else xa
        hop = self.n - self.n // 2  # scipy.signal.welch: noverlap = nperseg // 2
        m = buf.shape[1]
        nseg = (m - self.n) // hop + 1 if m >= self.n else 0
        if nseg > 0:
            seg, good = prepare_segments(buf, np.arange(nseg, dtype=np.int64) * hop, self.n, self.win)
            if good.any():
                # the transforms of a 2-D (segment x axis, n) view: the same 1-D transforms bit for bit,
                # ~35 % faster than along the last axis of the 3-D array
                spec = sp_rfft(seg.reshape(-1, self.n), axis=1).reshape(seg.shape[0], seg.shape[1], -1)
                self.count += add_periodograms(self.acc, spec, good, self.scale, self.n)
            buf = buf[:, nseg * hop:]
        self._tail = buf.copy()

    def psd(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        f = np.fft.rfftfreq(self.n, 1.0 / self.fs)
        return f, (self.acc.T / self.count if self.count else np.full_like(self.acc.T, np.nan))


def band_rms_from_psd(f: npt.NDArray[np.float64], psd: npt.NDArray[np.float64], fs_hz: float,
                      f_lo_hz: float = 0.5, f_hi_hz: float = 80.0) -> dict[str, Any]:
    """One-third-octave band RMS from a one-sided PSD, integrated exactly as
    :func:`comfort_nodes.statistics.octave.band_rms` does (seed 001 eq. 1-3; each bin's energy
    spread over its width, cumulative integral read at the exact base-10 band edges), with the
    ISO 2631:1985 reduced-comfort and fatigue-decreased-proficiency boundaries at those bands."""
    from comfort_nodes.statistics import octave

    f_hi_hz = min(f_hi_hz, fs_hz / 2 / 10 ** (1 / 20))
    k, centres, lower, upper = octave.third_octave_bands(f_lo_hz, f_hi_hz)
    df = float(f[1] - f[0])
    p2 = psd if psd.ndim == 2 else psd[:, None]
    edges = np.concatenate([[0.0], f[:-1] + df / 2, [min(f[-1] + df / 2, fs_hz / 2)]])
    rms = np.empty((centres.size, p2.shape[1]))
    for j in range(p2.shape[1]):
        cum = np.concatenate([[0.0], np.cumsum(p2[:, j] * df)])
        ms = np.interp(upper, edges, cum) - np.interp(lower, edges, cum)
        rms[:, j] = np.sqrt(np.maximum(ms, 0.0))
    nominal = [octave.NOMINAL_CENTRES_HZ.get(int(i), float(c)) for i, c in zip(k, centres, strict=True)]
    bounds = {}
    for direction in ("vertical", "horizontal"):
        for kind in ("reduced_comfort", "fatigue_decreased_proficiency"):
            _, lim = octave.boundary(direction, kind, 8.0, centres)
            bounds[f"{direction}/{kind}"] = [None if not np.isfinite(v) else float(v) for v in lim]
    return {"fc_hz": centres.tolist(), "nominal_hz": nominal, "rms": rms, "boundaries_8h": bounds, "df_hz": df}


def welch_nperseg(fs_hz: float, f_lo_hz: float = 0.5, min_bins_per_band: int = 4) -> int:
    """Segment length of :func:`comfort_nodes.statistics.octave.band_rms`'s default: the shortest
    giving ``min_bins_per_band`` bins in the lowest band."""
    from comfort_nodes.statistics import octave

    _, _, lower, upper = octave.third_octave_bands(f_lo_hz, 80.0)
    return math.ceil(min_bins_per_band * fs_hz / float(upper[0] - lower[0]))


# ------------------------------------------------------------------------------------------------
# per-topic state
# ------------------------------------------------------------------------------------------------
@dataclass
class _Topic:
    smap: SensorMap
    last_t: int | None = None
    n: int = 0
    fs_hz: float | None = None
    gravity: list[npt.NDArray[np.float64]] = field(default_factory=list)
    gravity_n: int = 0
    unit_verdict: str = ""  # "", "ok", "g", "odd"
    welch: _Welch | None = None
    pending: list[tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]] = field(default_factory=list)
    frame_ids: set[str] = field(default_factory=set)
    first_t: int | None = None
    open_breaks: list[tuple[int, str]] = field(default_factory=list)
    gravity_level: float | None = None
    queue: list[tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]] = field(default_factory=list)
    queued: int = 0
    rate_checked: bool = False
    recent: list[tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], int]] = field(default_factory=list)
    """Recent pushed batches (stamps, body-frame acceleration, latest stamp) for the seed 003 averages."""
    pending_peaks: list[tuple[int, str]] = field(default_factory=list)


def _runs(mask: npt.NDArray[np.bool_]) -> list[tuple[int, int]]:
    """(start, stop) index runs where mask is True."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


class BagAnalyzer:
    """Analysis of one bag; :meth:`run` returns a :class:`BagResult`."""

    def __init__(self, path: str | os.PathLike[str], mapping: Mapping | None = None,
                 progress: Any = None) -> None:
        """``progress``: a tqdm-like object (``total`` attribute, ``update(n)``), counting IMU samples."""
        self.path = Path(path)
        self.mapping = mapping or Mapping()
        self.progress = progress
        self._make_core, stand_in = load_core(window_columns=True)
        self.core: Any = None
        self.core_config: dict[str, Any] = dict(self.mapping.pipeline)
        self.res = BagResult(str(self.path), core_stand_in=stand_in, vehicle=self.mapping.vehicle,
                             line=self.mapping.line, sections=list(self.mapping.sections))
        self.topics: dict[str, _Topic] = {}
        self.invalid: list[tuple[str | None, int, int, str]] = []  # (position or None=all, start, end, reason)
        self.chainage = StreamingChainage()  # window/block chainage as they arrive (no whole odometry kept)
        self._odom_backlog: list[OdometryArrays] = []
        self._reported: set[int] = set()
        self._cat_of: dict[type, str] = {}  # record category of each core output class

    # -- issues ----------------------------------------------------------------------------------
    def issue(self, topic: str, kind: str, message: str, start_ns: int | None = None, end_ns: int | None = None,
              severity: str = "warning", position: str | None = None, mark: bool = True) -> None:
        self.res.issues.append(Issue(str(self.path), topic, kind, message, start_ns, end_ns, severity))
        if mark and start_ns is not None:
            self.invalid.append((position, int(start_ns), int(end_ns if end_ns is not None else start_ns), kind))

    # -- main loop ----------------------------------------------------------------------------------
    def run(self) -> BagResult:
        t0 = time.perf_counter()
        try:
            bag = open_bag(self.path)
        except BagOpenError as exc:
            self.res.fatal = str(exc)
            self.res.issues.append(Issue(str(self.path), "", "unreadable input", str(exc), severity="error"))
            return self.res
        except OSError as exc:
            self.res.fatal = f"{self.path}: {exc}"
            self.res.issues.append(Issue(str(self.path), "", "unreadable input", str(exc), severity="error"))
            return self.res
        self.res.storage = bag.storage
        try:
            self._scan(bag)
        except (BagOpenError, OSError) as exc:
            self.res.fatal = self.res.fatal or str(exc)
            self.issue("", "unreadable input", str(exc), severity="error", mark=False)
        except Exception as exc:  # noqa: BLE001 - last line of defence: report, never a traceback
            self.issue("", "internal error", f"analysis stopped early: {type(exc).__name__}: {exc}", severity="error",
                       mark=False)
        for ri in bag.issues:
            if id(ri) not in self._reported:
                self.res.issues.append(Issue(ri.file, ", ".join(ri.topics), ri.kind, ri.describe(), None, None))
        self._finish(bag)
        self.res.elapsed_s = time.perf_counter() - t0
        return self.res

    def _scan(self, bag: BagSource) -> None:
        topics = bag.topics
        self.res.topics = [{"name": t.name, "type": t.msgtype, "messages": t.message_count} for t in topics]
        imu_topics = [t.name for t in topics if t.msgtype == IMU_MSGTYPE]
        if self.progress is not None:
            counts = [t.message_count for t in topics if t.msgtype == IMU_MSGTYPE]
            if counts and min(counts) >= 0:
                self.progress.total = sum(counts)
                self.progress.refresh()
        odom = self.mapping.odom_topic
        for t in topics:
            if not t.msgtype:
                self.issue(t.name, "missing schema", "topic has no message type; skipped", mark=False)
            elif t.name.startswith("/imu/") and t.msgtype != IMU_MSGTYPE:
                self.issue(t.name, "unexpected type", f"an /imu/ topic of type {t.msgtype!r}, not {IMU_MSGTYPE}; skipped",
                           mark=False)
        if not imu_topics:
            self.issue("", "no IMU topic", f"no {IMU_MSGTYPE} topic in the bag (topics: "
                       f"{', '.join(f'{t.name} [{t.msgtype}]' for t in topics) or 'none'})", severity="error", mark=False)
        want = [*imu_topics, odom]
        last_t_by_topic: dict[str, int] = {}
        for item in bag.iter_batches(want):
            if isinstance(item, ReadBreak):
                ri = item.issue
                tops = [t for t in (ri.topics or imu_topics) if t in imu_topics]
                if not tops:
                    continue  # damage confined to topics the analysis does not use (reported at the end)
                self._reported.add(id(ri))
                for tp in tops:
                    st = self.topics.get(tp)
                    a = last_t_by_topic.get(tp, ri.start_ns if ri.start_ns is not None else -1)
                    self._pending_break(tp, st, a, ri.describe())
                continue
            if isinstance(item, ImuBatch):
                self._imu(item)
                if item.imu.t_ns.size:
                    last_t_by_topic[item.topic] = int(item.imu.t_ns[-1])
            else:
                tp, arr = item
                if tp == odom and arr.t_ns.size:
                    self.chainage.push(arr)
                    self.chainage.update(self.res.windows, self.res.blocks)
                    if self.core is None:
                        self._odom_backlog.append(arr)
                    else:
                        self._push_odom(arr)
        for tp, st in self.topics.items():
            self._flush_gravity(tp, st, final=True)
            self._drain(tp, st)
            for a, msg in st.open_breaks:  # damage after the last sample: the end of the record is lost
                self.issue(tp, "data lost", msg + " (no data after it)", a, END_OF_RECORD_NS, position=st.smap.position)
            st.open_breaks = []

    def _check_frame(self, topic: str, smap: SensorMap, frame_ids: tuple[str, ...]) -> None:
        """Warn when the header frame id (REP 145: imu_<position>) names another position than the mapping."""
        if not smap.source.startswith("default"):
            return  # an explicit mapping entry is the user's decision
        for fid in frame_ids:
            if fid.startswith("imu_") and len(fid) > 4 and fid[4:] != smap.position and not smap.ignore:
                self.issue(topic, "frame id", f"header frame id {fid!r} names position {fid[4:]!r}, but the topic is mapped "
                           f"to {smap.position!r} ({smap.source}); check the wiring or give a mapping file", mark=False)

    def _pending_break(self, topic: str, st: _Topic | None, after_ns: int, msg: str) -> None:
        """A read break on ``topic``: windows between its last sample before and its first after are invalid."""
        if st is None:
            self.issue(topic, "data lost", msg, mark=False)
            return
        st.open_breaks.append((after_ns, msg))

    def _imu(self, b: ImuBatch) -> None:
        st = self.topics.get(b.topic)
        if st is None:
            smap = self.mapping.resolve(b.topic, b.imu.frame_ids)
            st = self.topics[b.topic] = _Topic(smap)
            self.res.sensors.append({"topic": b.topic, "position": smap.position, "kind": smap.kind,
                                     "rotation": [list(r) for r in smap.rotation], "scale_to_mps2": smap.scale_to_mps2,
                                     "mapping": smap.source, "ignored": smap.ignore,
                                     "frame_ids": list(b.imu.frame_ids)})
            self._check_frame(b.topic, smap, b.imu.frame_ids)
        if st.smap.ignore:
            return
        t = b.imu.t_ns
        if t.size == 0:
            return
        st.frame_ids.update(b.imu.frame_ids)
        acc = st.smap.apply(b.imu.linear_acceleration)
        pos = st.smap.position
        for after, msg in st.open_breaks:
            self.issue(b.topic, "data lost", msg, after, int(t[0]), position=pos)
        st.open_breaks = []
        # stamps: backwards or duplicated
        prev = st.last_t
        dt = np.diff(t) if prev is None else np.diff(np.concatenate([[prev], t]))
        bad = np.flatnonzero(dt <= 0)
        if bad.size:
            t_all = t if prev is None else np.concatenate([[prev], t])
            for i in bad[:5].tolist():
                what = "duplicated" if dt[i] == 0 else f"backwards by {-dt[i] / 1e6:.3f} ms"
                self.issue(b.topic, "timestamps", f"header stamp {what} (sample after the one at {fmt_time(int(t_all[i]))})",
                           int(t_all[i]), int(t_all[i + 1]) if dt[i] == 0 else int(t_all[i]), position=pos)
            if bad.size > 5:
                self.issue(b.topic, "timestamps", f"{bad.size - 5} more non-increasing header stamps in this batch",
                           int(t[0]), int(t[-1]), position=pos)
        # NaN / Inf
        all_fin = bool(np.isfinite(acc).all())  # one contiguous reduction; per row only if needed
        fin = np.ones(acc.shape[0], bool) if all_fin else np.isfinite(acc).all(axis=1)
        if not all_fin:
            for a, z in _runs(~fin)[:5]:
                self.issue(b.topic, "non-finite samples", f"{z - a} sample(s) with NaN/Inf acceleration",
                           int(t[a]), int(t[z - 1]), position=pos)
        if st.first_t is None:
            st.first_t = int(t[0])
        if st.fs_hz is None and t.size > 10:
            d = np.diff(t)
            d = d[d > 0]
            if d.size:
                st.fs_hz = 1e9 / float(np.median(d))
        st.n += t.size
        self.res.n_imu_messages += int(t.size)
        self.res.start_ns = int(t[0]) if self.res.start_ns is None else min(self.res.start_ns, int(t[0]))
        self.res.end_ns = int(t[-1]) if self.res.end_ns is None else max(self.res.end_ns, int(t[-1]))
        # units: judge the gravity level on the first seconds before anything is pushed
        if st.unit_verdict == "":
            st.pending.append((t, acc))
            st.gravity_n += int(fin.sum())
            st.gravity.append(np.linalg.norm(acc[fin], axis=1))
            if st.fs_hz and st.gravity_n >= GRAVITY_CHECK_S * st.fs_hz:
                self._flush_gravity(b.topic, st, final=False)
        else:
            self._push(b.topic, st, t, acc)
        st.last_t = int(t[-1])
        if self.progress is not None:
            self.progress.update(int(t.size))

    def _flush_gravity(self, topic: str, st: _Topic, final: bool) -> None:
        if st.unit_verdict != "":
            return
        g = np.concatenate(st.gravity) if st.gravity else np.empty(0)
        if not final and st.fs_hz:
            # exactly the first GRAVITY_CHECK_S of finite samples, whatever the size of the read batches
            g = g[: max(1, math.ceil(GRAVITY_CHECK_S * st.fs_hz))]
        level = float(np.median(g)) if g.size else float("nan")
        st.gravity_level = level
        t_first = int(st.pending[0][0][0]) if st.pending else None
        if not np.isfinite(level):
            st.unit_verdict = "odd"
        elif abs(level - STANDARD_GRAVITY) <= 2.5:
            st.unit_verdict = "ok"
        elif abs(level - 1.0) <= 0.25:
            st.unit_verdict = "g"
            self.issue(topic, "wrong unit", f"gravity level {level:.3f} (median |a| of the first {GRAVITY_CHECK_S:.0f} s) is ~1, "
                       "not ~9.81 m/s^2: acceleration seems to be in g. All windows of this sensor are invalid; "
                       "declare 'units: g' in the mapping to convert explicitly",
                       t_first, None, position=st.smap.position, mark=False)
        else:
            st.unit_verdict = "odd"
            self.issue(topic, "gravity level", f"median |a| = {level:.3f} m/s^2, expected ~9.81 (REP 145: accelerations include gravity); "
                       "check units and mounting. Values are reported but windows are marked invalid",
                       t_first, None, position=st.smap.position, mark=False)
        if st.unit_verdict != "ok":
            self.invalid.append((st.smap.position, -END_OF_RECORD_NS, END_OF_RECORD_NS,
                                 "wrong unit" if st.unit_verdict == "g" else "gravity level"))
        pend, st.pending, st.gravity = st.pending, [], []
        for t, a in pend:
            self._push(topic, st, t, a)

    def _push(self, topic: str, st: _Topic, t: npt.NDArray[np.int64], acc: npt.NDArray[np.float64]) -> None:
        """Queue samples for the core; the core gets them in batches of >= PUSH_BATCH samples (its
        outputs do not depend on the split, and fewer calls cost less than small crash-safe chunks)."""
        st.queue.append((t, acc))
        st.queued += int(t.shape[0])
        if st.queued >= PUSH_BATCH:
            self._drain(topic, st)

    def _drain(self, topic: str, st: _Topic) -> None:
        if not st.queue:
            return
        if len(st.queue) == 1:
            t, acc = st.queue[0]
        else:
            t = np.concatenate([q[0] for q in st.queue])
            acc = np.concatenate([q[1] for q in st.queue])
        st.queue, st.queued = [], 0
        self._push_now(topic, st, t, acc)

    def _push_now(self, topic: str, st: _Topic, t: npt.NDArray[np.int64], acc: npt.NDArray[np.float64]) -> None:
        xa = np.ascontiguousarray(acc.T, dtype=np.float64)  # channel-major once, for the Welch and the core
        acc = xa.T  # the core's channel takes acc.T (= xa, no copy); nothing writes into the batch
        if st.welch is None and st.fs_hz:
            st.welch = _Welch(st.fs_hz, next_fast_len(welch_nperseg(st.fs_hz), real=True))
        if st.welch is not None:
            st.welch.push_channels(xa)
        if self.core is None and not self._start_core(topic, st):
            return
        if not st.rate_checked and st.fs_hz:
            st.rate_checked = True
            fs_core = float(self.core_config.get("fs_hz", 0.0))
            if fs_core and abs(st.fs_hz - fs_core) > 0.02 * fs_core:
                self.issue(topic, "sample rate", f"{st.fs_hz:.2f} Hz, but the core runs at fs_hz = {fs_core:g} Hz (one rate for "
                           "all IMUs; set pipeline: {fs_hz: ...} in the mapping or analyse this sensor separately); "
                           "all windows of this sensor are invalid", int(t[0]), None, position=st.smap.position, mark=False)
                self.invalid.append((st.smap.position, -END_OF_RECORD_NS, END_OF_RECORD_NS, "sample rate"))
        try:
            outs = self.core.push(st.smap.position, t, acc, kind=st.smap.kind)
        except Exception as exc:  # noqa: BLE001 - the core refuses bad input: report and mark the span
            self.issue(topic, "core refused batch", f"{type(exc).__name__}: {exc}", int(t[0]), int(t[-1]),
                       position=st.smap.position)
            return
        self._collect(outs or [])
        try:
            self._event_windows(st, t, acc, outs or [])
        except Exception as exc:  # noqa: BLE001 - an optional statistic must not stop the analysis
            self.issue(topic, "internal error", f"event averaging failed: {type(exc).__name__}: {exc}", mark=False)

    # -- seed 003 eq. 2: response averaged around the event peaks ------------------------------------
    def _event_windows(self, st: _Topic, t: npt.NDArray[np.int64], acc: npt.NDArray[np.float64], outs: list[Any],
                       final: bool = False) -> None:
        """Keep the last EVENT_BUFFER_S of this sensor's body-frame acceleration; for every discrete
        event of this sensor, once the samples up to peak + EVENT_AVERAGE_HALF_WIDTH_S have arrived,
        add its window to the running seed 003 eq. 2 average (events.averaging.average_around_peaks)."""
        if t.size:
            st.recent.append((t, acc, int(t.max())))
            # the last EVENT_BUFFER_S, and never less than this batch and 2 half widths + 5 s before it (a
            # read batch longer than the buffer, e.g. one big chunk, must not lose its own events' windows);
            # whole batches are kept (no copy per push: a sensor without events costs nothing here)
            cut = min(int(t[-1]) - int(EVENT_BUFFER_S * 1e9),
                      int(t[0]) - int((2 * EVENT_AVERAGE_HALF_WIDTH_S + 5.0) * 1e9))
            while len(st.recent) > 1 and st.recent[0][2] <= cut:
                st.recent.pop(0)
        for o in outs:
            if type(o).__name__ == "DiscreteEvent" and getattr(o, "kind", st.smap.kind) == st.smap.kind:
                key = f"{o.kind}.{o.axis}.{o.source}>{o.threshold_mps2:g}"
                st.pending_peaks.append((int(o.t_peak_ns), key))
        if not st.pending_peaks or not st.recent:
            return
        hw_ns = int(EVENT_AVERAGE_HALF_WIDTH_S * 1e9)
        last_t = int(st.recent[-1][0][-1])
        ready = [p for p in st.pending_peaks if final or p[0] + hw_ns <= last_t]
        if not ready:
            return
        st.pending_peaks = [p for p in st.pending_peaks if p not in ready]
        from comfort_nodes.events.averaging import average_around_peaks

        # the batches around the ready peaks (1 s margin), times from the sensor's first stamp (the same
        # x whatever was kept)
        lo, hi = min(p[0] for p in ready) - hw_ns - 10**9, max(p[0] for p in ready) + hw_ns + 10**9
        near = [(bt, ba) for bt, ba, bmax in st.recent if bmax >= lo and int(bt.min()) <= hi]
        if not near:
            return
        buf_t = np.concatenate([bt for bt, _ in near]) if len(near) > 1 else near[0][0]
        buf_a = np.concatenate([ba for _, ba in near]) if len(near) > 1 else near[0][1]
        t0 = int(st.first_t if st.first_t is not None else buf_t[0])
        x = (buf_t - t0) / 1e9
        step = 1.0 / (st.fs_hz or 200.0)
        for key in dict.fromkeys(k for _, k in ready):
            peaks = np.array([(tp - t0) / 1e9 for tp, k in ready if k == key])
            acc_key = f"{st.smap.position}/{key}"
            agg = self.res.event_averages.setdefault(acc_key, {"sum": None, "sum2": None, "m": 0, "skipped": 0})
            try:
                r = average_around_peaks(x, buf_a, peaks, EVENT_AVERAGE_HALF_WIDTH_S, step=step)
            except ValueError:  # stamps not increasing in the buffer (reported elsewhere): leave these out
                agg["skipped"] += int(peaks.size)
                continue
            agg["skipped"] += r.peaks_skipped
            if r.m:
                w = r.windows.sum(axis=0)
                w2 = (r.windows ** 2).sum(axis=0)
                agg["sum"] = w if agg["sum"] is None else agg["sum"] + w
                agg["sum2"] = w2 if agg["sum2"] is None else agg["sum2"] + w2
                agg["m"] += r.m
                agg["u_s"] = r.u

    def _start_core(self, topic: str, st: _Topic) -> bool:
        """Create the pipeline once the first stream's rate is known (``fs_hz`` from the mapping's
        ``pipeline:`` section if given, else the estimated rate rounded to an integer Hz)."""
        cfg = dict(self.core_config)
        if "fs_hz" not in cfg:
            cfg["fs_hz"] = nominal_rate_hz(st.fs_hz or 200.0)
        try:
            self.core = self._make_core(cfg)
        except Exception as exc:  # noqa: BLE001 - a bad config is reported, never a traceback
            self.res.fatal = f"pipeline configuration refused: {exc}"
            self.issue(topic, "configuration", self.res.fatal, severity="error", mark=False)
            self._make_core = lambda _cfg: None
            return False
        self.core_config = cfg
        self.res.core_config = cfg
        for arr in self._odom_backlog:
            self._push_odom(arr)
        self._odom_backlog = []
        return True

    def _push_odom(self, arr: OdometryArrays) -> None:
        fn = getattr(self.core, "push_odometry", None)
        if callable(fn):
            try:
                fn(arr.t_ns, arr.chainage_m)
            except Exception as exc:  # noqa: BLE001
                self.issue(self.mapping.odom_topic, "core refused odometry", f"{type(exc).__name__}: {exc}",
                           int(arr.t_ns[0]), int(arr.t_ns[-1]), mark=False)

    def _mark_store(self, store: RecordStore) -> None:
        """valid=False and the reason on every record whose span meets an issue span."""
        n = len(store)
        if not n or "t_start_ns" not in store.keys() or "t_end_ns" not in store.keys():
            return
        s, e = store.column("t_start_ns"), store.column("t_end_ns")
        pos_col = store.column("position", "")
        if "valid" not in store.keys():
            store.set_column("valid", np.ones(n, dtype=bool))
        hit: dict[int, list[str]] = {}
        for pos, a, z, reason in self.invalid:
            # a point issue (a == z) touches the records containing it; a gap (a = last sample before,
            # z = first sample after) touches the records that span into it
            m = ((s <= z) & (e >= a)) if a == z else ((s < z) & (e > a))
            if pos is not None:
                m &= pos_col == pos
            for i in np.flatnonzero(m).tolist():
                hit.setdefault(i, []).append(reason)
        if not hit:
            return
        idx = sorted(hit)
        rows = [store[i] for i in idx]
        for r, i in zip(rows, idx, strict=True):
            for reason in hit[i]:
                _mark_invalid(r, reason)
        for key in ("valid", "reasons", "comfort_class"):
            if any(key in r for r in rows):
                store.set_values(key, idx, [r.get(key) for r in rows])

    def _collect(self, outs: Iterable[Any]) -> None:
        """Core outputs -> records, appended to their store in bulk: the same rows as ``record`` of each
        output appended in order (RecordStore.extend / extend_columns; a run of one dataclass goes in
        column by column from the instances' ``__dict__``, without a dict per record)."""
        res = self.res
        by_store: dict[int, tuple[Any, list[Any]]] = {}
        stores = {"window": res.windows, "block": res.blocks, "event": res.events, "quality": res.core_quality}
        cat_of = self._cat_of
        for o in outs:
            cls = type(o)
            if cls is ComfortWindows:  # a run of C_C windows in columns: their records without an object each
                _extend_windows(res.windows, o)
                continue
            if cls is dict:
                item: Any = record(o)
                cat = _category(item)
            else:
                item = o
                cat = cat_of.get(cls)
                if cat is None:
                    cat = cat_of[cls] = _category(record(o))
            store = stores.get(cat, res.core_other)
            ent = by_store.get(id(store))
            if ent is None:
                ent = by_store[id(store)] = (store, [])
            ent[1].append(item)
        for store, items in by_store.values():
            if hasattr(store, "extend_columns") and _extend_objects(store, items):
                continue
            recs = [i if type(i) is dict else record(i) for i in items]
            if hasattr(store, "extend"):
                store.extend(recs)
            else:
                for r in recs:
                    store.append(r)
        self.chainage.update(res.windows, res.blocks)

    # -- end of bag ----------------------------------------------------------------------------------
    def _finish(self, bag: BagSource) -> None:
        if self.core is None:
            self.core = _NoCore()
        for name in ("flush", "finish", "close"):
            fn = getattr(self.core, name, None)
            if callable(fn):
                try:
                    flushed = list(fn() or [])
                    self._collect(flushed)
                except Exception as exc:  # noqa: BLE001
                    flushed = []
                    self.issue("", "internal error", f"core {name}() failed: {exc}", mark=False)
                break
        else:
            flushed = []
        for st in self.topics.values():
            mine = [o for o in flushed if getattr(o, "position", None) == st.smap.position]
            if st.pending_peaks or mine:
                self._event_windows(st, np.empty(0, np.int64), np.empty((0, 3)), mine, final=True)
        for key, agg in list(self.res.event_averages.items()):
            if "sum" not in agg:
                continue
            m = agg["m"]
            if m and agg["sum"] is not None:
                mean = agg["sum"] / m
                std = np.sqrt(np.maximum(agg["sum2"] / m - mean ** 2, 0.0))
                self.res.event_averages[key] = {
                    "u_s": agg["u_s"].tolist(), "m": m, "skipped": agg["skipped"], "half_width_s": EVENT_AVERAGE_HALF_WIDTH_S,
                    "signal": "body-frame acceleration incl. gravity (m/s^2)",
                    "mean_mps2": {ax: mean[:, i].tolist() for i, ax in enumerate("xyz")},
                    "std_mps2": {ax: std[:, i].tolist() for i, ax in enumerate("xyz")}}
            else:
                self.res.event_averages[key] = {"m": 0, "skipped": agg["skipped"], "half_width_s": EVENT_AVERAGE_HALF_WIDTH_S}
        try:
            self.res.core_summary = jsonable(self.core.summary())
        except Exception as exc:  # noqa: BLE001
            self.res.core_summary = {"error": f"{type(exc).__name__}: {exc}"}
        # chainage and speed at each window / block end (events carry the core's chainage): interpolated
        # over the whole odometry, the same numbers as one np.interp at the end (analysis/chainage.py)
        try:
            if self.chainage.n:
                self.res.odom = self.chainage.trace()
            self.chainage.finish([self.res.windows, self.res.blocks])
        finally:
            self.chainage.close()
        # invalid spans -> every record they touch
        for store in (self.res.windows, self.res.blocks, self.res.events):
            self._mark_store(store)

        # spectra (whole record, streaming Welch; Sperling Wz is the core's, in core_summary)
        for tp, st in self.topics.items():
            if st.welch is None or st.welch.count == 0:
                continue
            f, p = st.welch.psd()
            bands = band_rms_from_psd(f, p, st.welch.fs)
            key = f"{st.smap.position}/{st.smap.kind}"
            rms = bands.pop("rms")
            self.res.spectra[key] = {
                "topic": tp, "position": st.smap.position, "kind": st.smap.kind, "fs_hz": st.welch.fs,
                "segments": st.welch.count, "nperseg": st.welch.n, **bands,
                "band_rms_mps2": {ax: rms[:, i].tolist() for i, ax in enumerate("xyz")},
                "valid": st.unit_verdict == "ok",
                "gravity_level_mps2": st.gravity_level,
            }


def analyze_bag(path: str | os.PathLike[str], mapping: Mapping | str | os.PathLike[str] | None = None,
                out: str | os.PathLike[str] | None = None, progress: Any = None, figures: bool = True) -> BagResult:
    """Analyse one bag (see module docstring); with ``out`` also write its outputs there
    (``figures=False``: tables and summary.json only, no PNG and no report.html)."""
    m = mapping if isinstance(mapping, Mapping) else load_mapping(mapping)
    res = BagAnalyzer(path, m, progress).run()
    if out is not None:
        from comfort_nodes.analysis.outputs import write_bag_outputs

        write_bag_outputs(res, Path(out), figures=figures, report=figures)
    return res


def bag_out_dir(out: Path, bag: Path, all_bags: list[Path]) -> Path:
    """Per-bag output folder: OUT itself for a single bag, OUT/<bag name> for several."""
    if len(all_bags) == 1:
        return out
    name = bag.name if bag.suffix not in (".mcap", ".db3") else bag.stem
    names = [b.name if b.suffix not in (".mcap", ".db3") else b.stem for b in all_bags]
    if names.count(name) > 1:
        name = f"{name}_{all_bags.index(bag)}"
    return out / name


def analyze(paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]],
            mapping: Mapping | str | os.PathLike[str] | None = None,
            out: str | os.PathLike[str] | None = None, progress: bool = False) -> AnalysisResult:
    """Analyse bags serially. ``paths``: bag directories, ``.mcap``/``.db3`` files or folders of bags.

    With ``out``: one bag writes into OUT, several into OUT/<bag>/ plus the fleet summary in OUT.
    """
    plist = [paths] if isinstance(paths, (str, os.PathLike)) else list(paths)
    bags = find_bags(plist)
    m = mapping if isinstance(mapping, Mapping) else load_mapping(mapping)
    outp = Path(out) if out is not None else None
    results = []
    for b in bags:
        dst = bag_out_dir(outp, b, bags) if outp is not None else None
        results.append(analyze_bag(b, m, dst, progress=None))
    if outp is not None and len(bags) > 1:
        from comfort_nodes.analysis.fleet import write_fleet_summary

        write_fleet_summary([r for r in results], outp)
    return AnalysisResult(results, outp)
