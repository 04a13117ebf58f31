"""ComfortPipeline: the one comfort core behind the live monitor, the player-fed monitor and the
offline analyser (same samples in -> bit-identical outputs, however they are split into messages).

Per position (string) and channel kind ("P" floor; optional "A" seat pan, "D" backrest):

    t_ns (n,) int64, acc_mps2 (n, 3) REP 103 / REP 145 specific force (gravity included)
      -> quality.samples.SampleChecker        per-sample reason flags, filter restart points
      -> weighting (SosFilter per axis)       EN 12299 Wd, Wd, Wb (P, A), Wc, Wd, Wd (D);
                                              started at the steady state of the first sample
                                              (quality.gravity: gravity gives no transient)
      -> statistics.window_rms                segment sums -> 5 s RMS every hop_s  -> ComfortWindow
                                              non-overlapping 5 s RMS -> 60 per block -> NmvBlock
      -> events.peaks / PdeEvaluator          threshold runs -> DiscreteEvent (with P_DE)
      -> run totals                           summary(): N_MV run, ISO 2631 a_w, VDV, MTVV, a_v, Wz

Time faults: a backwards step or a gap in the stamps ends an epoch. Segments, windows and
discrete-event runs never span one: windows started before it are emitted cut and invalid (the
fault's reason), the window grid restarts at the first sample after it, and the run summary
reports the earliest and latest stamp and ``duration_s`` = the covered time (sum of the sample
intervals that are not time faults), so no output has a negative duration.

Determinism: every stage carries its state and works on sample counts from the stream start
(window boundaries, segment sums, percentiles, event runs), so pushing one sample at a time or
the whole array gives identical outputs in the identical order. Each push returns its outputs
sorted by (index of the sample that completed the output, output type, sub-key). The one
exception is :class:`NvaBlock`, which needs the P, A and D blocks of the same index: its values
do not depend on the split, but which push returns it depends on how the three streams are
interleaved. Chainage of an event is interpolated from the odometry received before the event
is released (linear extrapolation past the last point).

Holding and prefetch: a push whose samples do not complete the current segment only holds them;
the push that completes it filters everything held. :meth:`ComfortPipeline.prefetch` (or
``push(..., hold=False)``) filters the held samples earlier, e.g. while a live caller waits for the
next message burst, so the completing push filters only its own samples (the critical path from
a window's last sample to its value). Prefetching changes no output, no order and not which push
returns an output: the return points are counted from the previous return, outputs completed by
prefetched samples (at a time fault) and the release of discrete events wait for that push
(tests/test_pipeline_prefetch.py).
"""

from __future__ import annotations

import math
import numbers
import operator
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import ArrayLike

from .events.peaks import DiscreteEvent, PdeEvaluator, Peak, PeakDetector
from .events.stats import EventStatistics, EventSummary
from .quality.gravity import LowPassGravity
from .quality.samples import SATURATION_DEFAULT_MPS2, Flag, SampleCheckConfig, SampleChecker, flag_names
from .statistics.en12299 import (
    PDE_DEFAULT,
    BlockResult,
    MeanComfort,
    PdeConstants,
    comfort_class_cc,
    comfort_class_n,
    comfort_classes_cc,
    n_mv,
    n_va,
    n_vd,
)
from .statistics.percentile import PERCENTILE_RULES
from .statistics.welch_kernels import add_periodograms, prepare_segments
from .statistics.window_rms import Segments, SegmentSums, WindowAssembler, WindowBatch, samples_per

__all__ = [
    "KINDS", "AXES", "DEFAULT_WEIGHTINGS", "EventRule", "PipelineConfig", "ConfigError",
    "ComfortWindow", "ComfortWindows", "NmvBlock", "NvaBlock", "DiscreteEvent", "QualityIssue", "Output",
    "PositionSummary", "RunSummary", "ComfortPipeline",
]

KINDS = ("P", "A", "D")
AXES = ("x", "y", "z")
DEFAULT_WEIGHTINGS: dict[str, tuple[str, str, str]] = {
    "P": ("Wd", "Wd", "Wb"),  # EN 12299 floor
    "A": ("Wd", "Wd", "Wb"),  # seat pan (N_VA uses a_YA95(Wd), a_ZA95(Wb))
    "D": ("Wc", "Wd", "Wd"),  # backrest (N_VA uses a_XD95(Wc))
}


# ----------------------------------------------------------------------------- weighting filters
# comfort_nodes.weighting (H1): magnitude-matched SOS designs per rate + streaming SosFilter.
from .weighting import SosFilter, design_sos  # noqa: E402
from .weighting.sosfilter import FilterRows  # noqa: E402

WEIGHTING_SOURCE = "comfort_nodes.weighting"
NVA_MAX_LAG_BLOCKS = 288
"""N_VA pairing window (blocks): the P, A and D blocks of one index must all arrive before any of
the three streams is 288 blocks (24 h of 5-minute blocks) further; older incomplete sets are
dropped so that a position without seat sensors does not keep every floor block (R-P5)."""

try:  # H1's ISO 2631-1 running RMS (MTVV) and vibration total value
    from .statistics.iso2631 import ExponentialRunningRms, LinearRunningRms, reaction_labels, running_ms_max
except ImportError:  # pragma: no cover
    ExponentialRunningRms = LinearRunningRms = None  # type: ignore[assignment,misc]
    reaction_labels = None  # type: ignore[assignment]
try:  # H1's Sperling Wz
    from .statistics.sperling import wz_from_psd
except ImportError:  # pragma: no cover
    wz_from_psd = None  # type: ignore[assignment]


# ----------------------------------------------------------------------------- configuration
class ConfigError(ValueError):
    """Invalid pipeline configuration; the message names the key and the allowed range."""


@dataclass(frozen=True)
class EventRule:
    """Discrete-event rule: runs of ``axis`` beyond ±``threshold_mps2`` (seed 003: y, 0.45 m/s²).

    ``source`` "raw": gravity-removed unweighted acceleration (running 0.1 Hz low-pass subtracted,
    quality.gravity.LowPassGravity); or a weighting name equal to the axis' comfort weighting
    of that kind (e.g. "Wd" for y at the floor) to use the weighted signal.
    """

    axis: str = "y"
    threshold_mps2: float = 0.45
    source: str = "raw"
    polarity: str = "both"
    kind: str = "P"
    hysteresis: float = 0.1
    """A run ends at |x| <= threshold·(1 − hysteresis) (noise at the threshold does not split it)."""

    @property
    def key(self) -> str:
        """Short name, e.g. 'P.y.raw>0.45'."""
        return f"{self.kind}.{self.axis}.{self.source}>{self.threshold_mps2:g}"


def _range_text(rng: tuple[float, float, bool, bool]) -> str:
    lo, hi, li, hi_inc = rng
    return f"{'[' if li else '('}{lo}, {hi}{']' if hi_inc else ')'}"


def _check_number(key: str, v: Any, rng: tuple[float, float, bool, bool], integer: bool = False,
                  or_null: bool = False) -> float | int:
    """``v`` as float (int if ``integer``) if it is a finite number inside ``rng``, else ConfigError
    naming ``key``, the value and the allowed range."""
    lo, hi, li, hi_inc = rng
    kind = "an integer" if integer else "a finite number"
    allowed = f"must be {kind} in {_range_text(rng)}" + (" or null (off)" if or_null else "")
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
        raise ConfigError(f"pipeline config: {key}={v!r} {allowed}")
    if integer and not isinstance(v, numbers.Integral):
        raise ConfigError(f"pipeline config: {key}={v!r} {allowed}")
    f = float(v)
    ok = math.isfinite(f) and (f >= lo if li else f > lo) and (f <= hi if hi_inc else f < hi)
    if not ok:
        raise ConfigError(f"pipeline config: {key}={v!r} outside the allowed range {_range_text(rng)}"
                          + (" (or null: off)" if or_null else "") + ("; NaN and Inf are refused" if f != f or
                                                                    math.isinf(f) else ""))
    return int(f) if integer else f


