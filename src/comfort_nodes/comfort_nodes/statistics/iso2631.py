"""ISO 2631-1 evaluation of weighted accelerations: a_w, running RMS / MTVV, VDV, crest factor, a_v.

All inputs here are already frequency-weighted accelerations a_w(t) (m/s², or rad/s² for We),
sampled at ``fs_hz``; weight them with :func:`comfort_nodes.weighting.weight` or a
:class:`~comfort_nodes.weighting.SosFilter` first.

- weighted RMS a_w = (1/T ∫ a_w² dt)^½ (ISO 2631-1 eq. 1)
- running RMS, linear integration (ISO 2631-1 eq. 2 with a rectangular window of τ) and
  exponential (ISO 8041-1 / ISO 2631-1 eq. 3), τ = 1 s; MTVV = max of the running RMS (eq. 4)
- VDV = (∫ a_w⁴ dt)^¼ (ISO 2631-1 eq. 5), m/s^1.75
- crest factor = max|a_w| / a_w (ISO 2631-1 6.2.1)
- vibration total value a_v = (Σ k_j² a_wj²)^½ (ISO 2631-1 eq. 9-10), factors :data:`COMFORT_FACTORS`
- reaction scale in public transport (ISO 2631-1 C.2.3; seed 000 Table 3), overlapping bands

Streaming classes carry their state between blocks; feeding any split of a signal gives the
batch result (running RMS bit-identical; sums to rounding, < 1e-12 relative).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy import signal

from comfort_nodes import native

__all__ = [
    "COMFORT_FACTORS",
    "REACTION_SCALE",
    "AxisFactor",
    "ExponentialRunningRms",
    "LinearRunningRms",
    "RunningStats",
    "crest_factor",
    "mtvv",
    "reaction_labels",
    "running_ms_max",
    "running_rms_exponential",
    "running_rms_linear",
    "vdv",
    "vibration_total_value",
    "weighted_rms",
]


def _as_signal(x: ArrayLike, what: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if a.ndim not in (1, 2):
        raise ValueError(f"{what}: expected a weighted signal of shape (n,) or (n, channels), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: signal contains NaN or Inf at sample(s) {np.flatnonzero(~np.isfinite(a))[:5]}")
    return a


def _check_fs(fs_hz: float, what: str) -> float:
    fs = float(fs_hz)
    if not (math.isfinite(fs) and fs > 0):
        raise ValueError(f"{what}: fs_hz must be a positive finite number, got {fs_hz!r}")
    return fs


def weighted_rms(a_w: ArrayLike) -> np.ndarray | float:
    """Weighted RMS a_w over the whole record (ISO 2631-1 eq. 1); per column for 2-D input."""
    a = _as_signal(a_w, "weighted_rms")
    if a.shape[0] == 0:
        raise ValueError("weighted_rms: empty signal")
    r = np.sqrt(np.mean(a * a, axis=0))
    return float(r) if a.ndim == 1 else r


def vdv(a_w: ArrayLike, fs_hz: float) -> np.ndarray | float:
    """Vibration dose value (∫ a_w⁴ dt)^¼ in m/s^1.75 (ISO 2631-1 eq. 5), rectangle rule dt = 1/fs."""
    a = _as_signal(a_w, "vdv")
    fs = _check_fs(fs_hz, "vdv")
    a2 = a * a
    r = (np.sum(a2 * a2, axis=0) / fs) ** 0.25
    return float(r) if a.ndim == 1 else r


def crest_factor(a_w: ArrayLike) -> np.ndarray | float:
    """Crest factor max|a_w| / a_w,rms (ISO 2631-1 6.2.1); dimensionless."""
    a = _as_signal(a_w, "crest_factor")
    rms = np.sqrt(np.mean(a * a, axis=0))
    peak = np.max(np.abs(a), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(rms > 0, peak / np.where(rms > 0, rms, 1.0), np.nan)
    return float(r) if a.ndim == 1 else r


class LinearRunningRms:
    """Linear-integration running RMS (ISO 2631-1 eq. 2): (1/τ ∫_{t0−τ}^{t0} a_w² dt)^½.

    The window holds N = round(τ·fs) samples; before N samples have arrived the missing ones
    count as zero (signal from rest). The moving sum is accumulated sequentially
    (s[n] = s[n−1] + x²[n] − x²[n−N]) with the carried sum prepended to the block's cumulative
    sum, so every split of the input gives bit-identical output. Small negative round-off of the
    sum is clipped to 0.
    """

    def __init__(self, fs_hz: float, tau_s: float = 1.0) -> None:
        fs = _check_fs(fs_hz, "LinearRunningRms")
        if not (math.isfinite(tau_s) and tau_s > 0):
            raise ValueError(f"LinearRunningRms: tau_s must be > 0, got {tau_s!r}")
        self.fs_hz = fs
        self.tau_s = float(tau_s)
        self.n_window = max(1, round(tau_s * fs))
        self._tail: np.ndarray | None = None  # last n_window squared samples (oldest first)
        self._sum: np.ndarray | None = None

    def reset(self) -> None:
        self._tail = None
        self._sum = None

    def process(self, a_w: ArrayLike) -> np.ndarray:
        """Running RMS at every sample of the block (same shape as the block)."""
        return np.sqrt(self.process_ms(a_w))

    def process_ms(self, a_w: ArrayLike) -> np.ndarray:
        """Running mean square at every sample (``process`` is its square root, bit for bit): for MTVV,
        ``sqrt(max(ms))`` equals ``max(sqrt(ms))`` exactly (sqrt is monotone and correctly rounded)
        with one square root per axis instead of one per sample."""
        a = _as_signal(a_w, "LinearRunningRms.process")
        # computed channel-major along the contiguous time axis (a.T is free for the pipeline's
        # transposed (3, n) blocks): the same additions in the same order per channel as along axis 0,
        # without numpy's slow strided reductions over a 3-wide axis; returned as the (n, ch) view
        at = a.T
        x2 = at * at
        if self._tail is None or self._sum is None:
            self._tail = np.zeros(at.shape[:-1] + (self.n_window,))
            self._sum = np.zeros(at.shape[:-1])
        elif self._tail.shape[:-1] != at.shape[:-1]:
            raise ValueError(f"LinearRunningRms.process: channel layout changed from {self._tail.shape[:-1]} to {at.shape[:-1]}")
        n = x2.shape[-1]
        if n == 0:
            return x2.T.copy()
        hist = np.concatenate([self._tail, x2], axis=-1)
        d = x2 - hist[..., :n]  # x²[n] − x²[n−N]
        acc = np.cumsum(np.concatenate([self._sum[..., None], d], axis=-1), axis=-1)[..., 1:]
        self._sum = acc[..., -1].copy()
        self._tail = hist[..., n:].copy()
        return (np.maximum(acc, 0.0) / self.n_window).T


class ExponentialRunningRms:
    """Exponential running RMS (ISO 2631-1 eq. 3): (1/τ ∫_{−∞}^{t0} a_w²(t) e^{(t−t0)/τ} dt)^½.

    Discretised exactly for a sample-and-hold input: y[n] = e^{−T/τ}·y[n−1] + (1 − e^{−T/τ})·x²[n],
    run with scipy.signal.lfilter and carried ``zi`` (split-invariant). Starts from rest.
    """

    def __init__(self, fs_hz: float, tau_s: float = 1.0) -> None:
        fs = _check_fs(fs_hz, "ExponentialRunningRms")
        if not (math.isfinite(tau_s) and tau_s > 0):
            raise ValueError(f"ExponentialRunningRms: tau_s must be > 0, got {tau_s!r}")
        self.fs_hz = fs
        self.tau_s = float(tau_s)
        alpha = math.exp(-1.0 / (tau_s * fs))
        self._b = np.array([1.0 - alpha])
        self._a = np.array([1.0, -alpha])
        self._zi: np.ndarray | None = None

    def reset(self) -> None:
        self._zi = None

    def process(self, a_w: ArrayLike) -> np.ndarray:
        """Running RMS at every sample of the block (same shape as the block)."""
        return np.sqrt(self.process_ms(a_w))

    def process_ms(self, a_w: ArrayLike) -> np.ndarray:
        """Running mean square at every sample (``process`` is its square root, bit for bit)."""
        a = _as_signal(a_w, "ExponentialRunningRms.process")
        at = a.T  # channel-major, time contiguous (see LinearRunningRms.process_ms)
        x2 = at * at
        zshape = at.shape[:-1] + (1,)
        if self._zi is None:
            self._zi = np.zeros(zshape)
        elif self._zi.shape != zshape:
            raise ValueError("ExponentialRunningRms.process: channel layout changed")
        if x2.shape[-1] == 0:
            return x2.T.copy()
        y, self._zi = signal.lfilter(self._b, self._a, x2, axis=-1, zi=self._zi)
        return np.maximum(y, 0.0).T


def running_ms_max(lin: LinearRunningRms, exp: ExponentialRunningRms, a_w_cm: np.ndarray,
                   ok: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """Maxima of both running mean squares (ISO 2631-1 eq. 2 and 3; MTVV = their square roots,
    eq. 4) over one channel-major (ch, n) block, non-finite samples fed as 0, taken over the samples
    where ``ok`` (all if None); both filters' states advance exactly as ``process_ms`` would (the
    same bits for any split of the signal). None if no sample is ok.

    One compiled pass (``ck_running_ms_max`` in _native.c) with the arithmetic of ``process_ms``:
    the sequential moving sum clipped at 0 and divided by N, and lfilter's y = z + b0·x², z = 0·x² − a1·y."""
    x = np.ascontiguousarray(a_w_cm, dtype=np.float64)
    ch = x.shape[0]
    if lin._tail is None or lin._sum is None:
        lin._tail = np.zeros((ch, lin.n_window))
        lin._sum = np.zeros(ch)
    if exp._zi is None:
        exp._zi = np.zeros((ch, 1))
    if lin._tail.shape[0] != ch or exp._zi.shape != (ch, 1):
        raise ValueError("running_ms_max: channel layout changed")
    m_l, m_e, n_ok = native.running_ms_max(x, ok, lin._tail, lin._sum, exp._zi, float(exp._b[0]), float(exp._a[1]))
    return (m_l, m_e) if n_ok else None


