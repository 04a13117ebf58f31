"""Whole-route rail irregularity by tiles: random access in memory bounded by the tile, not the route.

The simulator used to generate the irregularity of the whole run at once (``generate_irregularity``
over every metre the run touches, then optionally the recording-car filter and seed 000's geometry
extension over the whole array): 1.5 GB for 24 h at 200 km/h on a 0.125 m grid. This module gives the
same samples tile by tile. Each stage is a *random-access* description of one whole-route array
``u[k]`` on the global grid ``k dx`` over a span ``[k0, k1)``:

* :class:`SpectrumStage` - :func:`irregularity.generate_irregularity` on a sub-range. The noise lives on
  the global grid, so a sub-range is the same realisation as the whole route (only the FFT
  convolution's rounding differs, ~1e-16 of the std).
* :class:`ZeroPhaseSosStage` - ``scipy.signal.sosfiltfilt`` of the whole span (odd extension of 3 x ntaps
  samples and ``sosfilt_zi`` initial states at the span's two ends, as scipy does) computed on a window
  with ``margin`` samples on each side: inside the span the forward pass starts from a zero state and
  the backward pass too; the error of that start decays as ``r^margin`` with ``r`` the largest pole
  radius, and ``margin`` is chosen so that ``r^margin < 1e-18``. A window touching an end of the span
  reproduces scipy's end treatment exactly.
* :class:`ExtensionStage` - :func:`measured.extend_geometry` (seed 000 s.2.3: the power-complementary
  low-pass ``sqrt(1 - H^2)`` of an independent sample, applied by FFT, added to the filtered geometry)
  with the long-wavelength sample taken over the window plus ``margin_m`` each side (zero beyond the
  whole-route sample, as there). The low-pass kernel is analytic in a strip (|H|^2 of the Butterworth
  is rational), so it decays exponentially (~ exp(-x / (0.5 cutoff))): 25 cut-off wavelengths leave
  < 1e-14 of the signal.

:class:`TileCache` cuts the outermost span into tiles of ``tile_n`` samples (aligned on the span's
start), computes a tile on first use and keeps the last ``keep`` tiles; :meth:`TileCache.window` returns
a :class:`RailIrregularity` for any index range by concatenating tiles. Memory: ``keep`` tiles plus
one tile's generation (noise + one FIR length + margins), independent of the route length.

Identity with the whole-route arrays is to rounding (tests/test_track_streaming.py: <= 1e-12 of the
std, seen ~1e-15), not bit for bit: a different FFT length rounds differently.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy import fft as sp_fft
from scipy import signal

from .irregularity import RailIrregularity, generate_irregularity
from .spectra import IrregularitySpec

FloatArray = NDArray[np.float64]
RAILS = ("z_left_m", "z_right_m", "y_left_m", "y_right_m")
DEFAULT_TILE_N = 1 << 17   # 16.4 km at 0.125 m; 5 arrays x 1 MiB


class Stage(Protocol):
    """A whole-route rail irregularity on ``k dx_m``, k in [k0, k1), readable by sub-range."""

    dx_m: float
    k0: int
    k1: int

    def samples(self, lo: int, hi: int) -> RailIrregularity:
        """Samples k in [lo, hi) (k0 <= lo < hi <= k1), equal to the whole-route array's."""
        ...


def _grid(dx_m: float, lo: int, hi: int) -> FloatArray:
    # the same expression as generate_irregularity's chainage, so the values are bit-identical
    return np.asarray((lo + np.arange(hi - lo)) * dx_m, dtype=float)


def _check(stage: Stage, lo: int, hi: int) -> None:
    if not (stage.k0 <= lo < hi <= stage.k1):
        raise ValueError(f"samples [{lo}, {hi}) outside the span [{stage.k0}, {stage.k1})")


@dataclass
class SpectrumStage:
    """``generate_irregularity(spec, n dx, dx_m, seed, start_m=k0 dx)`` read by sub-range."""

    spec: IrregularitySpec
    dx_m: float
    seed: int
    k0: int
    k1: int

    def samples(self, lo: int, hi: int) -> RailIrregularity:
        _check(self, lo, hi)
        return generate_irregularity(self.spec, (hi - lo) * self.dx_m, dx_m=self.dx_m, seed=self.seed,
                                     start_m=lo * self.dx_m)


