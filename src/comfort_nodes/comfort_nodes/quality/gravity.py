"""Gravity removal without a start-up transient (REP 145: a resting IMU reads +9.81 m/s² on z).

Two tools:

- Weighted channels (C_C, N_MV, ISO 2631): every EN 12299 / ISO 2631 weighting has the
  band-limiting high-pass (f1 = 0.4 Hz), so its DC gain is zero and gravity never reaches the
  output *in steady state*. Started from rest, the 9.81 m/s² step rings through the high-pass
  (~0.8 m/s² RMS in the first 5 s, weightings.md). :func:`start_at_steady_state` therefore sets the
  filter state to the steady state of the first sample (``SosFilter.reset_steady_state``): a
  constant input then gives an output of exactly zero (to rounding) from the first sample on.
- Unweighted channels (discrete-event peaks of raw acceleration, seed 003): :class:`LowPassGravity`
  subtracts a running low-pass estimate (2nd-order Butterworth, ``fc_hz`` default 0.1 Hz,
  also started at the steady state of the first sample). It removes gravity and slow tilt; it
  also removes quasi-static components below ~fc_hz (e.g. curving acceleration held for tens of
  seconds), which is stated wherever the unweighted channel is used.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Protocol

import numpy as np
from scipy import signal

__all__ = ["SteadyStateFilter", "start_at_steady_state", "LowPassGravity", "G_MPS2"]

G_MPS2 = 9.80665
"""Standard gravity (m/s²)."""


class SteadyStateFilter(Protocol):
    """What gravity removal needs of a filter (``comfort_nodes.weighting.SosFilter`` has it)."""

    def reset_steady_state(self, x0: float | np.ndarray) -> None:
        """Set the state to the steady state of a constant input x0."""


def start_at_steady_state(filt: SteadyStateFilter, x0: float | np.ndarray) -> None:
    """Initialise ``filt`` as if ``x0`` had been applied for ever: no start-up transient."""
    filt.reset_steady_state(x0)


@lru_cache(maxsize=64)
def _design(order: int, fc_hz: float, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """(sos, sosfilt_zi of sos) of the Butterworth low-pass, read-only (designed once per rate)."""
    sos = signal.butter(order, fc_hz, btype="low", fs=fs_hz, output="sos")
    zi = signal.sosfilt_zi(sos)
    sos.setflags(write=False)
    zi.setflags(write=False)
    return sos, zi


class LowPassGravity:
    """x − lowpass(x): running gravity (and slow tilt) estimate subtracted, per channel.

    ``remove(x)`` takes (n, channels) and carries the state across calls, so any split of the
    stream gives the same output bit for bit. ``restart(x0)`` re-initialises the estimate at x0
    (used after non-finite samples or time gaps).
    """

    def __init__(self, fs_hz: float, channels: int, fc_hz: float = 0.1, order: int = 2) -> None:
        if not 0 < fc_hz < fs_hz / 2:
            raise ValueError(f"gravity low-pass fc_hz={fc_hz} must be in (0, fs/2={fs_hz / 2})")
        sos, zi = _design(int(order), float(fc_hz), float(fs_hz))
        self.sos = sos.copy()  # writable: scipy's sosfilt rejects read-only coefficient arrays
        self._zi_unit = zi  # (n_sections, 2) for a unit step
        self.channels = int(channels)
        self._zi: np.ndarray | None = None

    def restart(self, x0: np.ndarray) -> None:
        """Steady state of a constant input x0 (channels,)."""
        x0 = np.asarray(x0, dtype=float).reshape(self.channels)
        self._zi = self._zi_unit[:, None, :] * x0[None, :, None]  # (sections, channels, 2)

    def estimate(self, x: np.ndarray) -> np.ndarray:
        """Low-pass gravity estimate (n, channels)."""
        xa = np.asarray(x, dtype=float)
        if xa.shape[0] == 0:
            return np.zeros_like(xa)
        if self._zi is None:
            self.restart(xa[0])
        assert self._zi is not None
        y, zf = signal.sosfilt(self.sos, xa.T, axis=-1, zi=self._zi)
        self._zi = zf
        return np.asarray(y.T)

    def remove(self, x: np.ndarray) -> np.ndarray:
        """x minus the running gravity estimate (n, channels)."""
        xa = np.asarray(x, dtype=float)
        return xa - self.estimate(xa)