@dataclass(frozen=True)
class PipelineConfig:
    """Configuration of :class:`ComfortPipeline` (all SI; loadable with :meth:`from_dict`)."""

    fs_hz: float = 200.0
    """Nominal sample rate (Hz) of every IMU stream."""
    window_s: float = 5.0
    """RMS window (EN 12299: 5 s)."""
    hop_s: float = 1.0
    """C_C update interval (**unverified** in EN 12299; peers use 1, 4.9 and 5 s)."""
    block_windows: int = 60
    """Non-overlapping windows per N_MV block (EN 12299: 60 x 5 s = 5 min)."""
    weightings: Mapping[str, tuple[str, str, str]] = field(default_factory=lambda: dict(DEFAULT_WEIGHTINGS))
    """Weighting per kind and axis (x, y, z)."""
    percentile_rule: str = "linear"
    """'linear' (numpy type 7, default) or 'nearest_rank' (**unverified** which EN 12299 means)."""
    gravity_removal: bool = True
    """Start the weighting filters at the steady state of the first sample (no gravity transient)."""
    gravity_lowpass_hz: float = 0.1
    """Corner of the running gravity estimate subtracted from 'raw' event channels."""
    events: tuple[EventRule, ...] = (EventRule(),)
    event_levels_mps2: tuple[float, ...] = (0.45, 0.6, 0.8, 1.0)
    """Exceedance levels reported by the event statistics."""
    pde: PdeConstants = PDE_DEFAULT
    """EN 12299 P_DE constants and window (**unverified**)."""
    gap_factor: float = 1.5
    """A sample interval above gap_factor·T is a gap (samples missing): filters restart after it."""
    jitter_tol: float = 0.25
    """Relative deviation of one sample interval from T flagged as jitter."""
    rate_tol: float = 0.02
    """Relative deviation of the mean interval over ``rate_window_s`` flagged as a rate change."""
    rate_window_s: float = 1.0
    settle_s: float = 4.0
    """Flagged ``filter_settling`` after a filter restart (0.4 Hz high-pass transient < 0.1 % after 4 s)."""
    saturation_mps2: float | None = SATURATION_DEFAULT_MPS2
    """Plausibility limit per axis (m/s²; default 156.9 = 16 g, the range of common MEMS IMUs). A sample
    with |a| >= it on any axis is flagged ``saturation`` and treated like NaN: not fed to the filters,
    the windows holding it invalid, the filters restarted after it and ``settle_s`` flagged. Raise it
    for a wider-range sensor; ``None`` turns the check off (not recommended: a spike then rings through
    the weighting filters into valid-looking windows)."""
    iso2631: bool = True
    """Keep ISO 2631-1 running RMS (MTVV linear and exponential, tau = 1 s)."""
    iso_k: tuple[float, float, float] = (1.0, 1.0, 1.0)
    """ISO 2631-1 multiplying factors for a_v of the x, y, z floor channels (**unverified** use)."""
    sperling: bool = True
    """Accumulate a PSD (Hann, non-overlapping segments) for Sperling Wz in the summary."""
    sperling_segment_s: float = 10.0

    # numeric ranges: key -> (lo, hi, lo_inclusive, hi_inclusive); NaN and ±Inf are always refused
    _RANGES = {
        "fs_hz": (100.0, 100000.0, True, True),
        "window_s": (0.0, 60.0, False, True),
        "hop_s": (0.0, 60.0, False, True),
        "block_windows": (1, 100000, True, True),
        "gravity_lowpass_hz": (0.001, 10.0, True, True),
        "gap_factor": (1.0, 100.0, False, True),
        "jitter_tol": (0.0, 1.0, False, True),
        "rate_tol": (0.0, 1.0, False, False),
        "rate_window_s": (0.0, 600.0, False, True),
        "settle_s": (0.0, 600.0, True, True),
        "sperling_segment_s": (0.5, 600.0, True, True),
    }
    _SATURATION_RANGE = (0.0, 1.0e5, False, True)
    _EVENT_LEVEL_RANGE = (0.0, 1000.0, False, False)
    _THRESHOLD_RANGE = (0.0, 1000.0, False, False)
    _HYSTERESIS_RANGE = (0.0, 1.0, True, False)
    _ISO_K_RANGE = (0.0, 10.0, True, True)
    _PDE_RANGES = {"a": (-1000.0, 1000.0, True, True), "b": (-1000.0, 1000.0, True, True),
                   "c": (-1000.0, 1000.0, True, True), "window_s": (0.0, 60.0, False, True)}

    def __post_init__(self) -> None:
        for key, rng in self._RANGES.items():
            _check_number(key, getattr(self, key), rng, integer=key == "block_windows")
        if self.hop_s > self.window_s:
            raise ConfigError(f"pipeline config: hop_s={self.hop_s} must be <= window_s={self.window_s}")
        for key in ("window_s", "hop_s", "rate_window_s", "sperling_segment_s"):
            try:
                samples_per(getattr(self, key), self.fs_hz, key)
            except ValueError as exc:
                raise ConfigError(f"pipeline config: {exc}") from None
        if not isinstance(self.percentile_rule, str) or self.percentile_rule not in PERCENTILE_RULES:
            raise ConfigError(f"pipeline config: percentile_rule={self.percentile_rule!r} not one of {PERCENTILE_RULES}")
        for key in ("gravity_removal", "iso2631", "sperling"):
            if not isinstance(getattr(self, key), bool):
                raise ConfigError(f"pipeline config: {key}={getattr(self, key)!r} must be true or false")
        if not isinstance(self.weightings, Mapping):
            raise ConfigError(f"pipeline config: weightings={self.weightings!r} must map kind ({', '.join(KINDS)}) "
                              "-> [wx, wy, wz]")
        for kind, w in self.weightings.items():
            if kind not in KINDS:
                raise ConfigError(f"pipeline config: weightings key {kind!r} not one of {KINDS}")
            if isinstance(w, str) or not isinstance(w, (tuple, list)) or len(w) != 3:
                raise ConfigError(f"pipeline config: weightings.{kind} must list 3 weightings (x, y, z), got {w!r}")
            for name in w:
                try:
                    design_sos(name, self.fs_hz)
                except Exception as exc:  # noqa: BLE001 - report the weighting module's reason
                    raise ConfigError(f"pipeline config: weightings.{kind}: {name!r} not designable at "
                                      f"fs_hz={self.fs_hz}: {exc}") from None
        if not isinstance(self.events, tuple) or not all(isinstance(r, EventRule) for r in self.events):
            raise ConfigError(f"pipeline config: events={self.events!r} must be a tuple of EventRule")
        for i, r in enumerate(self.events):
            where = f"events[{i}]"
            for key, allowed in (("axis", AXES), ("kind", KINDS), ("polarity", ("both", "positive", "negative"))):
                if not isinstance(getattr(r, key), str) or getattr(r, key) not in allowed:
                    raise ConfigError(f"pipeline config: {where}.{key}={getattr(r, key)!r} not one of "
                                      f"{', '.join(allowed)}")
            _check_number(f"{where}.threshold_mps2", r.threshold_mps2, self._THRESHOLD_RANGE)
            _check_number(f"{where}.hysteresis", r.hysteresis, self._HYSTERESIS_RANGE)
            if r.source != "raw":
                w = self.weightings.get(r.kind, DEFAULT_WEIGHTINGS[r.kind])
                if r.source != w[AXES.index(r.axis)]:
                    raise ConfigError(f"pipeline config: {where}.source={r.source!r}: allowed 'raw' or the "
                                      f"{r.kind} {r.axis} weighting {w[AXES.index(r.axis)]!r}")
        if not isinstance(self.event_levels_mps2, tuple):
            raise ConfigError(f"pipeline config: event_levels_mps2={self.event_levels_mps2!r} must be a list of "
                              f"numbers in {_range_text(self._EVENT_LEVEL_RANGE)} m/s²")
        for i, v in enumerate(self.event_levels_mps2):
            _check_number(f"event_levels_mps2[{i}]", v, self._EVENT_LEVEL_RANGE)
        if not isinstance(self.pde, PdeConstants):
            raise ConfigError(f"pipeline config: pde={self.pde!r} must be a mapping with keys in {sorted(self._PDE_RANGES)}")
        for key, rng in self._PDE_RANGES.items():
            _check_number(f"pde.{key}", getattr(self.pde, key), rng)
        if self.saturation_mps2 is not None:
            _check_number("saturation_mps2", self.saturation_mps2, self._SATURATION_RANGE, or_null=True)
        if not isinstance(self.iso_k, tuple) or len(self.iso_k) != 3:
            raise ConfigError(f"pipeline config: iso_k={self.iso_k!r} must be 3 factors in "
                              f"{_range_text(self._ISO_K_RANGE)}")
        for i, v in enumerate(self.iso_k):
            _check_number(f"iso_k[{i}]", v, self._ISO_K_RANGE)
        try:
            SampleCheckConfig(self.fs_hz, self.gap_factor, self.jitter_tol, self.rate_tol,
                              samples_per(self.rate_window_s, self.fs_hz, "rate_window_s"), self.settle_s,
                              self.saturation_mps2)
        except ValueError as exc:
            raise ConfigError(f"pipeline config: {exc}") from None

    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None) -> PipelineConfig:
        """Build from a plain mapping (e.g. YAML). Unknown keys and bad values raise ConfigError naming
        the key and the allowed range or type (NaN and ±Inf are refused everywhere)."""
        if d is not None and not isinstance(d, Mapping):
            raise ConfigError(f"pipeline config: must be a mapping of keys to values, got {type(d).__name__}")
        d = dict(d or {})
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(d) - names)
        if unknown:
            raise ConfigError(f"pipeline config: unknown key(s) {unknown}; allowed: {sorted(names)}")
        kw: dict[str, Any] = {}
        for k, v in d.items():
            if k == "weightings":
                if not isinstance(v, Mapping):
                    raise ConfigError("pipeline config: weightings must map kind -> [wx, wy, wz]")
                merged = dict(DEFAULT_WEIGHTINGS)
                for kk, vv in v.items():
                    if isinstance(vv, str) or not isinstance(vv, (list, tuple)):
                        raise ConfigError(f"pipeline config: weightings.{kk} must list 3 weightings (x, y, z), "
                                          f"got {vv!r}")
                    merged[str(kk)] = tuple(vv)
                kw[k] = merged
            elif k == "events":
                if v is None:
                    v = []
                if isinstance(v, (str, Mapping)) or not isinstance(v, (list, tuple)):
                    raise ConfigError(f"pipeline config: events={v!r} must be a list of event rules")
                rules = []
                allowed = {f.name for f in fields(EventRule)}
                for i, r in enumerate(v):
                    if not isinstance(r, Mapping) or set(r) - allowed:
                        raise ConfigError(f"pipeline config: events[{i}] must be a mapping with keys in {sorted(allowed)}")
                    rr = dict(r)
                    for key in ("threshold_mps2", "hysteresis"):
                        if key in rr:
                            rng = cls._THRESHOLD_RANGE if key == "threshold_mps2" else cls._HYSTERESIS_RANGE
                            rr[key] = float(_check_number(f"events[{i}].{key}", rr[key], rng))
                    for key in ("axis", "source", "polarity", "kind"):
                        if key in rr and not isinstance(rr[key], str):
                            raise ConfigError(f"pipeline config: events[{i}].{key}={rr[key]!r} must be a string")
                    rules.append(EventRule(**rr))
                kw[k] = tuple(rules)
            elif k == "pde":
                if not isinstance(v, Mapping) or set(v) - set(cls._PDE_RANGES):
                    raise ConfigError(f"pipeline config: pde must be a mapping with keys in {sorted(cls._PDE_RANGES)}")
                kw[k] = replace(PDE_DEFAULT, **{str(kk): float(_check_number(f"pde.{kk}", vv, cls._PDE_RANGES[kk]))
                                                for kk, vv in v.items()})
            elif k in ("event_levels_mps2", "iso_k"):
                rng = cls._EVENT_LEVEL_RANGE if k == "event_levels_mps2" else cls._ISO_K_RANGE
                if isinstance(v, (str, Mapping)) or not isinstance(v, (list, tuple)):
                    raise ConfigError(f"pipeline config: {k}={v!r} must be a list of numbers in {_range_text(rng)}")
                kw[k] = tuple(float(_check_number(f"{k}[{i}]", x, rng)) for i, x in enumerate(v))
            elif k in ("gravity_removal", "iso2631", "sperling"):
                if not isinstance(v, bool):
                    raise ConfigError(f"pipeline config: {k}={v!r} must be true or false")
                kw[k] = v
            elif k == "percentile_rule":
                if not isinstance(v, str):
                    raise ConfigError(f"pipeline config: percentile_rule={v!r} must be one of {PERCENTILE_RULES}")
                kw[k] = v
            elif k == "saturation_mps2":
                kw[k] = None if v is None else float(_check_number(k, v, cls._SATURATION_RANGE, or_null=True))
            elif k == "block_windows":
                kw[k] = int(_check_number(k, v, cls._RANGES[k], integer=True))
            else:
                kw[k] = float(_check_number(k, v, cls._RANGES[k]))
        return cls(**kw)

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping (round-trips through :meth:`from_dict`)."""
        d = asdict(self)
        d["weightings"] = {k: list(v) for k, v in self.weightings.items()}
        d["events"] = [asdict(r) for r in self.events]
        return d


# ----------------------------------------------------------------------------- outputs
@dataclass(frozen=True)
class ComfortWindow:
    """EN 12299 continuous comfort C_C over one 5 s window of the floor channel (weighted RMS, m/s²).

    ``comfort_class`` is the C_C class of the largest of the three axes."""

    position: str
    kind: str
    index: int
    t_start_ns: int
    t_end_ns: int
    cc_x: float
    cc_y: float
    cc_z: float
    valid: bool
    reasons: tuple[str, ...]
    comfort_class: str


@dataclass(frozen=True, eq=False)
class ComfortWindows:
    """A run of C_C windows of one channel in columns (``ComfortPipeline(window_columns=True)``, the
    offline analyser's form): window ``i`` is ``windows()[i]``, the ComfortWindow the pipeline gives
    otherwise, with the same values. ``cc_mps2`` (k, 3) x, y, z; ``reasons`` and ``comfort_class``
    one entry per window."""

    position: str
    kind: str
    index: npt.NDArray[np.int64]
    t_start_ns: npt.NDArray[np.int64]
    t_end_ns: npt.NDArray[np.int64]
    cc_mps2: npt.NDArray[np.float64]
    valid: npt.NDArray[np.bool_]
    reasons: tuple[tuple[str, ...], ...]
    comfort_class: tuple[str, ...]

    def __len__(self) -> int:
        return int(self.index.shape[0])

    def windows(self) -> list[ComfortWindow]:
        """The windows as ComfortWindow objects."""
        cc = self.cc_mps2.tolist()
        return [ComfortWindow(self.position, self.kind, i, a, b, c[0], c[1], c[2], v, r, k) for i, a, b, c, v, r, k in
                zip(self.index.tolist(), self.t_start_ns.tolist(), self.t_end_ns.tolist(), cc, self.valid.tolist(),
                    self.reasons, self.comfort_class, strict=True)]


@dataclass(frozen=True)
class NmvBlock:
    """EN 12299 mean comfort of one block (60 non-overlapping 5 s windows) at the floor."""

    position: str
    index: int
    t_start_ns: int
    t_end_ns: int
    a95_x: float
    a95_y: float
    a95_z: float
    n_mv: float
    valid: bool
    comfort_class: str
    n_vd: float
    a50_x: float
    a50_y: float
    a50_z: float
    reasons: tuple[str, ...]


@dataclass(frozen=True)
class NvaBlock:
    """EN 12299 complete method, seated N_VA of one block (needs P, A and D channels)."""

    position: str
    index: int
    t_start_ns: int
    t_end_ns: int
    a_zp95: float
    a_ya95: float
    a_za95: float
    a_xd95: float
    n_va: float
    valid: bool
    comfort_class: str
    reasons: tuple[str, ...]


@dataclass(frozen=True)
class QualityIssue:
    """Bad samples in one segment (gcd(window, hop) samples, 1 s by default) of one channel."""

    position: str
    kind: str
    t_start_ns: int
    t_end_ns: int
    reasons: tuple[str, ...]
    n_samples: int


Output = ComfortWindow | ComfortWindows | NmvBlock | NvaBlock | DiscreteEvent | QualityIssue


@dataclass(frozen=True)
class PositionSummary:
    """Whole-run results of one position (floor channel unless stated)."""

    position: str
    n_samples: dict[str, int]
    duration_s: float
    valid_window_fraction: float
    n_mv_run: float
    n_mv_class: str
    a95_run: tuple[float, float, float]
    a50_run: tuple[float, float, float]
    n_vd_run: float
    n_va_run: float | None
    n_mv_blocks: list[float]
    n_mv_blocks_valid: list[bool]
    n_mv_block_max: float | None
    cc_max: tuple[float, float, float]
    iso2631: dict[str, dict[str, float]]
    a_v: float
    reaction: list[str]
    wz_vertical: float | None
    wz_lateral: float | None
    events: list[EventSummary]
    quality_samples: dict[str, int]
    t_min_ns: int | None = None
    """Earliest sample stamp of the floor channel (ns)."""
    t_max_ns: int | None = None
    """Latest sample stamp of the floor channel (ns). ``duration_s`` is the covered time: the sum of
    the sample intervals that are not time faults (gaps, backwards steps), never negative; for a
    clean stream it equals last stamp - first stamp."""


@dataclass(frozen=True)
class RunSummary:
    """Whole-run results of every position."""

    positions: dict[str, PositionSummary]
    weighting_source: str
    config: dict[str, Any]


# ----------------------------------------------------------------------------- internals
_RANK = {QualityIssue: 0, ComfortWindow: 1, NmvBlock: 2, DiscreteEvent: 3}
_CUT_BITS = np.uint32(Flag.GAP | Flag.BACKWARDS)  # time faults: segments, windows, event runs cut there
_NO_CUTS = np.zeros(0, np.int64)


class _Odometry:
    """Chainage track (t_ns, chainage_m) for interpolation at event times."""

    def __init__(self) -> None:
        self.t = np.zeros(0, np.int64)
        self.s = np.zeros(0)
        self.distance_m = 0.0

    def push(self, t_ns: np.ndarray, s_m: np.ndarray) -> None:
        t = np.asarray(t_ns, dtype=np.int64).ravel()
        s = np.asarray(s_m, dtype=float).ravel()
        if t.shape != s.shape:
            raise ValueError(f"odometry: t_ns ({t.shape}) and chainage_m ({s.shape}) differ in length")
        ok = np.isfinite(s)
        t, s = t[ok], s[ok]
        if not t.size:
            return
        last = self.t[-1] if self.t.size else np.iinfo(np.int64).min
        keep = t > np.maximum.accumulate(np.concatenate([[last], t[:-1]]))
        t, s = t[keep], s[keep]
        if not t.size:
            return
        prev = self.s[-1:] if self.s.size else s[:1]
        self.distance_m += float(np.sum(np.abs(np.diff(np.concatenate([prev, s])))))
        self.t = np.concatenate([self.t, t])[-4096:]
        self.s = np.concatenate([self.s, s])[-4096:]

    def at(self, t_ns: int) -> float | None:
        if not self.t.size:
            return None
        if self.t.size == 1:
            return float(self.s[0])
        if t_ns > self.t[-1]:
            t0, t1, s0, s1 = self.t[-2], self.t[-1], self.s[-2], self.s[-1]
            return float(s1 + (s1 - s0) * (t_ns - t1) / (t1 - t0))
        return float(np.interp(t_ns, self.t, self.s))


class _SperlingPsd:
    """Streaming one-sided PSD (Hann, constant detrend, non-overlapping segments aligned to the
    stream start, density scaling) of the y and z channels; flagged segments are skipped."""

    def __init__(self, fs_hz: float, seg_n: int) -> None:
        self.fs = fs_hz
        self.n = seg_n
        self.win = np.hanning(seg_n + 1)[:-1] if seg_n > 1 else np.ones(1)  # periodic Hann (= scipy)
        self.scale = 1.0 / (fs_hz * float(np.sum(self.win ** 2)))
        self.acc = np.zeros((2, seg_n // 2 + 1))
        self.count = 0
        self._bx = np.zeros((2, 0))
        self._bf = np.zeros(0, np.uint32)

    def push(self, yz: np.ndarray, flags: np.ndarray) -> None:
        bx = np.concatenate([self._bx, yz], axis=1)
        bf = np.concatenate([self._bf, flags])
        k = bf.shape[0] // self.n
        if k:
            good = np.flatnonzero(~np.any(bf[: k * self.n].reshape(k, self.n) != 0, axis=1))
            if good.size:
                # the complete unflagged segments in one compiled pass each side of the FFT; every segment
                # gets the same operations as alone and the running sum adds them one after the other,
                # so the result does not depend on how the stream was split into pushes
                seg, fin = prepare_segments(np.ascontiguousarray(bx), good.astype(np.int64) * self.n, self.n, self.win)
                self.count += add_periodograms(self.acc, np.fft.rfft(seg, axis=2), fin, self.scale, self.n)
        self._bx = bx[:, k * self.n:].copy()
        self._bf = bf[k * self.n:].copy()

    def wz(self) -> tuple[float | None, float | None]:
        if not self.count or wz_from_psd is None:
            return None, None
        f = np.fft.rfftfreq(self.n, 1.0 / self.fs)
        g = self.acc / self.count
        return float(wz_from_psd(f, g[0], "lateral")), float(wz_from_psd(f, g[1], "vertical"))


class _Gravity:
    """:class:`~comfort_nodes.quality.gravity.LowPassGravity` of one channel (x − low-pass(x), started
    at the steady state of the first sample): the same design, start state and per-sample arithmetic
    (bit-identical). Its low-pass runs in the channel's :class:`FilterRows` pass with the weightings
    (``_Channel._filter``); this holds the filter and its start."""

    def __init__(self, fs_hz: float, fc_hz: float) -> None:
        ref = LowPassGravity(fs_hz, 1, fc_hz)
        self.filter = SosFilter(ref.sos)
        self._zi_unit = np.asarray(ref._zi_unit, dtype=np.float64)  # sosfilt_zi of the design
        self.started = False

    def restart(self, x0: float) -> None:
        """Steady state of a constant input ``x0``."""
        self.filter.state = self._zi_unit * float(x0)
        self.started = True


@dataclass
class _Pending:
    rule_i: int
    peak: Peak
    release: int
    pde: tuple[float | None, float | None] | None = None
    """(P_DE, raw P_DE) evaluated by a prefetch once the window around the peak had arrived (the
    same samples the release would read), so the release at the returning push is cheaper."""


class _Channel:
    """State of one (position, kind) stream."""

    def __init__(self, cfg: PipelineConfig, position: str, kind: str, train_odo: _Odometry) -> None:
        self.cfg = cfg
        self.train_odo = train_odo
        self.position = position
        self.kind = kind
        fs = cfg.fs_hz
        self.weightings = tuple(cfg.weightings.get(kind, DEFAULT_WEIGHTINGS[kind]))
        self.filters = [SosFilter(design_sos(w, fs)) for w in self.weightings]
        self.checker = SampleChecker(SampleCheckConfig(
            fs, cfg.gap_factor, cfg.jitter_tol, cfg.rate_tol, samples_per(cfg.rate_window_s, fs, "rate_window_s"),
            cfg.settle_s, cfg.saturation_mps2))
        win_n = samples_per(cfg.window_s, fs, "window_s")
        hop_n = samples_per(cfg.hop_s, fs, "hop_s")
        g = math.gcd(win_n, hop_n)
        self.g = g
        self.segs = SegmentSums(g, 3)
        self.cc = WindowAssembler(win_n // g, hop_n // g, g, 3)
        self.nmv_win = WindowAssembler(win_n // g, win_n // g, g, 3)
        self.mean = MeanComfort(cfg.block_windows, cfg.percentile_rule)
        self.n = 0
        self.t_first: int | None = None
        self.t_last: int | None = None
        self.t_min: int | None = None
        self.t_max: int | None = None
        self.covered_ns = 0  # sum of the sample intervals that are not time faults
        # run totals over valid segments (sequential accumulation: split-invariant)
        self.tot2 = np.zeros(3)
        self.tot4 = np.zeros(3)
        self.peak = np.zeros(3)
        self.tot_n = 0
        self.cc_max = np.zeros(3)
        self.n_windows = 0
        self.n_valid_windows = 0
        self.quality = {name: 0 for name in flag_names(0xFFFF)}
        # completed blocks not yet passed to _finish (popped there), and per block N_MV + validity for
        # the summary (12 bytes-ish per 5 min: ~3.5 MB per channel for a year; kept exact)
        self.blocks: dict[int, BlockResult] = {}
        self.block_n_mv: list[float] = []
        self.block_valid: list[bool] = []
        # ISO 2631 running RMS
        self.run_lin = self.run_exp = None
        self.mtvv_lin = np.zeros(3)
        self.mtvv_exp = np.zeros(3)
        if cfg.iso2631 and LinearRunningRms is not None:
            # states of both running RMS; each block advances them in one compiled pass (running_ms_max)
            self.run_lin = LinearRunningRms(fs, 1.0)
            self.run_exp = ExponentialRunningRms(fs, 1.0)
        self.psd = _SperlingPsd(fs, samples_per(cfg.sperling_segment_s, fs, "sperling_segment_s")) \
            if cfg.sperling and kind == "P" else None
        # events
        self.rules = [(i, r) for i, r in enumerate(cfg.events) if r.kind == kind]
        self.detectors = {i: PeakDetector(r.threshold_mps2, fs, r.polarity, r.hysteresis) for i, r in self.rules}
        self.raw_axes = sorted({AXES.index(r.axis) for _, r in self.rules if r.source == "raw"})
        self.gravity = {ax: _Gravity(fs, cfg.gravity_lowpass_hz) for ax in self.raw_axes}
        # the weightings of the three axes and the gravity low-passes of the raw axes in one compiled pass
        self.rows = FilterRows([*self.filters, *(g.filter for g in self.gravity.values())])
        self.pde = PdeEvaluator(fs, cfg.pde) if self.rules else None
        self.pending: list[_Pending] = []
        self.odo = _Odometry()
        self.stats = {i: EventStatistics(r.key, tuple(cfg.event_levels_mps2)) for i, r in self.rules}
        # message holding (ComfortPipeline.push): samples not yet filtered, and the bookkeeping that
        # makes prefetching (filtering held samples early) invisible in the outputs
        self.hold_t: list[np.ndarray] = []
        self.hold_a: list[np.ndarray] = []
        self.hold_n = 0
        self.since_n = 0
        """Samples pushed since the last push that returned (held + prefetched)."""
        self.room = self.g
        """Samples that push must receive, counted from the last returning push, before it returns:
        g minus the incomplete segment's samples at that push (fixed until the next return, so
        prefetching, which fills the segment, does not move the return points)."""
        self.early: list[tuple[int, int, int, Any]] = []
        """Raw outputs of prefetches (cut segments/windows at a time fault), returned by the next return."""
        self.unreleased = False
        """Prefetched samples whose event release (``_release``) still has to run at the next return."""
        self.window_columns = False
        """C_C windows as ComfortWindows (columns) instead of ComfortWindow objects (ComfortPipeline)."""

    def take_held(self) -> tuple[np.ndarray, np.ndarray]:
        """The samples held back so far, as one block."""
        if len(self.hold_t) == 1:
            t, a = self.hold_t[0], self.hold_a[0]
        else:
            t, a = np.concatenate(self.hold_t), np.concatenate(self.hold_a)
        self.hold_t, self.hold_a, self.hold_n = [], [], 0
        return t, a

    # -- filtering with restarts after unusable runs (non-finite or saturated) and time faults
    def _filter(self, xa: np.ndarray, restart: np.ndarray, usable: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(weighted (3, n), gravity low-pass of the raw axes (len(raw_axes), n)), both in one pass of
        ``self.rows``; NaN at unusable samples, which are never fed to the filters."""
        n = xa.shape[1]
        grav = list(self.gravity.values())
        rows_in = np.concatenate([xa, xa[self.raw_axes]]) if grav else xa
        if usable.all() and not restart.any():
            for ax, g in zip(self.raw_axes, grav, strict=True):
                if not g.started and n:
                    g.restart(float(xa[ax, 0]))
            y = self.rows.process(rows_in)
            return y[:3], y[3:]
        y = np.full_like(rows_in, np.nan)
        cuts = np.flatnonzero(restart | np.diff(usable.astype(np.int8), prepend=np.int8(usable[0])).astype(bool))
        bounds = [0, *[int(c) for c in cuts if c > 0], n]
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            if b <= a or not usable[a]:
                continue
            if restart[a]:
                for i, f in enumerate(self.filters):
                    if self.cfg.gravity_removal:
                        f.reset_steady_state(xa[i, a])
                    else:
                        f.reset()
            for ax, g in zip(self.raw_axes, grav, strict=True):
                if restart[a] or not g.started:
                    g.restart(float(xa[ax, a]))
            y[:, a:b] = self.rows.process(rows_in[:, a:b])
        return y[:3], y[3:]

    def push(self, t: np.ndarray, acc: np.ndarray, release: bool = True) -> list[tuple[int, int, int, Any]]:
        """Process a block; ``release=False`` (prefetch) leaves pending events unreleased: the next
        call with ``release=True`` (or :meth:`release_now`) releases them with the same sample count
        as one call over both blocks would."""
        n = t.shape[0]
        out: list[tuple[int, int, int, Any]] = []
        if n == 0:
            return out
        i0 = self.n
        xa = np.ascontiguousarray(acc.T)
        chk = self.checker.check(t, xa, channel_major=True)
        flags = chk.flags
        if flags.any():
            for bit in Flag:
                c = int(np.count_nonzero(flags & np.uint32(bit)))
                if c:
                    self.quality[flag_names(int(bit))[0]] += c
        yw, low = self._filter(xa, chk.restart, chk.usable)
        # time faults (backwards step, gap) cut segments, windows and event runs
        cuts = np.flatnonzero(flags & _CUT_BITS) if flags.any() else _NO_CUTS
        a = 0
        for c in cuts.tolist():
            if c > a:
                self._segments(self.segs.push(yw[:, a:c], flags[a:c], t[a:c]), out)
            self._segments(self.segs.cut(i0 + c), out, (int(flags[c]) & int(_CUT_BITS), i0 + c))
            a = c
        self._segments(self.segs.push(yw[:, a:] if a else yw, flags[a:], t[a:]), out)
        # ISO 2631 running RMS (NaN fed as 0, the max taken over unflagged samples only)
        if self.run_lin is not None and self.run_exp is not None:
            clean = bool(chk.usable.all()) and not flags.any()
            # running mean squares in one compiled pass; MTVV = sqrt(max ms) == max(sqrt ms) exactly (sqrt
            # monotone, correctly rounded; NaN propagates alike), one square root per axis
            got = running_ms_max(self.run_lin, self.run_exp, yw, None if clean else flags == 0)
            if got is not None:
                np.maximum(self.mtvv_lin, np.sqrt(got[0]), out=self.mtvv_lin)
                np.maximum(self.mtvv_exp, np.sqrt(got[1]), out=self.mtvv_exp)
        if self.psd is not None:
            self.psd.push(xa[1:], flags)
        if self.rules:
            self._events(t, xa, yw, low, chk.usable, i0, cuts, out, release)
        self.n += n
        prev = int(t[0]) if self.t_last is None else self.t_last
        span = int(t[-1]) - prev
        if cuts.size:  # stamps within an epoch never decrease: min/max are needed only across cuts
            tp = np.concatenate([np.array([prev], np.int64), t[:-1]])
            span -= int(np.sum(t[cuts] - tp[cuts]))
            lo, hi = int(t.min()), int(t.max())
        else:
            lo, hi = int(t[0]), int(t[-1])
        self.covered_ns += span
        if self.t_first is None:
            self.t_first = int(t[0])
        self.t_min = lo if self.t_min is None else min(self.t_min, lo)
        self.t_max = hi if self.t_max is None else max(self.t_max, hi)
        self.t_last = int(t[-1])
        return out

    def _segments(self, segs: Segments, out: list[tuple[int, int, int, Any]],
                  cut: tuple[int, int] | None = None) -> None:
        """Totals, issues, windows and blocks of completed segments; ``cut`` = (reason bits, global
        index of the sample after the time fault) when ``segs`` is the short segment closed by it."""
        if cut is not None:
            self._assembled(self.cc.cut(segs, cut[0], cut[1], self.segs.next_index),
                            self.nmv_win.cut(segs, cut[0], cut[1], self.segs.next_index), out)
        if not len(segs):
            return
        ok = segs.flags == 0
        if ok.any():
            # sequential (cumsum) accumulation: the same additions in the same order for any split
            self.tot2 = np.cumsum(np.vstack([self.tot2, segs.sum2[ok]]), axis=0)[-1]
            self.tot4 = np.cumsum(np.vstack([self.tot4, segs.sum4[ok]]), axis=0)[-1]
            self.peak = np.maximum(self.peak, segs.peak[ok].max(axis=0))
            self.tot_n += int(segs.n[ok].sum())
        for j in np.flatnonzero(~ok):
            iss = QualityIssue(self.position, self.kind, int(segs.t_first[j]), int(segs.t_last[j]),
                               flag_names(int(segs.flags[j])), int(segs.bad[j]))
            out.append((int(segs.key[j]), 0, 0, iss))
        if cut is None:
            self._assembled(self.cc.push(segs), self.nmv_win.push(segs), out)

    def _assembled(self, w: WindowBatch, nmv_w: WindowBatch, out: list[tuple[int, int, int, Any]]) -> None:
        if self.kind == "P":  # EN 12299 C_C is a floor quantity; A and D feed N_VA only
            self._windows(w, out)
        blocks = self.mean.push(nmv_w)
        for b in blocks:
            self.blocks[b.index] = b
            self.block_n_mv.append(n_mv(*b.a95))
            self.block_valid.append(b.valid)
            if self.kind == "P":
                out.append((b.key, 2, 0, self._nmv_block(b)))
            else:
                out.append((b.key, 2, 0, b))  # internal, for N_VA

    def _windows(self, w: WindowBatch, out: list[tuple[int, int, int, Any]]) -> None:
        if not len(w):
            return
        valid = w.valid
        self.n_windows += len(w)
        self.n_valid_windows += int(valid.sum())
        if valid.any():
            self.cc_max = np.maximum(self.cc_max, w.rms[valid].max(axis=0))
        fl = w.flags.tolist()
        vl = valid.tolist()
        pos, kind = self.position, self.kind
        reasons = [flag_names(f) if f else (() if v else ("nonfinite",)) for f, v in zip(fl, vl, strict=True)]
        if not np.any(valid & ~np.isfinite(w.rms).all(axis=1)):  # max of finite values: np.max == max
            classes = comfort_classes_cc(np.where(valid, w.rms.max(axis=1), np.nan))
        else:
            classes = [comfort_class_cc(max(r)) if v else "invalid" for r, v in zip(w.rms.tolist(), vl, strict=True)]
        if self.window_columns:  # one output for the run, at its first window's place
            out.append((int(w.key[0]), 1, 0, ComfortWindows(pos, kind, w.index, w.t_start_ns, w.t_end_ns, w.rms, valid,
                                                            tuple(reasons), tuple(classes))))
            return
        rms = w.rms.tolist()
        idx = w.index.tolist()
        t0 = w.t_start_ns.tolist()
        t1 = w.t_end_ns.tolist()
        emit = w.key.tolist()
        for k in range(len(w)):
            r = rms[k]
            out.append((emit[k], 1, 0, ComfortWindow(pos, kind, idx[k], t0[k], t1[k], r[0], r[1], r[2], vl[k],
                                                     reasons[k], classes[k])))

    def _nmv_block(self, b: BlockResult) -> NmvBlock:
        nm = n_mv(*b.a95)
        nd = n_vd(b.a50[0], b.a50[1], b.a50[2], b.a95[1])
        return NmvBlock(self.position, b.index, b.t_start_ns, b.t_end_ns, b.a95[0], b.a95[1], b.a95[2], nm,
                        b.valid, comfort_class_n(nm) if b.valid else "invalid", nd, b.a50[0], b.a50[1], b.a50[2],
                        flag_names(b.flags))

    def _events(self, t: np.ndarray, xa: np.ndarray, yw: np.ndarray, low: np.ndarray, usable: np.ndarray,
                i0: int, cuts: np.ndarray, out: list[tuple[int, int, int, Any]], release: bool = True) -> None:
        assert self.pde is not None
        # gravity-removed unweighted acceleration per raw axis: x - its low-pass (NaN where unusable)
        raw = {ax: xa[ax] - low[j] for j, ax in enumerate(self.raw_axes)}
        self.pde.push(xa[1] if usable.all() else np.where(usable, xa[1], np.nan))
        for i, r in self.rules:
            ax = AXES.index(r.axis)
            sig = raw[ax] if r.source == "raw" else yw[ax]
            det = self.detectors[i]
            if cuts.size:  # a run never spans a time fault: it is closed at the fault
                peaks: list[Peak] = []
                a = 0
                for c in cuts.tolist():
                    if c > a:
                        peaks += det.push(t[a:c], sig[a:c])
                    peaks += det.flush()
                    a = c
                peaks += det.push(t[a:], sig[a:])
            else:
                peaks = det.push(t, sig)
            for p in peaks:
                rel = max(p.i_close, self.pde.release_index(p.i_peak)) if r.axis == "y" else p.i_close
                self.pending.append(_Pending(i, p, rel))
        if release:
            self._release(i0 + t.shape[0], out)
        else:  # prefetch: evaluate now what the returning push's release needs (its window is in)
            n_seen = i0 + t.shape[0]
            for pe in self.pending:
                if pe.pde is None and pe.release < n_seen and self.cfg.events[pe.rule_i].axis == "y":
                    pe.pde = self.pde.evaluate(pe.peak.i_peak)

    def release_now(self, out: list[tuple[int, int, int, Any]]) -> None:
        """The event release that the last (prefetching) push skipped, at the samples seen so far."""
        if self.pde is not None:
            self._release(self.n, out)

    def prefetch(self) -> int:
        """Filter the held samples now (outputs kept for the next return); number of samples."""
        n = self.hold_n
        if n:
            self.early += self.push(*self.take_held(), release=False)
            self.unreleased = True
        return n

    def complete(self) -> list[tuple[int, int, int, Any]]:
        """Everything a return of ComfortPipeline.push delivers: the prefetched outputs, the held
        samples processed, the skipped event release; then the next return point is fixed."""
        raw, self.early = self.early, []
        if self.hold_n:
            raw += self.push(*self.take_held())
        elif self.unreleased:
            self.release_now(raw)
        self.unreleased = False
        self.since_n = 0
        self.room = self.g - self.segs.pending_samples
        return raw

    def _release(self, n_seen: int, out: list[tuple[int, int, int, Any]], final: bool = False) -> None:
        assert self.pde is not None
        keep: list[_Pending] = []
        for pe in self.pending:
            if pe.release < n_seen or final:
                r = self.cfg.events[pe.rule_i]
                p = pe.peak
                if r.axis != "y":
                    pde, pde_raw = None, None
                else:
                    pde, pde_raw = pe.pde if pe.pde is not None else self.pde.evaluate(p.i_peak)
                odo = self.odo if self.odo.t.size else self.train_odo
                ev = DiscreteEvent(self.position, self.kind, r.axis, r.source, r.threshold_mps2, p.polarity,
                                   p.t_peak_ns, p.t_start_ns, p.t_end_ns, p.n_samples / self.cfg.fs_hz, p.value,
                                   odo.at(p.t_peak_ns), pde, pde_raw, p.i_peak)
                self.stats[pe.rule_i].add(ev)
                out.append((pe.release, 3, pe.rule_i * 2 + (p.polarity < 0), ev))
            else:
                keep.append(pe)
        self.pending = keep
        oldest = [pe.peak.i_peak for pe in self.pending]
        oldest += [i for d in self.detectors.values() if (i := d.oldest_open_index()) is not None]
        self.pde.trim(min(oldest) if oldest else n_seen)

    def flush(self) -> list[tuple[int, int, int, Any]]:
        out: list[tuple[int, int, int, Any]] = []
        if self.pde is None:
            return out
        for i, _ in self.rules:
            for p in self.detectors[i].flush():
                self.pending.append(_Pending(i, p, max(p.i_close, self.n)))
        self._release(self.n, out, final=True)
        return out