def running_rms_linear(a_w: ArrayLike, fs_hz: float, tau_s: float = 1.0) -> np.ndarray:
    """Batch linear running RMS (ISO 2631-1 eq. 2), see :class:`LinearRunningRms`."""
    return LinearRunningRms(fs_hz, tau_s).process(a_w)


def running_rms_exponential(a_w: ArrayLike, fs_hz: float, tau_s: float = 1.0) -> np.ndarray:
    """Batch exponential running RMS (ISO 2631-1 eq. 3), see :class:`ExponentialRunningRms`."""
    return ExponentialRunningRms(fs_hz, tau_s).process(a_w)


def mtvv(a_w: ArrayLike, fs_hz: float, tau_s: float = 1.0, method: str = "linear") -> np.ndarray | float:
    """Maximum transient vibration value: max of the running RMS (ISO 2631-1 eq. 4).

    ``method`` is ``"linear"`` (eq. 2) or ``"exponential"`` (eq. 3); τ = 1 s as recommended.
    """
    if method == "linear":
        r = running_rms_linear(a_w, fs_hz, tau_s)
    elif method == "exponential":
        r = running_rms_exponential(a_w, fs_hz, tau_s)
    else:
        raise ValueError(f"mtvv: method must be 'linear' or 'exponential', got {method!r}")
    m = np.max(r, axis=0)
    return float(m) if r.ndim == 1 else m


