"""The wheel-order line objective (issue 7, session 8): a polygonised wheel is ranked on the line it
is seen by, not on the one-third-octave band levels in which it is one line in one band of ~25.

Oracles, none computed by the code under test: (1) powers of uncorrelated contributions add, so a
sinusoid of amplitude A over the same background as a unit sinusoid A_u raises the line power by
(A/A_u)² times as much (the fitted alpha); (2) two independent realisations of the same broadband
process have no line, whatever their estimation noise; (3) the constructed truth of the reference
model: the hidden polygon (order, wheelset) put in by the test, and its share of the band-level
distance computed by simulating the user's model with the true polygon added.
Synthetic fixtures as in test_gap_signatures.py (band-limited noise, lines).
"""

from __future__ import annotations

import numpy as np
import pytest
from test_gap_signatures import FS, R0, T, V, X, _Backend, _base  # the shared synthetic fixtures

from comfort_nodes.diagnosis import surrogate as sg
from comfort_nodes.diagnosis.backend import SurrogateBackend
from comfort_nodes.diagnosis.candidates import Context
from comfort_nodes.diagnosis.diagnose import diagnose
from comfort_nodes.diagnosis.fit import LINE_MIN_DB, Objective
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
def _runs(polygon: dict | None, speed: float, seed: int) -> tuple[Recording, sg.SurrogateScenario, sg.SurrogateScenario]:
    """'measured' run of the reference model with every vehicle parameter off by up to ±15 % (model-form
    noise, as in the blind benchmark), ±4 % speed variation and, when given, a hidden polygon; the user's
    scenario is the nominal model."""
    rng = np.random.default_rng(seed)
    user = sg.SurrogateScenario(track_seed=int(rng.integers(1, 10**6)), route_length_m=3000.0)
    truth = user.copy()
    for name in sg.PERTURBABLE:
        setattr(truth.vehicle, name, getattr(truth.vehicle, name) * float(rng.uniform(0.85, 1.15)))
    if polygon:
        truth.effects.polygons = [polygon]
    t = np.arange(0, 40.0, 1 / FS)
    v = speed * (1 + 0.04 * np.sin(2 * np.pi * t / 41.0))
    return sg.simulate(truth, t, v, 600.0, noise_seed=seed, name="measured"), user, truth


def _band_share(meas: Recording, user: sg.SurrogateScenario, truth: sg.SurrogateScenario) -> float:
    """Share of the band-level distance (fitting part) that the hidden effects with their true parameters
    remove from the user's model: (D_user - D_user+true effects) / D_user."""
    obj = Objective(meas, split_mask(meas))
    x0 = float(meas.chainage_m[0])
    oracle = user.copy()
    oracle.effects = truth.effects
    d_user = obj(SurrogateBackend(user).simulate({}, meas.t_s, meas.speed_mps, x0))
    return float(1 - obj(SurrogateBackend(oracle).simulate({}, meas.t_s, meas.speed_mps, x0)) / d_user)
