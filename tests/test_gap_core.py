"""Gap diagnosis core on arrays: alignment, weighting, bands, sections, events, fits, measures.

Oracles: closed forms (constant-acceleration chainage, a sine's band level and weighted RMS, an
imposed chainage shift, exact power sums), the weighting values of /work/shared/reference/weightings.md
(ISO 8041 analog formula at 100 rad/s: Wb 0.8126, Wd 0.1261; tolerance 5e-4 relative as stated there).
"""

from __future__ import annotations

import numpy as np
import pytest

from comfort_nodes.diagnosis.align import chainage_from_speed, find_offset
from comfort_nodes.diagnosis.fit import apply_highpass, apply_misalignment, fit_additive, search_log
from comfort_nodes.diagnosis.localise import (
    band_gap,
    event_gap,
    nmv,
    section_gap,
    spectra,
    third_octave_bands,
    weight_signal,
    weighting_response,
)
from comfort_nodes.diagnosis.recording import Recording
from comfort_nodes.diagnosis.shrink import gap_measures

FS = 256.0


def _rec(acc: dict, v: float = 20.0, x0: float = 0.0, n: int | None = None) -> Recording:
    n = n or len(next(iter(acc.values())))
    t = np.arange(n) / FS
    return Recording(t, np.full(n, v), x0 + v * t, acc)


def test_chainage_constant_acceleration() -> None:
    t = np.linspace(0, 10, 2001)
    v = 5.0 + 0.8 * t
    x = chainage_from_speed(t, v, 100.0)
    assert np.allclose(x, 100.0 + 5.0 * t + 0.4 * t**2, atol=1e-9)  # trapezoid exact for linear v


def test_chainage_rejects_backward_time() -> None:
    with pytest.raises(ValueError, match="not increasing"):
        chainage_from_speed(np.array([0.0, 1.0, 0.5]), np.ones(3))


def test_find_offset_recovers_imposed_shift() -> None:
    rng = np.random.default_rng(3)
    dx = 0.05
    track = np.cumsum(rng.normal(size=int(3000 / dx))) * 1e-3
    grid = np.arange(len(track)) * dx
    v, n = 25.0, int(60 * FS)
    t = np.arange(n) / FS
    x_true = 400.0 + v * t
    sig = np.interp(x_true, grid, track)
    acc = np.gradient(np.gradient(sig, t), t)
    a3 = np.column_stack([np.zeros(n), np.zeros(n), acc + 9.81])
    meas = Recording(t, np.full(n, v), x_true - 17.3, {"centre": a3})  # odometer reads 17.3 m short
    sim = Recording(t, np.full(n, v), x_true, {"centre": a3 + rng.normal(0, 0.05 * acc.std(), a3.shape)})
    al = find_offset(meas, sim)
    assert al.offset_m == pytest.approx(17.3, abs=0.1)
    assert al.quality == "good"


def test_weighting_matches_reference_values() -> None:
    f = 100 / (2 * np.pi)
    assert abs(weighting_response(np.array([f]), "Wb")[0]) == pytest.approx(0.8126, rel=5e-4)
    assert abs(weighting_response(np.array([f]), "Wd")[0]) == pytest.approx(0.1261, rel=5e-4)


def test_third_octave_centres() -> None:
    fc, lo, hi = third_octave_bands(0.5, 80.0)
    assert fc[0] == pytest.approx(0.501, rel=1e-3) and fc[-1] == pytest.approx(79.43, rel=1e-3)
    assert np.allclose(hi / lo, 10**0.1)