@dataclass
class ArrayStage:
    """An irregularity held in memory (measured CSV), on the grid ``k dx`` from ``k0``."""

    irr: RailIrregularity
    dx_m: float
    k0: int
    k1: int = field(init=False)

    def __post_init__(self) -> None:
        self.k1 = self.k0 + len(self.irr)

    def samples(self, lo: int, hi: int) -> RailIrregularity:
        _check(self, lo, hi)
        a, b = lo - self.k0, hi - self.k0
        return RailIrregularity(*(getattr(self.irr, k)[a:b] for k in ("chainage_m",) + RAILS))


def sos_margin(sos: FloatArray, tol: float = 1e-18) -> int:
    """Samples after which a zero-state start has decayed below ``tol``: r^n < tol, r = max pole radius,
    times 1.5 for the transient's polynomial factor and the state's gain."""
    r = max(float(np.max(np.abs(np.roots(s[3:])))) for s in np.atleast_2d(sos))
    if not r < 1.0:
        raise ValueError("sos_margin: unstable filter")
    return int(math.ceil(1.5 * math.log(tol) / math.log(r))) + 1


@dataclass
class ZeroPhaseSosStage:
    """``scipy.signal.sosfiltfilt(sos, u)`` (padtype 'odd', default padlen) of the source's whole span."""

    source: Stage
    sos: FloatArray
    margin: int = 0

    def __post_init__(self) -> None:
        self.sos = np.atleast_2d(np.asarray(self.sos, dtype=float))
        if self.margin <= 0:
            self.margin = sos_margin(self.sos)
        ntaps = 2 * len(self.sos) + 1 - min(int((self.sos[:, 2] == 0).sum()), int((self.sos[:, 5] == 0).sum()))
        self.edge = 3 * ntaps
        self.zi = signal.sosfilt_zi(self.sos)
        self.dx_m = self.source.dx_m
        self.k0, self.k1 = self.source.k0, self.source.k1
        if self.k1 - self.k0 <= self.edge:
            raise ValueError(f"ZeroPhaseSosStage: span of {self.k1 - self.k0} samples <= padlen {self.edge}")

    def samples(self, lo: int, hi: int) -> RailIrregularity:
        _check(self, lo, hi)
        a = max(self.k0, lo - self.margin)
        b = min(self.k1, hi + self.margin)
        if b - a <= self.edge:   # the odd extension needs edge + 1 samples
            b = min(self.k1, a + self.edge + 1)
            a = max(self.k0, b - self.edge - 1)
        src = self.source.samples(a, b)
        at_start, at_end = a == self.k0, b == self.k1
        e = self.edge
        out = []
        for name in RAILS:
            u = getattr(src, name)
            parts = [u]
            if at_start:
                parts.insert(0, 2 * u[0] - u[e:0:-1])
            if at_end:
                parts.append(2 * u[-1] - u[-2:-(e + 2):-1])
            ext = np.concatenate(parts) if len(parts) > 1 else u
            zf = self.zi * ext[0] if at_start else np.zeros_like(self.zi)
            y, _ = signal.sosfilt(self.sos, ext, zi=zf)
            zb = self.zi * y[-1] if at_end else np.zeros_like(self.zi)
            y, _ = signal.sosfilt(self.sos, y[::-1], zi=zb)
            y = y[::-1]
            i0 = (e if at_start else 0) + (lo - a)
            out.append(np.asarray(y[i0:i0 + hi - lo], dtype=float))
        return RailIrregularity(_grid(self.dx_m, lo, hi), *out)


