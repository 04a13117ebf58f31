"""Coherent wheel-order lines (issue 7, session 14): a line the model lacks read on the residual
measured - H·simulated of one-window complex order spectra, where the track's content, the same
realisation in both runs (the model runs on the user's geometry), cancels.

Oracles, none computed by the code under test: the constructed measurement (the model's run through a
gain of 1.1, independent sensor noise, and a known sinusoid over chainage, cos(N·x/r + phi)); and the
trigonometric identity cos(x + phi) = cos(phi)·cos(x) + sin(phi)·cos(x + pi/2), which makes a line source
of any phase a real combination of two unit runs in quadrature. Synthetic fixtures as in
test_gap_signatures.py (band-limited noise at every position, 30 m/s ±4 %, r = 0.46 m: order 1 at 10.4 Hz).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_gap_signatures import FS, R0, T, V, X, _Backend, _base  # the shared synthetic fixtures

from comfort_nodes.diagnosis.candidates import BY_KEY, Context
from comfort_nodes.diagnosis.fit import COHERENT_MIN_DB
from comfort_nodes.diagnosis.holdout import split_mask
from comfort_nodes.diagnosis.recording import Recording

GAIN = 1.1  # the model-form error of the transmission, the same at every frequency


def _line(amplitude: float, phase: float, order: int = 1) -> np.ndarray:
    return amplitude * np.cos(order * (X + 10.25) / R0 + phase)


def _add_line(base: dict, line: np.ndarray) -> dict:
    """base plus a wheel-fixed line on the front bogie, 0.3 x at front_5m (a polygon seen through the car body)."""
    out = {p: a.copy() for p, a in base.items()}
    out["front_bogie"][:, 2] += line
    out["front_5m"][:, 2] += 0.3 * line
    return out


def _measured(base: dict, line: np.ndarray, seed: int = 11) -> dict:
    """The model's run with the line added, through GAIN, plus independent sensor noise (0.3 mg/sqrt(Hz))."""
    rng = np.random.default_rng(seed)
    return {p: GAIN * a + rng.normal(0, 3e-4 * np.sqrt(FS / 2), a.shape) for p, a in _add_line(base, line).items()}


def _ctx(meas_acc: dict, base_acc: dict) -> Context:
    meas = Recording(T, V, X, meas_acc, "meas")
    return Context(meas, Recording(T, V, X, base_acc, "base"), _Backend(), 300.0, split_mask(meas))


def test_order_one_line_under_the_track_content_is_seen_coherently() -> None:
    """A 5 mm/s² order-1 line under 50 mm/s² of broadband content: in the 48-revolution power spectra it
    adds < 2 dB (A²/2 = 1.25e-5 against ~5e-5 (m/s²)² of content in ±0.06 orders), so the power line
    table does not see it; the coherent residual does (> COHERENT_MIN_DB at order 1 over the front bogie,
    nowhere else; > 10 dB more than over the rear bogie), and the polygon's evidence names order 1 over the front bogie."""
    base = _base(0)
    ctx = _ctx(_measured(base, _line(0.005, 1.1)), base)
    assert not ctx.lines.seen
    co = ctx.coherent
    assert co.seen
    hits = {(int(i) + 1, co.positions[j]) for i, j in zip(*np.nonzero(co.entries), strict=True)}
    assert co.positions == ["front_bogie", "rear_bogie"]  # read over the bogies (no frame sensors here)
    assert hits == {(1, "front_bogie")}, hits  # where the line was put
    assert co.m0[0, 0] > co.m0[0, 1] + 10
    assert float(np.max(co.m0[1:])) < COHERENT_MIN_DB - 5  # noise entries: ~chi²(6)/6 over its median, max ~7 dB of ~50
    ev = BY_KEY["wheel_polygon"].evidence(ctx)
    assert ev.init["order"] == 1 and ev.init["bogie"] == ctx.bogies[0]
    assert ev.score > 0.5


def test_no_line_no_coherent_entry() -> None:
    """The model's run through the gain and independent noise, no line: the residual is noise (one window,
    no averaging: entries within a few dB), nothing reaches COHERENT_MIN_DB."""
    base = _base(0)
    for seed in range(11, 16):
        co = _ctx(_measured(base, np.zeros_like(X), seed), base).coherent
        assert not co.seen, (seed, float(np.max(co.m0)))


def test_quadrature_fit_recovers_amplitude_and_phase() -> None:
    """Measured line 5x the unit's (1 mm/s²) at phase 1.1 rad, through the gain 1.1: the fit from the unit
    runs at phases 0 and pi/2 returns scale 5 (H, read on the content around the line, carries the gain)
    and phase 1.1 rad. Tolerances 5 % and
    0.05 rad: the sensor noise in the line bins stands ~27 dB under the line (the residual's line entry,
    29 dB, less the median's 1.6 dB), i.e. ~4 % of its amplitude (without the noise the fit is exact to
    1e-4). The fitted run removes the
    coherent line (> 90 % of its dB), a rescaled model (x1.2 everywhere) nothing of it (H absorbs the
    rescaling), and a line of the right amplitude at the opposite phase makes it worse."""
    base = _base(0)
    ctx = _ctx(_measured(base, _line(0.005, 1.1)), base)
    co = ctx.coherent
    unit0 = Recording(T, V, X, _add_line(base, _line(0.001, 0.0)), "unit0")
    unit90 = Recording(T, V, X, _add_line(base, _line(0.001, np.pi / 2)), "unit90")
    scale, phase = co.fit_quadrature(1, unit0, unit90)
    assert scale == pytest.approx(5.0, rel=0.05)
    assert phase == pytest.approx(1.1, abs=0.05)
    fitted = Recording(T, V, X, _add_line(base, _line(0.001 * scale, phase)), "fitted")
    assert co.reduction(fitted) > 0.9
    rescaled = Recording(T, V, X, {p: 1.2 * a for p, a in base.items()}, "rescaled")
    assert abs(co.reduction(rescaled)) < 0.1
    opposite = Recording(T, V, X, _add_line(base, _line(0.005, 1.1 + np.pi)), "opposite")
    assert co.reduction(opposite) < 0.0



def test_order_one_polygon_of_0p055_mm_ranks_first() -> None:
    """Dev seed 11235, case 22 of the blind benchmark's generator: an order-1 polygon of 0.055 mm on
    wheelset 3 under ±15 % model-form noise (the smallest order-1 polygon of the dev seeds; order-1
    polygons of 0.06-0.20 mm were 8 of the 31 top-2 misses of the fresh blind runs of sessions 13 and 14).
    Its line at 2·pi·r is under the track's own content on the bogie frame in power spectra; added with
    its true parameters it removes nothing of the band-level distance (oracle share asserted < 0.03).
    Ranked first, order 1, on the rear bogie, amplitude within 10 % (the model-form error of the
    transmission is absorbed by H; 0.2 % at session 14)."""
    from comfort_nodes.diagnosis import benchmark as bm

    case = bm.make_case(22, 11235)
    true = case.hidden["wheel_polygon"]
    assert len(case.hidden) == 1 and true["order"] == 1 and true["amplitude_m"] < 0.06e-3
    r = bm.run_case(case, 11235, keep=True)
    assert r.oracle_share["wheel_polygon"] < 0.03
    assert r.ranking[0] == "wheel_polygon", r.ranking
    assert r.diagnosis is not None
    best = r.diagnosis.candidates[0]
    assert best.params["order"] == 1 and best.params["wheelset"] in (2, 3)
    assert best.params["amplitude_m"] == pytest.approx(true["amplitude_m"], rel=0.10)