# ----------------------------------------------------------------------------- the pipeline
class ComfortPipeline:
    """EN 12299 / ISO 2631 comfort core: push samples per (position, kind), get outputs.

    >>> pipe = ComfortPipeline(PipelineConfig(fs_hz=200.0))
    >>> outs = pipe.push("centre", t_ns, acc_mps2)          # doctest: +SKIP
    >>> s = pipe.summary()                                    # doctest: +SKIP
    """

    def __init__(self, config: PipelineConfig | None = None, window_columns: bool = False) -> None:
        """``window_columns``: C_C windows come as one :class:`ComfortWindows` per run of windows
        completed together (columns: the offline analyser's form, no object per window) instead of
        one :class:`ComfortWindow` each; the same values."""
        self.config = config or PipelineConfig()
        self.window_columns = window_columns
        self._ch: dict[tuple[str, str], _Channel] = {}
        self._odo = _Odometry()
        self._nva_parts: dict[tuple[str, int], dict[str, BlockResult]] = {}

    def channel_keys(self) -> list[tuple[str, str]]:
        """(position, kind) of every stream seen."""
        return list(self._ch)

    def push_odometry(self, t_ns: ArrayLike, chainage_m: ArrayLike) -> None:
        """Train chainage (m) at times t_ns, used to place discrete events and count events per km."""
        self._odo.push(np.atleast_1d(np.asarray(t_ns)), np.atleast_1d(np.asarray(chainage_m)))

    def push(self, position: str, t_ns: ArrayLike, acc_mps2: ArrayLike, kind: str = "P",
             chainage_m: ArrayLike | None = None, hold: bool = True) -> list[Output]:
        """Add samples of one IMU channel; return the outputs they complete, in a fixed order.

        ``t_ns`` (n,) int nanoseconds; ``acc_mps2`` (n, 3) x, y, z specific force in m/s² (gravity
        included, REP 145); ``kind`` "P" floor, "A" seat pan, "D" backrest; optional per-sample
        ``chainage_m`` (n,) for this position (else the train odometry is used).

        Samples that do not complete the current segment are held (the call costs a list append).
        ``hold=False`` filters them at once instead (:meth:`prefetch`), so that the push completing
        the segment has only its own samples left to filter; that changes neither the outputs nor
        which push returns them.
        """
        if kind not in KINDS:
            raise ValueError(f"push({position!r}): kind={kind!r} not one of {KINDS}")
        t = np.asarray(t_ns)
        if t.ndim != 1 or not np.issubdtype(t.dtype, np.integer):
            raise ValueError(f"push({position!r}, kind={kind!r}): t_ns must be a 1-D integer array "
                             f"(nanoseconds), got dtype {t.dtype} shape {t.shape}")
        t = t.astype(np.int64, copy=False)
        acc = np.asarray(acc_mps2, dtype=np.float64)
        if acc.ndim != 2 or acc.shape != (t.shape[0], 3):
            raise ValueError(f"push({position!r}, kind={kind!r}): acc_mps2 must have shape (n, 3) with n = "
                             f"len(t_ns) = {t.shape[0]}, got {acc.shape}")
        key = (position, kind)
        ch = self._ch.get(key)
        if ch is None:
            ch = self._ch[key] = _Channel(self.config, position, kind, self._odo)
            ch.window_columns = self.window_columns
        if chainage_m is not None:
            ch.odo.push(t, np.asarray(chainage_m))
        # Small messages are held until they complete the current segment: every output (window,
        # block, issue) completes on a segment boundary, so nothing is published later, and the
        # per-message cost drops to a list append. (Events are released at the next boundary.)
        # (The return points are counted from the last return, ``room``: prefetching fills the
        # segment early but moves no return point, so the outputs of each push stay the same.)
        ch.hold_t.append(t)
        ch.hold_a.append(acc)
        ch.hold_n += t.shape[0]
        ch.since_n += t.shape[0]
        if ch.since_n < ch.room:
            if not hold:
                ch.prefetch()
            return []
        return self._finish(ch, ch.complete())

    def prefetch(self, position: str | None = None, kind: str | None = None) -> int:
        """Filter the samples held for ``position``/``kind`` (every channel when None) now, e.g. while
        the caller is idle between message bursts; returns the number of samples filtered.

        Weighting, checks, segment sums, running RMS, PSD and event detection are split-invariant
        (module docstring), so filtering held samples early gives bit-identical values; what they
        complete (outputs at a time fault inside them) and the release of discrete events wait for
        the push that would have returned them without the prefetch, so the outputs of every push,
        their order and :meth:`flush` are unchanged. Only a :meth:`summary` taken between a prefetch
        and that push already counts the prefetched samples (run totals, MTVV, sample counts).
        """
        n = 0
        for (pos, k), ch in self._ch.items():
            if (position is None or pos == position) and (kind is None or k == kind):
                n += ch.prefetch()
        return n

    def held_samples(self, position: str, kind: str = "P") -> int:
        """Samples of a channel held back, not yet filtered (0 for an unknown channel)."""
        ch = self._ch.get((position, kind))
        return ch.hold_n if ch is not None else 0

    def flush(self) -> list[Output]:
        """End of data: close discrete events still open (partial windows are not emitted)."""
        out: list[Output] = []
        for ch in self._ch.values():
            out.extend(self._finish(ch, ch.complete() + ch.flush()))
        return out

    def _finish(self, ch: _Channel, raw: list[tuple[int, int, int, Any]]) -> list[Output]:
        raw.sort(key=operator.itemgetter(0, 1, 2))  # stable, the same key tuples
        out: list[Output] = []
        for _, _, _, o in raw:
            if isinstance(o, BlockResult):  # seat-pan / backrest block: only feeds N_VA
                self._nva_collect(ch, ch.blocks.pop(o.index), out)
            elif isinstance(o, NmvBlock):
                out.append(o)
                self._nva_collect(ch, ch.blocks.pop(o.index), out)
            else:
                out.append(o)
        return out

    def _nva_collect(self, ch: _Channel, b: BlockResult, out: list[Output]) -> None:
        parts = self._nva_parts.setdefault((ch.position, b.index), {})
        parts[ch.kind] = b
        # bounded: a block whose P, A, D parts did not all arrive within NVA_MAX_LAG_BLOCKS blocks
        # of one stream (e.g. a position with a floor sensor only) is dropped (no N_VA for it)
        self._nva_parts.pop((ch.position, b.index - NVA_MAX_LAG_BLOCKS), None)
        if len(parts) < 3:
            return
        p, a, d = parts["P"], parts["A"], parts["D"]
        del self._nva_parts[(ch.position, b.index)]
        nv = n_va(p.a95[2], a.a95[1], a.a95[2], d.a95[0])
        flags = p.flags | a.flags | d.flags
        reasons = list(flag_names(flags))
        if max(abs(p.t_start_ns - a.t_start_ns), abs(p.t_start_ns - d.t_start_ns)) > self.config.hop_s * 1e9:
            reasons.append("unsynchronised_channels")
        valid = not reasons
        blk = NvaBlock(ch.position, b.index, p.t_start_ns, p.t_end_ns, p.a95[2], a.a95[1], a.a95[2], d.a95[0],
                       nv, valid, comfort_class_n(nv) if valid else "invalid", tuple(reasons))
        out.append(blk)

    # ------------------------------------------------------------------ summary
    def summary(self) -> RunSummary:
        """Whole-run results per position (floor channel P; N_VA when A and D exist)."""
        res: dict[str, PositionSummary] = {}
        for position in sorted({p for p, _ in self._ch}):
            p = self._ch.get((position, "P"))
            if p is None:
                continue
            res[position] = self._position_summary(position, p)
        return RunSummary(res, WEIGHTING_SOURCE, self.config.to_dict())

    def _position_summary(self, position: str, p: _Channel) -> PositionSummary:
        cfg = self.config
        a95, a50, n_ok, n_all = p.mean.run_percentiles()
        nm = n_mv(*a95) if n_ok else math.nan
        nd = n_vd(a50[0], a50[1], a50[2], a95[1]) if n_ok else math.nan
        nva = None
        a, d = self._ch.get((position, "A")), self._ch.get((position, "D"))
        if a is not None and d is not None:
            a95a, _, ka, _ = a.mean.run_percentiles()
            a95d, _, kd, _ = d.mean.run_percentiles()
            if n_ok and ka and kd:
                nva = n_va(a95[2], a95a[1], a95a[2], a95d[0])
        iso: dict[str, dict[str, float]] = {}
        aw = np.sqrt(p.tot2 / p.tot_n) if p.tot_n else np.full(3, math.nan)
        vdv = (p.tot4 / cfg.fs_hz) ** 0.25
        for i, ax in enumerate(AXES):
            e = {"weighting": p.weightings[i], "a_w": float(aw[i]), "vdv": float(vdv[i]), "peak": float(p.peak[i]),
                 "crest": float(p.peak[i] / aw[i]) if aw[i] > 0 else math.nan}
            if p.run_lin is not None:
                e["mtvv_linear"] = float(p.mtvv_lin[i])
                e["mtvv_exponential"] = float(p.mtvv_exp[i])
            iso[ax] = e  # type: ignore[assignment]
        a_v = float(math.sqrt(sum((k * float(v)) ** 2 for k, v in zip(cfg.iso_k, aw, strict=True))))
        reaction = list(reaction_labels(a_v)) if reaction_labels is not None and math.isfinite(a_v) else []
        wz_y, wz_z = p.psd.wz() if p.psd is not None else (None, None)
        bvals = list(p.block_n_mv)
        bvalid = list(p.block_valid)
        vb = [v for v, ok in zip(bvals, bvalid, strict=True) if ok]
        events = []
        for i, st in p.stats.items():
            st.distance_m = 0.0
            st.add_distance((p.odo if p.odo.t.size else self._odo).distance_m)
            if p.t_first is not None and p.t_last is not None:
                st.t_first_ns, st.t_last_ns = p.t_min, p.t_max
                st.covered_ns = p.covered_ns
            del i
            events.append(st.summary())
        dur = p.covered_ns / 1e9
        return PositionSummary(
            position, {k: c.n for (pos, k), c in self._ch.items() if pos == position}, dur,
            p.n_valid_windows / p.n_windows if p.n_windows else 0.0, float(nm),
            comfort_class_n(nm), (float(a95[0]), float(a95[1]), float(a95[2])),
            (float(a50[0]), float(a50[1]), float(a50[2])), float(nd), nva, bvals, bvalid,
            max(vb) if vb else None, (float(p.cc_max[0]), float(p.cc_max[1]), float(p.cc_max[2])), iso, a_v,
            reaction, wz_z, wz_y, events, {k: v for k, v in p.quality.items() if v}, p.t_min, p.t_max,
        )