@dataclass
class ExtensionStage:
    """``measured.extend_geometry(filtered, spec, cutoff, lambda_max, seed, identical_rails)`` of the
    filtered source's whole span, read by sub-range."""

    filtered: Stage
    spec: IrregularitySpec
    cutoff_wavelength_m: float = 35.0
    lambda_max_m: float = 300.0
    seed: int = 0
    identical_rails: bool = False
    margin_m: float = 0.0

    def __post_init__(self) -> None:
        from .measured import recording_car_response
        self._response = recording_car_response
        self.dx_m = dx = self.filtered.dx_m
        self.k0, self.k1 = self.filtered.k0, self.filtered.k1
        if self.margin_m <= 0:
            self.margin_m = 2.0 * self.lambda_max_m + 25.0 * self.cutoff_wavelength_m
        # the whole-route sample, exactly as extend_geometry places it
        x0, x1 = self.k0 * dx, (self.k1 - 1) * dx
        pad = 2.0 * self.lambda_max_m
        start = np.floor((x0 - pad) / dx) * dx
        n_gen = int(np.ceil(((x1 - x0) + 2 * pad + dx) / dx - 1e-9))
        g0 = int(round(start / dx))
        band = replace(self.spec, lambda_min_m=self.cutoff_wavelength_m / 2.0, lambda_max_m=self.lambda_max_m)
        self.gen = SpectrumStage(band, dx, self.seed, g0, g0 + n_gen)
        self.margin = int(math.ceil(self.margin_m / dx))

    def samples(self, lo: int, hi: int) -> RailIrregularity:
        _check(self, lo, hi)
        dx = self.dx_m
        a = max(self.gen.k0, lo - self.margin)
        b = min(self.gen.k1, hi + self.margin)
        gen = self.gen.samples(a, b)
        n = sp_fft.next_fast_len(max(b - a, (hi - lo) + 2 * self.margin), real=True)
        f = np.asarray(np.fft.rfftfreq(n, dx), dtype=np.float64)
        h = np.sqrt(self._response(f, self.cutoff_wavelength_m))
        low = np.sqrt(np.clip(1.0 - h**2, 0.0, 1.0))
        i0 = lo - a

        def lp(v: FloatArray) -> FloatArray:
            return np.asarray(sp_fft.irfft(sp_fft.rfft(v, n) * low, n)[i0:i0 + hi - lo], dtype=float)

        v, al = lp(gen.vertical_m), lp(gen.alignment_m)
        c = np.zeros(hi - lo) if self.identical_rails else lp(gen.cross_level_m)
        g = np.zeros(hi - lo) if self.identical_rails else lp(gen.gauge_m)
        fl = self.filtered.samples(lo, hi)
        return RailIrregularity(fl.chainage_m.copy(), fl.z_left_m + v + c / 2, fl.z_right_m + v - c / 2,
                                fl.y_left_m + al + g / 2, fl.y_right_m + al - g / 2)


class TileCache:
    """Tiles of ``tile_n`` samples of a stage, computed on first use, the last ``keep`` kept."""

    def __init__(self, stage: Stage, tile_n: int = DEFAULT_TILE_N, keep: int = 3) -> None:
        if tile_n < 1 or keep < 1:
            raise ValueError("TileCache: tile_n and keep must be >= 1")
        self.stage, self.tile_n, self.keep = stage, int(tile_n), int(keep)
        self.dx_m, self.k0, self.k1 = stage.dx_m, stage.k0, stage.k1
        self._tiles: OrderedDict[int, RailIrregularity] = OrderedDict()
        self.computed = 0   # tiles computed so far (diagnostics: recomputation if > number of tiles)

    def _tile(self, j: int) -> RailIrregularity:
        t = self._tiles.get(j)
        if t is not None:
            self._tiles.move_to_end(j)
            return t
        lo = self.k0 + j * self.tile_n
        t = self.stage.samples(lo, min(lo + self.tile_n, self.k1))
        self.computed += 1
        self._tiles[j] = t
        while len(self._tiles) > self.keep:
            self._tiles.popitem(last=False)
        return t

    def window(self, lo: int, hi: int) -> RailIrregularity:
        """Samples k in [lo, hi), clipped to the span (at least one sample)."""
        lo = min(max(lo, self.k0), self.k1 - 1)
        hi = max(min(hi, self.k1), lo + 1)
        j0, j1 = (lo - self.k0) // self.tile_n, (hi - 1 - self.k0) // self.tile_n
        # a window wider than keep tiles still works (its tiles are held until it is built), but the
        # next window recomputes them: size tile_n so that a window spans <= keep tiles
        tiles = [self._tile(j) for j in range(j0, j1 + 1)]
        a = lo - (self.k0 + j0 * self.tile_n)
        b = a + (hi - lo)
        if len(tiles) == 1:
            t = tiles[0]
            return RailIrregularity(*(getattr(t, k)[a:b] for k in ("chainage_m",) + RAILS))
        return RailIrregularity(*(np.concatenate([getattr(t, k) for t in tiles])[a:b]
                                  for k in ("chainage_m",) + RAILS))

    def window_m(self, s_min_m: float, s_max_m: float) -> RailIrregularity:
        """Grid samples bracketing [s_min_m, s_max_m] with one sample to spare on each side (so that
        ``np.interp`` inside sees the same neighbours as on the whole-route array)."""
        lo = int(math.floor(s_min_m / self.dx_m)) - 1
        hi = int(math.ceil(s_max_m / self.dx_m)) + 2
        return self.window(lo, hi)


def whole(stage: Stage) -> RailIrregularity:
    """The stage's whole span at once (for tests and short runs)."""
    return stage.samples(stage.k0, stage.k1)
