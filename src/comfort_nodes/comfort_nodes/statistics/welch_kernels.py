"""Compiled (numba) steps of the streaming PSDs (offline._Welch for the spectra, pipeline._SperlingPsd
for Wz): segment preparation and the running sum of periodograms, each one pass over the data.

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
def prepare_segments(x: npt.NDArray[np.float64], starts: npt.NDArray[np.int64], n: int,
                     win: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """Segments ``x[:, s : s + n]`` of a channel-major (ch, m) signal for every ``s`` of ``starts``,
    mean removed per channel and windowed, as a contiguous (k, ch, n) array (FFT along the last
    axis), and which segments are finite (a segment holding a NaN or inf is left out)."""
    ch = x.shape[0]
    k = starts.shape[0]
    out = np.empty((k, ch, n), np.float64)
    good = np.ones(k, np.bool_)
    for j in range(k):
        b = starts[j]
        for a in range(ch):
            tot = 0.0
            for i in range(n):
                tot += x[a, b + i]
            if not np.isfinite(tot):
                good[j] = False
            mean = tot / n
            for i in range(n):
                out[j, a, i] = (x[a, b + i] - mean) * win[i]
    return out, good


@njit(cache=True, nogil=True)
def add_periodograms(acc: npt.NDArray[np.float64], spec: npt.NDArray[np.complex128], good: npt.NDArray[np.bool_],
                     scale: float, n: int) -> int:
    """``acc[a, f] += |spec[s, a, f]|^2 * scale`` (interior bins doubled: one-sided density) for every
    good segment ``s`` in order; returns the number of segments added."""
    nf = spec.shape[2]
    last = nf - 1 if n % 2 == 0 else nf  # the Nyquist bin (even n) is not doubled
    k = 0
    for s in range(spec.shape[0]):
        if not good[s]:
            continue
        k += 1
        for a in range(spec.shape[1]):
            for f in range(nf):
                z = spec[s, a, f]
                p = (z.real * z.real + z.imag * z.imag) * scale
                if 0 < f < last:
                    p *= 2.0
                acc[a, f] += p
    return k