class RunningStats:
    """Streaming a_w, VDV, peak, crest factor, MTVV (linear and exponential) of a weighted signal.

    Feed blocks with :meth:`process`; :meth:`result` returns the statistics of everything seen so
    far, equal to the batch functions on the concatenated signal (sums to < 1e-12 relative,
    maxima exactly).
    """

    def __init__(self, fs_hz: float, tau_s: float = 1.0) -> None:
        self.fs_hz = _check_fs(fs_hz, "RunningStats")
        self._lin = LinearRunningRms(fs_hz, tau_s)
        self._exp = ExponentialRunningRms(fs_hz, tau_s)
        self.reset()

    def reset(self) -> None:
        self._lin.reset()
        self._exp.reset()
        self._n = 0
        self._s2: np.ndarray | float = 0.0
        self._s4: np.ndarray | float = 0.0
        self._peak: np.ndarray | float = 0.0
        self._mtvv_lin: np.ndarray | float = 0.0
        self._mtvv_exp: np.ndarray | float = 0.0

    def process(self, a_w: ArrayLike) -> None:
        a = _as_signal(a_w, "RunningStats.process")
        if a.shape[0] == 0:
            return
        a2 = a * a
        self._n += a.shape[0]
        self._s2 = self._s2 + np.sum(a2, axis=0)
        self._s4 = self._s4 + np.sum(a2 * a2, axis=0)
        self._peak = np.maximum(self._peak, np.max(np.abs(a), axis=0))
        self._mtvv_lin = np.maximum(self._mtvv_lin, np.max(self._lin.process(a), axis=0))
        self._mtvv_exp = np.maximum(self._mtvv_exp, np.max(self._exp.process(a), axis=0))

    def result(self) -> dict[str, np.ndarray | float]:
        """{"n", "rms", "vdv", "peak", "crest", "mtvv_linear", "mtvv_exponential"} (SI units)."""
        if self._n == 0:
            raise ValueError("RunningStats.result: no samples processed")
        rms = np.sqrt(np.asarray(self._s2) / self._n)
        with np.errstate(invalid="ignore", divide="ignore"):
            crest = np.where(rms > 0, np.asarray(self._peak) / np.where(rms > 0, rms, 1.0), np.nan)

        def out(v: np.ndarray | float) -> np.ndarray | float:
            arr = np.asarray(v, dtype=float)
            return float(arr) if arr.ndim == 0 else arr

        return {
            "n": self._n,
            "rms": out(rms),
            "vdv": out((np.asarray(self._s4) / self.fs_hz) ** 0.25),
            "peak": out(self._peak),
            "crest": out(crest),
            "mtvv_linear": out(self._mtvv_lin),
            "mtvv_exponential": out(self._mtvv_exp),
        }


