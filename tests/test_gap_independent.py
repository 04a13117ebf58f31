"""The gap diagnosis on recordings of an independent model (benchmarks/independent_model.py: FE-beam car
body, FRA track, frequency-domain solution; shares no code with track_sim's vehicle or the diagnosis'
reference model). The model is checked against closed forms first, then the diagnosis must name the
effects withheld from the user's scenario.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from conftest import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))

import gap_independent as gi  # noqa: E402
import independent_model as im  # noqa: E402


def test_free_free_beam_frequencies_match_euler_bernoulli() -> None:
    """Free-free Euler-Bernoulli beam: beta_n·L = 4.7300, 7.8532 (Blevins, Formulas for natural frequency
    and mode shape, table 8-1), so f2/f1 = (7.8532/4.7300)² = 2.7565; 12 Hermite elements: within 0.5 %."""
    beam = im.Beam(24.5, 34000.0)
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(beam.m, beam.k_unit)).real)
    assert abs(w2[0]) < 1e-6 * w2[2] and abs(w2[1]) < 1e-6 * w2[2]  # two rigid-body modes
    ratio = np.sqrt(w2[3] / w2[2])
    assert ratio == pytest.approx((7.8532 / 4.7300) ** 2, rel=5e-3)
    mu, length = 34000.0 / 24.5, 24.5
    assert np.sqrt(w2[2]) == pytest.approx(4.7300**2 / length**2 * np.sqrt(1.0 / mu), rel=5e-3)
    assert np.ones(beam.n)[0::2] @ beam.m[0::2, 0::2] @ np.ones(beam.n)[0::2] == pytest.approx(34000.0, rel=1e-9)


def test_polygon_line_at_its_wheel_order() -> None:
    """A polygon of order N shows at f = N·v/(2·pi·r0) in the independent model's output."""
    scn = im.BeamScenario(track_seed=3, route_length_m=1500.0)
    scn.polygons = [{"wheelset": 0, "order": 5, "amplitude_m": 2e-4, "phase": 0.0}]
    t = np.arange(0, 20, 1 / scn.fs_hz)
    rec = im.simulate(scn, t, np.full_like(t, 30.0), 300.0)
    from scipy import signal

    f, p = signal.welch(rec.acc["front_bogie"][:, 2], scn.fs_hz, nperseg=2048)
    f_poly = 5 * 30.0 / (2 * np.pi * scn.car.wheel_radius_m)
    band = (f > 20) & (f < 120)
    assert abs(f[band][np.argmax(p[band])] - f_poly) < 0.3


@pytest.mark.parametrize("case", ["long_wavelength+wheel_polygon", "flexible_modes",
                                  "long_wavelength+sensor_highpass"])  # a 1st-order RC piezo: not the diagnosis' form
def test_diagnosis_names_the_withheld_effects(case: str) -> None:
    r = gi.run_case(case, seed=0)
    assert r.top2, (r.ranking, r.identified)
    assert r.ranking[0] in r.hidden
    if "wheel_polygon" in r.hidden:
        truth, _, _ = gi.make_case(case, 0)
        assert r.params["wheel_polygon"]["order"] == truth.polygons[0]["order"]


def test_piezo_is_a_first_order_rc_high_pass() -> None:
    """The independent model's piezo: |H|² = (f/fc)² / (1 + (f/fc)²) (1st-order RC), and no gravity. H is
    estimated from the two runs (same track, same noise) by the H1 estimator, cross-spectrum over auto-spectrum."""
    from scipy import signal

    scn = im.BeamScenario(track_seed=3, route_length_m=1500.0)
    piezo = scn.copy()
    piezo.piezo_hz = 1.5
    t = np.arange(0, 30, 1 / scn.fs_hz)
    v = np.full_like(t, 30.0)
    a, b = (im.simulate(s, t, v, 300.0).acc["centre"][:, 2] for s in (scn, piezo))
    assert abs(np.mean(b)) < 0.01 < 9.0 < np.mean(a)
    f, paa = signal.csd(a - a.mean(), a - a.mean(), scn.fs_hz, nperseg=4096)
    _, pab = signal.csd(a - a.mean(), b, scn.fs_hz, nperseg=4096)
    sel = (f > 0.7) & (f < 3.0)
    r = (f[sel] / 1.5) ** 2
    assert np.allclose(np.abs(pab[sel] / paa[sel]) ** 2, r / (1 + r), rtol=0.1)