def test_band_gap_of_sines_and_weighted_rms() -> None:
    n = int(64 * FS)
    t = np.arange(n) / FS
    f0 = 10.0  # centre of a band
    am, as_ = 0.2, 0.1
    z = lambda a: np.column_stack([np.zeros(n), np.zeros(n), 9.81 + a * np.sin(2 * np.pi * f0 * t)])  # noqa: E731
    rng = np.random.default_rng(0)
    bg = rng.normal(0, 1e-4, (n, 3))
    meas, sim = _rec({"centre": z(am) + bg}), _rec({"centre": z(as_) + bg})
    g = band_gap(spectra(meas), spectra(sim))
    k = int(np.argmin(np.abs(g.fc_hz - f0)))
    assert g.level_db["centre"][k, 2] == pytest.approx(20 * np.log10(am / as_), abs=0.1)
    assert g.share["centre"][k, 2] == pytest.approx(1.0, abs=0.02)
    assert g.wavelength_m[k] == pytest.approx(20.0 / g.fc_hz[k])
    w = abs(weighting_response(np.array([f0]), "Wb")[0])
    assert g.weighted_rms_meas["centre"][2] == pytest.approx(am / np.sqrt(2) * w, rel=0.02)
    # time-domain weighting agrees with the analog gain on a steady sine
    y = weight_signal(am * np.sin(2 * np.pi * f0 * t), FS, "Wb")[n // 4: -n // 4]
    assert np.sqrt(np.mean(y**2)) == pytest.approx(am / np.sqrt(2) * w, rel=0.01)
    # N_MV of a steady signal: 6 · a_z,P95 with all 5 s windows equal
    aw = np.column_stack([np.zeros(n), np.zeros(n), weight_signal(am * np.sin(2 * np.pi * f0 * t), FS, "Wb")])
    assert nmv(aw[int(5 * FS):-int(5 * FS)], FS) == pytest.approx(6 * am / np.sqrt(2) * w, rel=0.02)


def test_sections_and_events_locate_a_local_defect() -> None:
    rng = np.random.default_rng(1)
    n = int(50 * FS)
    base = rng.normal(0, 0.02, (n, 3))
    base[:, 2] += 9.81
    meas_a = base.copy()
    i0 = int(20.0 * FS)  # at 20 m/s: chainage 400 m
    meas_a[i0:i0 + 8, 2] += np.hanning(8) * 1.5  # an impact only in the measurement
    meas, sim = _rec({"centre": meas_a}), _rec({"centre": base})
    sec = section_gap(meas, sim, 100.0)
    d = sec.rms_meas["centre"][:, 2] - sec.rms_sim["centre"][:, 2]
    assert sec.start_m[int(np.argmax(d))] == pytest.approx(400.0)
    ev = event_gap(meas, sim)
    only = [e for e in ev.events if e.source == "measured_only" and e.axis == "z"]
    assert len(only) == 1 and only[0].chainage_m == pytest.approx(400.0, abs=1.0)


def test_fit_additive_exact_power_sum() -> None:
    rng = np.random.default_rng(2)
    p0 = rng.uniform(1, 2, (3, 20, 2))
    p1 = rng.uniform(0, 1, (3, 20, 2))
    alpha, d = fit_additive(p0 + 0.37 * p1, p0, p1)
    assert alpha == pytest.approx(0.37, rel=1e-3) and d < 1e-3


def test_search_log_finds_minimum() -> None:
    x, fx = search_log(lambda x: (np.log(x) - np.log(1.7)) ** 2, 0.3, 4.0)
    assert x == pytest.approx(1.7, rel=0.02) and fx < 1e-3


def test_misalignment_is_a_rotation() -> None:
    a = np.column_stack([np.zeros(32), np.full(32, 0.1), np.full(32, 9.81)])
    r = apply_misalignment(_rec({"centre": a}), 0.05)
    b = r.acc["centre"]
    assert np.allclose(np.hypot(b[:, 1], b[:, 2]), np.hypot(0.1, 9.81))
    assert b[0, 1] == pytest.approx(0.1 * np.cos(0.05) + 9.81 * np.sin(0.05))


def test_gap_measures_identity_and_scaling() -> None:
    rng = np.random.default_rng(4)
    a = rng.normal(0, 0.1, (int(40 * FS), 3))
    m = gap_measures(_rec({"centre": a}), _rec({"centre": a}))
    assert m["band_db"] == pytest.approx(0.0, abs=1e-9) and m["rms_rel_err"] == pytest.approx(0.0, abs=1e-12)
    assert m["cc_corr"] == pytest.approx(1.0)
    m2 = gap_measures(_rec({"centre": a}), _rec({"centre": 2 * a}))
    assert m2["band_db"] == pytest.approx(20 * np.log10(2), abs=1e-6)  # every band 6.02 dB up
    assert m2["rms_rel_err"] == pytest.approx(1.0, rel=1e-9)


def test_recording_rejects_nan_with_time() -> None:
    a = np.zeros((100, 3))
    a[50, 1] = np.nan
    with pytest.raises(ValueError, match=r"/imu/centre has NaN/Inf at t = 0.195"):
        _rec({"centre": a})


def test_piezo_highpass_of_a_running_sensor_has_no_start_up_ring() -> None:
    # a sensor powered before the record: gravity in steady state (output 0 from the first sample, not a
    # 9.81 m/s² step ringing for ~1/(2 pi fc) s); a tone at 4 fc passes with the 2nd-order Butterworth gain
    # |H|² = (f/fc)^4 / (1 + (f/fc)^4) (closed form)
    fc, f = 1.5, 6.0
    t = np.arange(int(60 * FS)) / FS
    z = 9.81 + 0.1 * np.sin(2 * np.pi * f * t)
    acc = np.column_stack([np.zeros_like(t), np.zeros_like(t), z])
    out = apply_highpass(_rec({"centre": acc}), fc).acc["centre"][:, 2]
    assert np.max(np.abs(out[: int(FS)])) < 0.15  # the tone (0.1) and its own phase transient, no ring of g
    gain = np.sqrt((f / fc) ** 4 / (1 + (f / fc) ** 4))
    tail = out[int(10 * FS):]
    assert np.sqrt(2) * tail.std() == pytest.approx(0.1 * gain, rel=0.01)
    assert abs(tail.mean()) < 1e-4
