"""Compiled steps (C, comfort_nodes/_native.c) of the streaming PSDs (offline._Welch for the spectra, pipeline._SperlingPsd
for Wz): segment preparation and the running sum of periodograms, each one pass over the data.

Welch's method as scipy.signal.welch defines it (Hann window, 50 % overlap, mean removed per
segment, one-sided density scaled by 1 / (fs * sum(w^2)), interior bins doubled); the FFT itself
stays in scipy.fft. The per-segment mean is a fixed-order sum over that segment's own samples (four running partial
sums, then the remainder), and
the periodograms are added to the running sum segment after segment, so any split of the stream
into pushes gives the same bits.
"""

from __future__ import annotations

from comfort_nodes.native import add_periodograms, prepare_segments

__all__ = ["add_periodograms", "prepare_segments"]
