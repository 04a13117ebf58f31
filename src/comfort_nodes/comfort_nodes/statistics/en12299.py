"""EN 12299 ride comfort: mean comfort N_MV (standard method), N_VA / N_VD (complete methods),
P_DE (discrete events), P_CT (curve transitions) and the comfort classes.

Formulas (``/work/shared/reference/weightings.md``; N_MV also seed 004 eq. 3.18):

- N_MV = 6·√(a_XP95(Wd)² + a_YP95(Wd)² + a_ZP95(Wb)²), each a_95 the 95th percentile of 60
  consecutive, non-overlapping 5 s RMS values at the floor (one 5-minute block).
- N_VA (seated) = 4·a_ZP95(Wb) + 2·√(a_YA95(Wd)² + a_ZA95(Wb)²) + 4·a_XD95(Wc)
  (P floor, A seat pan, D backrest).
- N_VD (standing) = 3·√(16·a_XP50(Wd)² + 4·a_YP50(Wd)² + a_ZP50(Wb)²) + 5·a_YP95(Wd) (floor only).
- P_DE = a·ÿ_pp + b·|ÿ_m| − c (%), a, b, c = 16.62, 27.01, 37.0: **unverified** constants,
  windows and filters; configurable through :class:`PdeConstants`; negative results are
  clipped to 0 (a percentage of passengers), the raw value is kept too.
- P_CT = max(A·ÿ_m + B·y⃛_m − C, 0) + D·φ̇_m^E (%), standing A..E = 28.54, 20.69, 11.1, 0.185,
  2.283; seated 8.97, 9.68, 5.9, 0.120, 1.626: **unverified**; configurable (:class:`PctConstants`).

The percentile rule is :mod:`comfort_nodes.statistics.percentile` (default numpy 'linear';
**unverified** against the standard's text).

Comfort scales: N < 1.5 very comfortable, 1.5-2.5 comfortable, 2.5-3.5 medium, 3.5-4.5
uncomfortable, >= 4.5 very uncomfortable (seed 004 Table 2.1 prints "3.5 <= W_z < 4.4" and
"W_z > 4.5", a typo gap; the weightings.md bounds are used). C_C: < 0.2 very comfortable,
0.2-0.3 comfortable, 0.3-0.4 medium, >= 0.4 less comfortable (m/s²).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .percentile import LogHistogram, percentile
from .window_rms import WindowBatch

__all__ = [
    "N_CLASSES", "CC_CLASSES", "comfort_class_n", "comfort_class_cc", "comfort_classes_cc", "n_mv", "n_va", "n_vd",
    "PdeConstants", "PctConstants", "PDE_DEFAULT", "PCT_STANDING", "PCT_SEATED", "p_de", "p_ct",
    "BlockResult", "MeanComfort", "RUN_EXACT_CAP_WINDOWS", "RUN_HIST_RANGE_MPS2",
]

N_CLASSES: tuple[tuple[float, str], ...] = (
    (1.5, "very comfortable"), (2.5, "comfortable"), (3.5, "medium"), (4.5, "uncomfortable"),
    (math.inf, "very uncomfortable"),
)
"""EN 12299 mean comfort scale: (upper bound exclusive, class)."""

CC_CLASSES: tuple[tuple[float, str], ...] = (
    (0.2, "very comfortable"), (0.3, "comfortable"), (0.4, "medium"), (math.inf, "less comfortable"),
)
"""EN 12299 continuous comfort scale (m/s²): (upper bound exclusive, class)."""


def _classify(value: float, scale: tuple[tuple[float, str], ...]) -> str:
    if not math.isfinite(value):
        return "invalid"
    for upper, name in scale:
        if value < upper:
            return name
    return scale[-1][1]


def comfort_class_n(n: float) -> str:
    """Class of a mean comfort index N_MV, N_VA or N_VD (EN 12299 scale)."""
    return _classify(n, N_CLASSES)


def comfort_class_cc(cc_mps2: float) -> str:
    """Class of a continuous comfort value C_C (m/s²)."""
    return _classify(cc_mps2, CC_CLASSES)


def comfort_classes_cc(cc_mps2: np.ndarray) -> list[str]:
    """:func:`comfort_class_cc` of each value of a 1-D array (one searchsorted over the scale's bounds)."""
    v = np.asarray(cc_mps2, dtype=np.float64)
    names = tuple(name for _, name in CC_CLASSES) + ("invalid",)
    bounds = np.array([upper for upper, _ in CC_CLASSES[:-1]])
    code = np.searchsorted(bounds, v, side="right")  # value < upper -> that class (upper exclusive)
    code[~np.isfinite(v)] = len(names) - 1
    return [names[c] for c in code.tolist()]


def n_mv(a_xp95: float, a_yp95: float, a_zp95: float) -> float:
    """EN 12299 mean comfort, standard method (seed 004 eq. 3.18): 6·√(ax² + ay² + az²)."""
    return 6.0 * math.sqrt(a_xp95 * a_xp95 + a_yp95 * a_yp95 + a_zp95 * a_zp95)


def n_va(a_zp95: float, a_ya95: float, a_za95: float, a_xd95: float) -> float:
    """EN 12299 mean comfort, complete method, seated: 4·a_ZP95 + 2·√(a_YA95² + a_ZA95²) + 4·a_XD95."""
    return 4.0 * a_zp95 + 2.0 * math.sqrt(a_ya95 * a_ya95 + a_za95 * a_za95) + 4.0 * a_xd95


def n_vd(a_xp50: float, a_yp50: float, a_zp50: float, a_yp95: float) -> float:
    """EN 12299 mean comfort, complete method, standing: 3·√(16·ax50² + 4·ay50² + az50²) + 5·ay95."""
    return 3.0 * math.sqrt(16.0 * a_xp50 ** 2 + 4.0 * a_yp50 ** 2 + a_zp50 ** 2) + 5.0 * a_yp95


@dataclass(frozen=True)
class PdeConstants:
    """P_DE = a·ÿ_pp + b·|ÿ_m| − c (%, m/s²). **Unverified** constants and window."""

    a: float = 16.62
    b: float = 27.01
    c: float = 37.0
    window_s: float = 2.0
    """Window centred on the event peak over which ÿ_pp and ÿ_m are taken (**unverified**)."""


@dataclass(frozen=True)
class PctConstants:
    """P_CT = max(A·ÿ_m + B·y⃛_m − C, 0) + D·φ̇_m^E (%, m/s², m/s³, °/s). **Unverified**."""

    A: float
    B: float
    C: float
    D: float
    E: float


PDE_DEFAULT = PdeConstants()
PCT_STANDING = PctConstants(28.54, 20.69, 11.1, 0.185, 2.283)
PCT_SEATED = PctConstants(8.97, 9.68, 5.9, 0.120, 1.626)


def p_de(y_pp_mps2: float, y_m_mps2: float, k: PdeConstants = PDE_DEFAULT) -> tuple[float, float]:
    """EN 12299 comfort on discrete events: (P_DE clipped at 0, raw value), in %."""
    raw = k.a * y_pp_mps2 + k.b * abs(y_m_mps2) - k.c
    return max(raw, 0.0), raw


def p_ct(y_acc_m_mps2: float, y_jerk_m_mps3: float, roll_rate_m_dps: float,
         k: PctConstants = PCT_STANDING) -> float:
    """EN 12299 comfort on curve transitions P_CT (%), from the maxima over the transition."""
    return max(k.A * abs(y_acc_m_mps2) + k.B * abs(y_jerk_m_mps3) - k.C, 0.0) + k.D * abs(roll_rate_m_dps) ** k.E


@dataclass(frozen=True)
class BlockResult:
    """One mean-comfort block of ``block_windows`` consecutive 5 s windows of one channel triple.

    ``t_start_ns`` / ``t_end_ns``: the earliest and latest stamp of its windows (a block holding a
    time fault is invalid, and its span never negative); ``key``: global index of the sample that
    completed its last window."""

    index: int
    t_start_ns: int
    t_end_ns: int
    a95: tuple[float, float, float]
    a50: tuple[float, float, float]
    flags: int
    valid: bool
    key: int


RUN_EXACT_CAP_WINDOWS = 120_960
"""Valid 5 s windows kept exactly for the whole-run percentiles: 7 days of non-overlapping 5 s
windows (7·86400/5), 3 float64 each = 2.9 MB per channel triple. Beyond it the run percentiles
come from per-axis :class:`~comfort_nodes.statistics.percentile.LogHistogram` (see
:class:`MeanComfort`)."""
RUN_HIST_RANGE_MPS2 = (1e-4, 1e3)
"""Range of the run-percentile histogram (m/s² RMS), 100 bins per decade (5.6 kB per axis)."""


@dataclass
class MeanComfort:
    """Streaming grouping of non-overlapping 5 s RMS windows into 5-minute blocks.

    ``push(windows)`` takes the :class:`WindowBatch` of non-overlapping windows of one channel
    triple (x, y, z) and returns the blocks they complete. A block is valid only if all its
    windows are valid.

    Memory (R-P5): only the windows of the block being filled are kept with their stamps and flags.
    For the whole-run percentiles the RMS values of the valid windows are kept exactly up to
    ``exact_cap`` windows (default :data:`RUN_EXACT_CAP_WINDOWS`, 7 days, 2.9 MB; 24 bytes per
    window, i.e. 151 MB per channel triple for a year if kept exactly). When the cap is passed
    every value goes to one :class:`LogHistogram` per axis (100 bins per decade over
    :data:`RUN_HIST_RANGE_MPS2`) and :meth:`run_percentiles` is an estimate within a relative
    error of 1.158 % (``LogHistogram.rel_error``; RMS values below 1e-4 m/s² are taken as the
    exact min, absolute error < 1e-4 m/s²); ``run_exact`` tells which. The switch depends on the
    window count only, so streaming and batch still agree bit for bit.
    """

    block_windows: int = 60
    rule: str = "linear"
    exact_cap: int = RUN_EXACT_CAP_WINDOWS
    _rms: list[np.ndarray] = field(default_factory=list)
    _flags: list[np.ndarray] = field(default_factory=list)
    _t0: list[np.ndarray] = field(default_factory=list)
    _t1: list[np.ndarray] = field(default_factory=list)
    _seg: list[np.ndarray] = field(default_factory=list)
    _n: int = 0
    _next_block: int = 0
    _valid: list[np.ndarray] = field(default_factory=list)
    _n_valid: int = 0
    _hist: tuple[LogHistogram, LogHistogram, LogHistogram] | None = None

    def push(self, w: WindowBatch) -> list[BlockResult]:
        """Add windows (in order); return completed blocks."""
        if len(w):
            flags = w.flags | np.where(np.all(np.isfinite(w.rms), axis=1), 0, 1).astype(np.uint32)
            self._rms.append(w.rms)
            self._flags.append(flags)
            self._t0.append(w.t_start_ns)
            self._t1.append(w.t_end_ns)
            self._seg.append(w.key)
            self._n += len(w)
            self._add_valid(np.asarray(w.rms, dtype=float)[flags == 0])
        out: list[BlockResult] = []
        while (self._next_block + 1) * self.block_windows <= self._n:
            out.append(self._block(self._next_block))
            self._next_block += 1
        self._drop_completed()
        return out

    def _add_valid(self, r: np.ndarray) -> None:
        if not r.shape[0]:
            return
        self._n_valid += int(r.shape[0])
        if self._hist is not None:
            for i in range(3):
                self._hist[i].add(r[:, i])
            return
        self._valid.append(r)
        if len(self._valid) > 64:
            self._valid = [np.concatenate(self._valid)]
        if self._n_valid > self.exact_cap:
            allv = np.concatenate(self._valid)
            self._valid = []
            self._hist = (LogHistogram(*RUN_HIST_RANGE_MPS2, 100), LogHistogram(*RUN_HIST_RANGE_MPS2, 100),
                          LogHistogram(*RUN_HIST_RANGE_MPS2, 100))
            for i in range(3):
                self._hist[i].add(allv[:, i])

    def _compact(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        if len(self._rms) > 1:
            self._rms = [np.concatenate(self._rms)]
            self._flags = [np.concatenate(self._flags)]
            self._t0 = [np.concatenate(self._t0)]
            self._t1 = [np.concatenate(self._t1)]
            self._seg = [np.concatenate(self._seg)]
        if not self._rms:
            z = np.zeros(0, np.int64)
            return np.zeros((0, 3)), np.zeros(0, np.uint32), z, z, z
        return self._rms[0], self._flags[0], self._t0[0], self._t1[0], self._seg[0]

    def _first_kept(self) -> int:
        """Run index of the first window still held."""
        return self._n - sum(len(f) for f in self._flags)

    def _drop_completed(self) -> None:
        """Forget the windows of completed blocks (their stamps and flags are in the BlockResults)."""
        k = self._next_block * self.block_windows - self._first_kept()
        if k <= 0:
            return
        rms, flags, t0, t1, seg = self._compact()
        self._rms, self._flags, self._t0, self._t1, self._seg = [rms[k:]], [flags[k:]], [t0[k:]], [t1[k:]], [seg[k:]]

    def _block(self, b: int) -> BlockResult:
        rms, flags, t0, t1, seg = self._compact()
        off = b * self.block_windows - self._first_kept()
        sl = slice(off, off + self.block_windows)
        r = rms[sl]
        f = int(np.bitwise_or.reduce(flags[sl]))
        valid = f == 0
        a95 = np.asarray(percentile(r, 95.0, self.rule, axis=0))
        a50 = np.asarray(percentile(r, 50.0, self.rule, axis=0))
        return BlockResult(b, int(t0[sl].min()), int(t1[sl].max()), (float(a95[0]), float(a95[1]), float(a95[2])),
                           (float(a50[0]), float(a50[1]), float(a50[2])), f, valid, int(seg[sl][-1]))

    @property
    def run_exact(self) -> bool:
        """True while :meth:`run_percentiles` is exact (valid windows <= ``exact_cap``)."""
        return self._hist is None

    def run_percentiles(self) -> tuple[np.ndarray, np.ndarray, int, int]:
        """(a95 (3,), a50 (3,), valid windows, all windows) over every valid window of the run.

        Exact up to ``exact_cap`` valid windows, then the histogram estimate (rel. error < 1.158 %)."""
        if self._hist is not None:
            h = self._hist
            a95 = np.array([h[i].percentile(95.0, self.rule) for i in range(3)])
            a50 = np.array([h[i].percentile(50.0, self.rule) for i in range(3)])
            return a95, a50, self._n_valid, self._n
        if len(self._valid) > 1:
            self._valid = [np.concatenate(self._valid)]
        r = self._valid[0] if self._valid else np.zeros((0, 3))
        a95 = np.asarray(percentile(r, 95.0, self.rule, axis=0))
        a50 = np.asarray(percentile(r, 50.0, self.rule, axis=0))
        return a95, a50, self._n_valid, self._n
