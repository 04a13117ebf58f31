"""The compiled one-pass MTVV update (iso2631.running_ms_max) against the streaming classes it
replaces in the pipeline (bit for bit, any split, NaN fed as 0, masks) and against the closed form
of a sine (ISO 2631-1 eq. 2 and 3: a steady sine of amplitude A has running RMS A/sqrt(2))."""

from __future__ import annotations

import numpy as np
import pytest

from comfort_nodes.statistics.iso2631 import ExponentialRunningRms, LinearRunningRms, running_ms_max


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_running_ms_max_equals_process_ms(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 5000
    x = rng.normal(size=(3, n)) * rng.uniform(0.1, 2.0, (3, 1))
    if seed:
        x[:, rng.integers(0, n, 7)] = np.nan
    ok = rng.random(n) > 0.05 if seed == 2 else None
    lin, ex = LinearRunningRms(200.0), ExponentialRunningRms(200.0)
    rl, rx = LinearRunningRms(200.0), ExponentialRunningRms(200.0)
    a = 0
    while a < n:
        b = min(n, a + int(rng.integers(1, 700)))  # blocks shorter and longer than the 200-sample window
        got = running_ms_max(lin, ex, x[:, a:b], None if ok is None else ok[a:b])
        xi = np.where(np.isfinite(x[:, a:b]), x[:, a:b], 0.0).T
        ml, me = rl.process_ms(xi), rx.process_ms(xi)
        sel = slice(None) if ok is None else ok[a:b]
        if ok is None or ok[a:b].any():
            assert got is not None
            np.testing.assert_array_equal(got[0], ml[sel].max(axis=0))
            np.testing.assert_array_equal(got[1], me[sel].max(axis=0))
        else:
            assert got is None
        a = b
    np.testing.assert_array_equal(lin._tail, rl._tail)
    np.testing.assert_array_equal(lin._sum, rl._sum)
    np.testing.assert_array_equal(ex._zi, rx._zi)


def test_running_ms_max_sine_closed_form() -> None:
    fs, f, amp = 200.0, 5.0, 0.7
    t = np.arange(int(60 * fs)) / fs
    x = np.vstack([amp * np.sin(2 * np.pi * f * t)] * 3)
    got = running_ms_max(LinearRunningRms(fs), ExponentialRunningRms(fs), x)
    assert got is not None
    # linear, 1 s = 5 whole periods: exactly A^2/2 once the window is full (rounding only)
    assert np.allclose(np.sqrt(got[0]), amp / np.sqrt(2), rtol=1e-9)
    # exponential, tau = 1 s: the steady state ripples about A^2/2 by A^2/2 / sqrt(1 + (2 w tau)^2) (2 w tau = 63)
    ripple = 1 / np.sqrt(1 + (4 * np.pi * f) ** 2)
    assert np.all(np.abs(got[1] / (amp**2 / 2) - 1) <= 1.05 * ripple)
