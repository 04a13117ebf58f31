"""Compiled (numba) steps of the streaming Welch PSD (offline._Welch): segment preparation and the
running sum of periodograms, each one pass over the data.

Welch's method as scipy.signal.welch defines it (Hann window, 50 % overlap, mean removed per
segment, one-sided density scaled by 1 / (fs * sum(w^2)), interior bins doubled); the FFT itself
stays in scipy.fft. The per-segment mean is a sequential sum over that segment's own samples, and
the periodograms are added to the running sum segment after segment, so any split of the stream
into pushes gives the same bits.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import njit


@njit(cache=True, nogil=True)
def prepare_segments(buf: npt.NDArray[np.float64], nseg: int, n: int, hop: int,
                     win: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """Segments ``buf[s*hop : s*hop + n]`` of an (m, 3) signal, mean removed per axis and windowed,
    as a contiguous (nseg, 3, n) array (FFT along the last axis), and which segments are finite
    (a segment holding a NaN or inf is left out of the average)."""
    out = np.empty((nseg, 3, n), np.float64)
    good = np.ones(nseg, np.bool_)
    for s in range(nseg):
        b = s * hop
        for a in range(3):
            tot = 0.0
            for i in range(n):
                tot += buf[b + i, a]
            if not np.isfinite(tot):
                good[s] = False
            mean = tot / n
            for i in range(n):
                out[s, a, i] = (buf[b + i, a] - mean) * win[i]
    return out, good


@njit(cache=True, nogil=True)
def add_periodograms(acc: npt.NDArray[np.float64], spec: npt.NDArray[np.complex128], good: npt.NDArray[np.bool_],
                     scale: float, n: int) -> int:
    """``acc[f, a] += |spec[s, a, f]|^2 * scale`` (interior bins doubled: one-sided density) for every
    good segment ``s`` in order; returns the number of segments added."""
    nf = spec.shape[2]
    last = nf - 1 if n % 2 == 0 else nf  # the Nyquist bin (even n) is not doubled
    k = 0
    for s in range(spec.shape[0]):
        if not good[s]:
            continue
        k += 1
        for a in range(3):
            for f in range(nf):
                z = spec[s, a, f]
                p = (z.real * z.real + z.imag * z.imag) * scale
                if 0 < f < last:
                    p *= 2.0
                acc[f, a] += p
    return k