@dataclass(frozen=True)
class AxisFactor:
    """Multiplying factor k of one axis for the vibration total value, with its weighting."""

    k: float
    weighting: str


COMFORT_FACTORS: dict[str, AxisFactor] = {
    "seat_x": AxisFactor(1.0, "Wd"),
    "seat_y": AxisFactor(1.0, "Wd"),
    "seat_z": AxisFactor(1.0, "Wk"),
    "seat_roll": AxisFactor(0.63, "We"),
    "seat_pitch": AxisFactor(0.40, "We"),
    "seat_yaw": AxisFactor(0.20, "We"),
    "backrest_x": AxisFactor(0.80, "Wc"),
    "backrest_y": AxisFactor(0.50, "Wd"),
    "backrest_z": AxisFactor(0.40, "Wd"),
    "feet_x": AxisFactor(0.25, "Wk"),
    "feet_y": AxisFactor(0.25, "Wk"),
    "feet_z": AxisFactor(0.40, "Wk"),
}
"""ISO 2631-1 8.2.2/Table 1 comfort multiplying factors (seated), per axis with its weighting.

**UNVERIFIED** (weightings.md: from secondary memory, not checked against the standard's text).
Rotational factors are in m/rad and apply to We-weighted rad/s². Pass your own mapping to
:func:`vibration_total_value` to override.
"""


def vibration_total_value(
    a_w_by_axis: Mapping[str, float], factors: Mapping[str, AxisFactor | float] | None = None
) -> float:
    """Vibration total value a_v = (Σ k_j²·a_wj²)^½ (ISO 2631-1 eq. 9-10).

    ``a_w_by_axis`` maps axis names (keys of :data:`COMFORT_FACTORS`, e.g. ``"seat_z"``) to
    weighted RMS values (already weighted with the axis' weighting). ``factors`` overrides the
    table (values AxisFactor or plain k). Unknown axes raise ``ValueError``.
    """
    table: Mapping[str, AxisFactor | float] = COMFORT_FACTORS if factors is None else factors
    total = 0.0
    for axis, a in a_w_by_axis.items():
        if axis not in table:
            raise ValueError(f"vibration_total_value: no multiplying factor for axis {axis!r}; known: {sorted(table)}")
        if not (math.isfinite(a) and a >= 0):
            raise ValueError(f"vibration_total_value: a_w for axis {axis!r} must be finite and >= 0, got {a!r}")
        f = table[axis]
        k = f.k if isinstance(f, AxisFactor) else float(f)
        total += (k * a) ** 2
    return math.sqrt(total)


REACTION_SCALE: tuple[tuple[float, float, str], ...] = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, math.inf, "extremely uncomfortable"),
)
"""Approximate reactions to overall vibration total value in public transport, (lo, hi, label)
in m/s² (ISO 2631-1 C.2.3; seed 000 Table 3). Bands overlap by design."""


def reaction_labels(a_v: float) -> list[str]:
    """Every reaction-scale label whose band contains ``a_v`` (lo ≤ a_v < hi), mildest first.

    The bands overlap (seed 000 Table 3), so e.g. 0.55 m/s² gives
    ["a little uncomfortable", "fairly uncomfortable"].
    """
    if not (math.isfinite(a_v) and a_v >= 0):
        raise ValueError(f"reaction_labels: a_v must be finite and >= 0 m/s², got {a_v!r}")
    return [label for lo, hi, label in REACTION_SCALE if lo <= a_v < hi]
