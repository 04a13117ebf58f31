"""The soak's two memory figures (benchmarks/faults/faultkit.py; docs/notes/reliability.md, session 6):
``rss_growth`` (highest later sample against the median of the first 10 % after the warm-up) and
``rss_level_growth`` (median of the last 10 % against the same base). Oracles: closed forms of a flat
series with one spike, a linear ramp and a ramp that flattens."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks" / "faults"))
import faultkit as fk  # noqa: E402

MIB = 2**20


def test_a_transient_is_a_peak_not_a_level() -> None:
    s = [(float(t), 100 * MIB) for t in range(1000)]
    s[700] = (700.0, 110 * MIB)  # one sample 10 % high (a file split), gone at the next
    g, base, peak = fk.rss_growth(s, 100.0)
    lg, base2, end = fk.rss_level_growth(s, 100.0)
    assert (g, base, peak) == (pytest.approx(0.10), 100 * MIB, 110 * MIB)
    assert (lg, base2, end) == (0.0, 100 * MIB, 100 * MIB)


def test_a_creep_counts_in_full_even_when_it_flattens() -> None:
    # linear 100 -> 109.99 MiB over 1000 samples; warm-up 100 s leaves 900 samples, 90 at each end
    ramp = [(float(t), int((100 + 0.01 * t) * MIB)) for t in range(1000)]
    lg, base, end = fk.rss_level_growth(ramp, 100.0)
    # medians: sample 100 + 45 = 145 -> 101.45 MiB; sample 910 + 45 = 955 -> 109.55 MiB
    assert base == int(101.45 * MIB) and end == int(109.55 * MIB)
    assert lg == pytest.approx(109.55 / 101.45 - 1, abs=1e-6)
    # the same rise reached by t = 500 and flat after it: the end level still holds all of it
    flat_after = [(t, min(r, int(105 * MIB))) for t, r in ramp]
    lg2, base2, end2 = fk.rss_level_growth(flat_after, 100.0)
    assert end2 == int(105 * MIB) and lg2 == pytest.approx(105 / 101.45 - 1, abs=1e-6)
    assert fk.rss_growth(flat_after, 100.0)[0] == pytest.approx(lg2, abs=1e-9)
