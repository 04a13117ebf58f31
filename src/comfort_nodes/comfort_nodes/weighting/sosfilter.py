"""Streaming second-order-section filter with carried state (block-by-block == batch).

``SosFilter.process`` runs scipy's C kernel of ``scipy.signal.sosfilt`` (transposed direct
form II) with the carried state, so any split of a signal into blocks gives the same samples as
one ``sosfilt`` call over the whole signal: the arithmetic per sample is identical.

Speed: ``scipy.signal.sosfilt`` spends ~30 µs per call validating and re-laying out its
arguments, which dominates for live 1 s blocks (200 x 3 samples). The filter therefore keeps its
state in the kernel's own layout (channels, sections, 2) and calls the kernel
``scipy.signal._sosfilt._sosfilt`` directly (~6 µs per call); if a future SciPy moves that
private function, it falls back to the public ``sosfilt`` (same results, slower small blocks).
A test checks bit-equality against the public ``sosfilt``.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike
from scipy import signal

try:  # scipy's C kernel behind signal.sosfilt: (sos, x (m, n) C-contiguous, zi (m, sections, 2))
    from scipy.signal._sosfilt import _sosfilt as _kernel
except ImportError:  # pragma: no cover - depends on SciPy internals
    _kernel = None

try:  # several channels through their own filters in one compiled pass (_native.c: ck_sosfilt_channels)
    from comfort_nodes.native import SOS_MAX_CHANNELS, SOS_MAX_SECTIONS, SosChannels
except ImportError:  # pragma: no cover - a source tree whose extension was not built
    SosChannels = None  # type: ignore[assignment,misc]

__all__ = ["FilterRows", "SosFilter", "unit_steady_state"]


@lru_cache(maxsize=256)
def _unit_steady_state(coeffs: bytes, n_sections: int) -> np.ndarray:
    zi = signal.sosfilt_zi(np.frombuffer(coeffs, dtype=np.float64).reshape(n_sections, 6))
    zi.setflags(write=False)
    return zi


def unit_steady_state(sos: np.ndarray) -> np.ndarray:
    """``scipy.signal.sosfilt_zi(sos)`` (n_sections, 2): the state of a unit constant input, cached by
    the coefficients' bytes (the solve costs ~0.4 ms, paid by every filter restarted at a steady state).
    Read-only; the same array as sosfilt_zi returns."""
    sos_arr = np.ascontiguousarray(sos, dtype=np.float64)
    return _unit_steady_state(sos_arr.tobytes(), sos_arr.shape[0])


class SosFilter:
    """Causal SOS filter that carries its state across calls to :meth:`process`.

    Input blocks are 1-D (n,) or 2-D (n, channels); each column is filtered independently along
    axis 0. The channel layout is fixed by the first block (or by :meth:`reset_steady_state`);
    a later block with a different layout raises ``ValueError``.
    """

    def __init__(self, sos: ArrayLike) -> None:
        sos_arr = np.array(sos, dtype=np.float64)
        if sos_arr.ndim != 2 or sos_arr.shape[1] != 6 or sos_arr.shape[0] < 1:
            raise ValueError(f"SosFilter: sos must have shape (n_sections, 6), got {sos_arr.shape}")
        if not np.all(np.isfinite(sos_arr)):
            raise ValueError("SosFilter: sos coefficients must be finite")
        if np.any(sos_arr[:, 3] == 0):
            raise ValueError("SosFilter: a0 of every section must be non-zero")
        self._sos = np.ascontiguousarray(sos_arr)  # private, writable: scipy's sosfilt needs a writable buffer
        self._k: np.ndarray | None = None  # kernel layout (channels, n_sections, 2)
        self._ndim = 0  # 1 or 2 once the layout is fixed

    @property
    def sos(self) -> np.ndarray:
        """The second-order sections (read-only view)."""
        view = self._sos.view()
        view.setflags(write=False)
        return view

    @property
    def state(self) -> np.ndarray | None:
        """Copy of the carried state in scipy's ``zi`` layout (n_sections, 2[, channels]); None at rest
        before the first block."""
        if self._k is None:
            return None
        if self._ndim == 1:
            return self._k[0].copy()
        return np.ascontiguousarray(np.moveaxis(self._k, 0, -1))

    @state.setter
    def state(self, zi: ArrayLike | None) -> None:
        if zi is None:
            self.reset()
            return
        z = np.array(zi, dtype=np.float64)
        if z.ndim not in (2, 3) or z.shape[:2] != (self._sos.shape[0], 2):
            raise ValueError(f"SosFilter.state: expected shape ({self._sos.shape[0]}, 2[, channels]), got {z.shape}")
        self._set_zi(z)

    def _set_zi(self, z: np.ndarray) -> None:
        if z.ndim == 2:
            self._ndim = 1
            self._k = np.ascontiguousarray(z[None])
        else:
            self._ndim = 2
            self._k = np.ascontiguousarray(np.moveaxis(z, -1, 0))

    def reset(self) -> None:
        """Back to rest (zero state); the channel layout is chosen again by the next block."""
        self._k = None
        self._ndim = 0

    def reset_steady_state(self, x0: ArrayLike) -> None:
        """Set the state as if the input had been constant ``x0`` forever (scipy.signal.sosfilt_zi).

        ``x0`` scalar for 1-D input, or a length-``channels`` vector for 2-D input. For a
        band-limited weighting (zero DC gain) a constant such as gravity then gives no output and
        no start-up transient.
        """
        zi1 = unit_steady_state(self._sos)  # (n_sections, 2), for unit constant input
        x = np.asarray(x0, dtype=np.float64)
        if not np.all(np.isfinite(x)):
            raise ValueError(f"SosFilter.reset_steady_state: x0 must be finite, got {x0!r}")
        if x.ndim == 0:
            self._set_zi(zi1 * float(x))
        elif x.ndim == 1:
            self._set_zi(zi1[:, :, None] * x[None, None, :])
        else:
            raise ValueError(f"SosFilter.reset_steady_state: x0 must be a scalar or 1-D, got shape {x.shape}")

    def process(self, x: ArrayLike) -> np.ndarray:
        """Filter one block (n,) or (n, channels) and carry the state; returns float64 of the same shape."""
        xa = np.asarray(x, dtype=np.float64)
        nd = xa.ndim
        if nd not in (1, 2):
            raise ValueError(f"SosFilter.process: expected a 1-D or 2-D (n, channels) block, got shape {xa.shape}")
        ch = 1 if nd == 1 else xa.shape[1]
        if self._k is None:
            self._k = np.zeros((ch, self._sos.shape[0], 2))
            self._ndim = nd
        elif self._ndim != nd or self._k.shape[0] != ch:
            raise ValueError(
                f"SosFilter.process: block shape {xa.shape} does not match the carried state "
                f"({self._k.shape[0]} channel(s), {self._ndim}-D; channel count changed, call reset())"
            )
        if xa.shape[0] == 0:
            return xa.copy()
        if _kernel is None:  # pragma: no cover
            y, zi = signal.sosfilt(self._sos, xa, axis=0, zi=self.state)
            self._set_zi(np.asarray(zi))
            return np.asarray(y)
        if nd == 1:
            buf = np.array(xa[None, :], dtype=np.float64, order="C")
            _kernel(self._sos, buf, self._k)
            return buf[0]
        buf = np.array(xa.T, dtype=np.float64, order="C")  # (channels, n), a copy filtered in place
        _kernel(self._sos, buf, self._k)
        return buf.T

    def copy(self) -> SosFilter:
        """Independent filter with the same coefficients and a copy of the current state."""
        new = SosFilter.__new__(SosFilter)
        new._sos = self._sos
        new._k = None if self._k is None else self._k.copy()
        new._ndim = self._ndim
        return new


class FilterRows:
    """Row c of a (channels, n) block through ``filters[c]`` (each in the 1-D layout, state carried):
    ``np.stack([f.process(x[c]) for c, f in enumerate(filters)])`` bit for bit, in one compiled pass
    over all rows (``native.SosChannels``: scipy.signal.sosfilt's arithmetic per channel, the channels
    advanced together, four per AVX vector: 3.0 -> 0.7 ms for 65536 samples of Wd, Wd, Wb). The filters keep their own state
    (``state``, ``reset``, ``reset_steady_state`` and ``process`` work on them as before)."""

    def __init__(self, filters: Sequence[SosFilter]) -> None:
        self.filters = tuple(filters)
        fast = SosChannels is not None and 1 <= len(self.filters) <= SOS_MAX_CHANNELS and all(
            f._sos.shape[0] <= SOS_MAX_SECTIONS and bool(np.all(f._sos[:, 3] == 1.0)) for f in self.filters)
        self._bank = SosChannels([f._sos for f in self.filters]) if fast else None

    def process(self, x: ArrayLike) -> np.ndarray:
        """Filter one (channels, n) block; returns a new float64 (channels, n) array."""
        xa = np.asarray(x, dtype=np.float64)
        filters = self.filters
        if xa.ndim != 2 or xa.shape[0] != len(filters):
            raise ValueError(f"FilterRows.process: expected a ({len(filters)}, n) block, got shape {xa.shape}")
        if self._bank is None:
            return np.stack([f.process(xa[c]) for c, f in enumerate(filters)])
        for f in filters:
            if f._k is None:
                f._k = np.zeros((1, f._sos.shape[0], 2))
                f._ndim = 1
            elif f._ndim != 1:
                raise ValueError("FilterRows.process: a filter carries a 2-D (n, channels) state; call reset() first")
        y = np.array(xa, dtype=np.float64, order="C")  # a copy, filtered in place
        self._bank.run(y, [f._k for f in filters])  # type: ignore[misc]
        return y
