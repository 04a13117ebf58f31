"""The wheel-order line objective (issue 7, session 8): a polygonised wheel is ranked on the line it
is seen by, not on the one-third-octave band levels in which it is one line in one band of ~25.

Oracles, none computed by the code under test: (1) powers of uncorrelated contributions add, so a
sinusoid of amplitude A over the same background as a unit sinusoid A_u raises the line power by
(A/A_u)² times as much (the fitted alpha); (2) two independent realisations of the same broadband
process have no line, whatever their estimation noise; (3) the constructed truth of the reference
model (the blind benchmark's case generator, dev seed 5): the hidden effect and its parameters, and its
share of the band-level distance, from simulating the user's model with the true effect added.
The benchmark cases are read with the car-body floor IMUs only (``frame_sensors=False``): that is the
recording the line objective exists for; on a bogie frame (session 12) case 5/35's polygon is plain in
the band levels too (oracle share 0.49 against 0.014 on the floor).
Synthetic fixtures as in test_gap_signatures.py (band-limited noise, lines).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_gap_signatures import R0, T, V, X, _Backend, _base  # the shared synthetic fixtures

from comfort_nodes.diagnosis import benchmark as bm
from comfort_nodes.diagnosis.candidates import Context
from comfort_nodes.diagnosis.fit import LINE_MIN_DB
from comfort_nodes.diagnosis.holdout import split_mask
from comfort_nodes.diagnosis.recording import Recording


def _ctx(meas_acc: dict, base_acc: dict) -> Context:
    meas = Recording(T, V, X, meas_acc, "meas")
    return Context(meas, Recording(T, V, X, base_acc, "base"), _Backend(), 300.0, split_mask(meas))


def _with_line(base: dict, amplitude: float, order: int = 5) -> dict:
    """base plus a wheel-fixed line (follows the wheel angle of the front bogie's leading wheelset) on the
    front bogie, 0.3x at front_5m: the pattern of a polygon seen through the car body."""
    line = amplitude * np.sin(order * (X + 10.25) / R0)
    out = {p: a.copy() for p, a in base.items()}
    out["front_bogie"][:, 2] += line
    out["front_5m"][:, 2] += 0.3 * line
    return out


def test_line_fit_recovers_the_power_ratio() -> None:
    """alpha = (A / A_u)² = 4 for a line twice the unit's amplitude over the same background. Tolerance
    15 %: the line-noise cross terms in the 5-bin line sum (background 30-40 dB below the line at 52 Hz)
    leave a few per cent; the Welch average (7 segments) does not enter, the background being the same
    realisation in all three runs. The mismatch table is zero off the line, so the fitted amplitude
    removes nearly all of the line distance (> 90 %)."""
    base = _base(0)
    ctx = _ctx(_with_line(base, 0.08), base)
    lo = ctx.lines
    assert lo.seen and lo.max_order == 10  # orders up to the 112 Hz band edge at 30 m/s: 112·2·pi·r/v = 10.8
    i, j = np.unravel_index(int(np.argmax(lo.m0)), lo.m0.shape)
    assert (i + 1, lo.positions[j]) == (5, "front_bogie")
    unit = Recording(T, V, X, _with_line(base, 0.04), "unit")
    alpha = lo.fit_additive(unit)
    assert alpha == pytest.approx(4.0, rel=0.15)
    fitted = Recording(T, V, X, _with_line(base, 0.04 * np.sqrt(alpha)), "fitted")
    assert lo.reduction(fitted) > 0.9


def test_no_line_is_not_seen() -> None:
    """Two independent realisations of the same broadband process (another seed of the fixture, every
    position and axis): the prominence mismatch is estimation noise only (~1.4 dB rms per entry for
    two 7-segment Welch estimates of a 5-bin line against a ~90-bin median), below LINE_MIN_DB = 6 dB
    (> 4 sigma) in all 5 x 50 entries, so the line objective does not count."""
    base = _base(0)
    for seed in range(1, 6):
        lo = _ctx(_base(seed), base).lines
        assert not lo.seen, (seed, float(np.max(lo.m0)))
        assert float(np.max(lo.m0)) < LINE_MIN_DB


# ------------------------------------------------------------------ the reference model, constructed truth
def test_polygon_with_a_tiny_band_share_ranks_first() -> None:
    """Dev seed 5, case 35 of the blind benchmark's generator: an order-7 polygon of 0.11 mm on wheelset 3
    (rear bogie) at 25.7 m/s (f = 7·v/(2·pi·r0) = 62 Hz) under ±15 % model-form noise. Added with its true
    parameters it removes 1.4 % of the band-level distance (the benchmark's oracle share; asserted < 3 %
    so the case stays the one the band objective cannot see), and before session 8 a payload x0.88 fit
    ranked first. Its line stands 16 dB out of its neighbourhood over the rear bogie: ranked first, the
    order exact, a wheelset of the rear bogie."""
    case = bm.make_case(35, 5, frame_sensors=False)
    assert case.hidden["wheel_polygon"]["order"] == 7 and len(case.hidden) == 1
    r = bm.run_case(case, 5, keep=True)
    assert r.oracle_share["wheel_polygon"] < 0.03
    assert r.ranking[0] == "wheel_polygon", r.ranking
    assert r.diagnosis is not None
    best = r.diagnosis.candidates[0]
    assert best.params["order"] == 7 and best.params["wheelset"] in (2, 3)


def test_mode_just_off_a_wheel_order_is_no_polygon() -> None:
    """Dev seed 5, case 28: a piezo high-pass alone; the truth's bending mode (model-form noise) sits at
    9.6 Hz = wheel order 1.00 at 27.7 m/s and the model's at 10.5 Hz, so order 1 stands 9-11 dB more out
    of its neighbourhood than in the model at every position, with only 4-5 dB more power: power moved
    onto the line, none added. The line objective must not count (polygon ranked second with it),
    the high-pass first."""
    case = bm.make_case(28, 5, frame_sensors=False)
    assert set(case.hidden) == {"sensor_highpass"}
    r = bm.run_case(case, 5)
    assert r.ranking[0] == "sensor_highpass"
    assert "wheel_polygon" not in r.ranking[:2], r.ranking


def test_missing_mode_on_a_wheel_order_is_the_mode() -> None:
    """Dev seed 7, case 33: a bending mode missing from the model (10.44 Hz, zeta 0.037) at 28.9 m/s,
    i.e. on wheel order 2·pi·r0·f/v = 1.04: order 1 stands out 14 dB more than in the model, with as much
    more power, so the line objective counts. The fitted mode explains that line at the centre and the
    ends (its antinodes) better than a polygon on one wheelset; the polygon is credited only what the
    mode does not explain (diagnose.line_credit), and the mode ranks first (with the line credited in
    full the polygon ranked first)."""
    case = bm.make_case(33, 7, frame_sensors=False)
    assert set(case.hidden) == {"flexible_modes"}
    r = bm.run_case(case, 7)
    assert r.ranking[0] == "flexible_modes", r.ranking
