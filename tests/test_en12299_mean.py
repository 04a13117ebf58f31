"""EN 12299 mean comfort: percentile rule, N_MV (seed 004 eq. 3.18), N_VA, N_VD, P_DE, P_CT, classes.

Oracles: hand computation of the formulas in weightings.md / seed 004 eq. 3.18, hand-computed
percentiles, seed 004 Table 2.1 applied to the seed's own result tables, and ISO 8041-1 Annex B
weighting factors for sines (5 s RMS of A·sin = A·|W(f)|/√2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from comfort_nodes.pipeline import ComfortPipeline, NmvBlock, PipelineConfig
from comfort_nodes.statistics.en12299 import (
    PCT_SEATED,
    PCT_STANDING,
    PdeConstants,
    comfort_class_cc,
    comfort_class_n,
    comfort_classes_cc,
    n_mv,
    n_va,
    n_vd,
    p_ct,
    p_de,
)
from comfort_nodes.statistics.percentile import percentile

VALUES_1_TO_60 = np.arange(1.0, 61.0)[::-1].copy()  # deliberately unsorted


def test_percentile_rules_by_hand() -> None:
    # linear (numpy type 7): h = 0.95·59 = 56.05 -> x_56 + 0.05·(x_57 − x_56) = 57 + 0.05
    assert percentile(VALUES_1_TO_60, 95, "linear") == pytest.approx(57.05, abs=1e-12)
    # nearest rank: ceil(0.95·60) = 57th smallest = 57
    assert percentile(VALUES_1_TO_60, 95, "nearest_rank") == 57.0
    # median of 1..60: linear 30.5; nearest rank ceil(30) = 30th = 30
    assert percentile(VALUES_1_TO_60, 50, "linear") == pytest.approx(30.5, abs=1e-12)
    assert percentile(VALUES_1_TO_60, 50, "nearest_rank") == 30.0
    with pytest.raises(ValueError, match="rule"):
        percentile(VALUES_1_TO_60, 95, "hazen")


def test_n_mv_formula_by_hand() -> None:
    # seed 004 eq. 3.18: 6·sqrt(0.1² + 0.2² + 0.2²) = 6·0.3 = 1.8
    assert n_mv(0.1, 0.2, 0.2) == pytest.approx(1.8, rel=1e-15)
    # N_VA = 4·0.1 + 2·sqrt(0.3² + 0.4²) + 4·0.05 = 0.4 + 1.0 + 0.2
    assert n_va(0.1, 0.3, 0.4, 0.05) == pytest.approx(1.6, rel=1e-15)
    # N_VD = 3·sqrt(16·0.05² + 4·0.1² + 0.2²) + 5·0.1 = 3·sqrt(0.04+0.04+0.04) + 0.5
    assert n_vd(0.05, 0.1, 0.2, 0.1) == pytest.approx(3 * math.sqrt(0.12) + 0.5, rel=1e-15)


def test_pde_pct_constants_by_hand() -> None:
    # P_DE = 16.62·2 + 27.01·1 − 37 = 23.25 %
    assert p_de(2.0, 1.0) == pytest.approx((23.25, 23.25))
    assert p_de(0.5, 0.0) == (0.0, pytest.approx(16.62 * 0.5 - 37.0))
    assert p_de(1.0, -1.0, PdeConstants(a=1, b=1, c=0)) == (2.0, 2.0)
    # standing: max(28.54·0.5 + 20.69·0.4 − 11.1, 0) + 0.185·2^2.283
    assert p_ct(0.5, 0.4, 2.0, PCT_STANDING) == pytest.approx(28.54 * 0.5 + 20.69 * 0.4 - 11.1 + 0.185 * 2 ** 2.283)
    assert p_ct(0.1, 0.1, 0.0, PCT_SEATED) == 0.0


@pytest.mark.parametrize("value,cls", [
    # seed 004 Table 2.1 scale applied to the seed's result tables
    (1.45, "very comfortable"),
    (1.87, "comfortable"),      # Table 4.3, 30 km/h with polygonal wheel
    (2.86, "medium"),           # Table 4.1, 0.1 mm amplitude
    (3.01, "medium"),           # Table 4.1, 0.3 mm amplitude
    (4.07, "uncomfortable"),    # Table 4.9, 6th order at 70 km/h
    (4.5, "very uncomfortable"),
    (1.5, "comfortable"), (2.5, "medium"), (3.5, "uncomfortable"),
])
def test_comfort_classes(value: float, cls: str) -> None:
    assert comfort_class_n(value) == cls


def test_cc_classes() -> None:
    assert [comfort_class_cc(v) for v in (0.1, 0.2, 0.35, 0.4)] == [
        "very comfortable", "comfortable", "medium", "less comfortable"]
    # the array form: the same class for every value, at and either side of each bound (upper exclusive)
    vals = [0.0, 0.1, np.nextafter(0.2, 0.0), 0.2, np.nextafter(0.2, 1.0), 0.3, 0.35, 0.4, 7.0, np.inf, -np.inf, np.nan]
    assert comfort_classes_cc(np.array(vals)) == [comfort_class_cc(float(v)) for v in vals]


def test_pipeline_n_mv_of_sines_matches_annex_b() -> None:
    """1 Hz sines: each 5 s RMS is A·|W(1 Hz)|/√2 with Annex B Wd(1 Hz)=1.011, Wb(1 Hz)=0.3853,
    so every a_95 and N_MV follow in closed form (block 0 holds the start transient: skipped)."""
    fs = 200.0
    n = int(fs * 90)
    t_ns = np.arange(n, dtype=np.int64) * 5_000_000
    s = np.sin(2 * np.pi * 1.0 * np.arange(n) / fs)
    amp = np.array([0.1, 0.2, 0.3])
    acc = s[:, None] * amp[None, :]
    acc[:, 2] += 9.81
    pipe = ComfortPipeline(PipelineConfig(fs_hz=fs, block_windows=6, events=()))
    blocks = [o for o in pipe.push("centre", t_ns, acc) if isinstance(o, NmvBlock)]
    assert len(blocks) == 3
    w = np.array([1.011, 1.011, 0.3853])
    a = amp * w / math.sqrt(2)
    expect = 6 * math.sqrt(float(np.sum(a ** 2)))
    for b in blocks[1:]:
        assert b.valid
        np.testing.assert_allclose([b.a95_x, b.a95_y, b.a95_z], a, rtol=3e-3)
        assert b.n_mv == pytest.approx(expect, rel=3e-3)
        assert b.comfort_class == comfort_class_n(expect)
    assert pipe.summary().positions["centre"].n_mv_run == pytest.approx(expect, rel=3e-3)


@pytest.mark.parametrize("rule", ["linear", "nearest_rank"])
def test_block_is_60_non_overlapping_windows_with_documented_percentile(rule: str) -> None:
    """Default config: block 0 = the 60 non-overlapping 5 s windows starting at 0, 5, ..., 295 s
    (every 5th C_C window of the 1 s hop); a_95 is their 95th percentile by the documented rule,
    recomputed here by hand from the sorted values."""
    fs = 200.0
    n = int(fs * 310)
    rng = np.random.default_rng(4)
    t_ns = np.arange(n, dtype=np.int64) * 5_000_000
    ts = np.arange(n) / fs
    acc = rng.normal(size=(n, 3)) * (0.05 + 0.1 * (1 + np.sin(2 * np.pi * ts / 97.0)))[:, None]
    acc[:, 2] += 9.81
    out = ComfortPipeline(PipelineConfig(fs_hz=fs, events=(), percentile_rule=rule)).push("p", t_ns, acc)
    from comfort_nodes.pipeline import ComfortWindow

    ws = [o for o in out if isinstance(o, ComfortWindow)]
    (b,) = [o for o in out if isinstance(o, NmvBlock)]
    sel = [w for w in ws if w.index % 5 == 0 and w.index < 300]
    assert len(sel) == 60 and sel[0].t_start_ns == 0 and sel[-1].t_end_ns == t_ns[60000 - 1]
    assert (b.t_start_ns, b.t_end_ns) == (0, int(t_ns[60000 - 1]))
    for f, a95 in (("cc_x", b.a95_x), ("cc_y", b.a95_y), ("cc_z", b.a95_z)):
        v = np.sort([getattr(w, f) for w in sel])
        hand = v[56] + 0.05 * (v[57] - v[56]) if rule == "linear" else v[56]
        assert a95 == pytest.approx(hand, rel=1e-12)
    assert b.n_mv == pytest.approx(n_mv(b.a95_x, b.a95_y, b.a95_z), rel=1e-15)
