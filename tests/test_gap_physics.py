"""Physics of the rigid-body family, the flat's comb and the kinematic wavelength (issue 7 follow-up).

Oracles, none written here: (1) for a rigid car body m·z'' + c·(z' - u') + k·(z - u) = 0, a mass m·M
is the same equation as k and c both scaled by 1/M (divide by M), so the reference model's car body
must give the same rigid-band response both ways, and its first bending frequency
f = (4.730/L)²·sqrt(EI/mu) must move by sqrt(1/M) with the mass and stay with the suspension;
(2) an impact once per wheel revolution is a comb at every integer order (Fourier series of a periodic
impulse train), which a smooth change of the transmission scales together with its background;
(3) the kinematic wavelength lambda_k = 2·pi·sqrt(r0·b/gamma) of the wheelset's lateral motion moves
with the conicity, which the vertical does not see.
Synthetic fixtures as in test_gap_signatures.py (band-limited noise, lines, impulses).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal
from test_gap_signatures import FS, R0, N, T, X, _Backend, _base, _ctx  # the shared synthetic fixtures

from comfort_nodes.diagnosis import surrogate as sg
from comfort_nodes.diagnosis.candidates import BY_KEY, Context
from comfort_nodes.diagnosis.diagnose import rigid_family
from comfort_nodes.diagnosis.holdout import split_mask
from comfort_nodes.diagnosis.localise import spectra
from comfort_nodes.diagnosis.recording import Recording


def _shape(a: np.ndarray, gain) -> np.ndarray:  # noqa: ANN001
    """Filter the zero-mean part of ``a`` by the real gain(f) (a smooth change of the transmission)."""
    m = a.mean()
    f = np.fft.rfftfreq(len(a), 1 / FS)
    return np.fft.irfft(np.fft.rfft(a - m) * gain(f), len(a)) + m


def _comb(amplitude: float) -> np.ndarray:
    theta = (X + 10.25) / R0  # leading wheelset of the front bogie
    imp = np.zeros(N)
    imp[np.nonzero(np.diff(np.floor(theta / (2 * np.pi))) > 0)[0]] = amplitude
    b, a = signal.butter(2, [20, 90], "bandpass", fs=FS)
    return signal.lfilter(b, a, imp)


@pytest.mark.parametrize("gain_db", [+8.0, -8.0])
def test_flat_comb_is_found_under_a_rigid_band_change(gain_db: float) -> None:
    """A suspension change reshapes the transmission smoothly (here ±8 dB over 0.5-40 Hz on every
    position): alone it is no flat; with a weak once-per-revolution comb over the front bogie the flat
    is found, its bogie named."""
    base = _base()
    g = 10 ** (gain_db / 20)

    def gain(f: np.ndarray) -> np.ndarray:
        return 1 + (g - 1) / (1 + (f / 40.0) ** 4)

    changed = {p: np.column_stack([_shape(a[:, k], gain) for k in range(3)]) for p, a in base.items()}
    alone = BY_KEY["wheel_flat"].evidence(_ctx(changed, base))
    assert alone.score < 0.3
    meas = {p: a.copy() for p, a in changed.items()}
    meas["front_bogie"][:, 2] += _comb(1.0)
    ev = BY_KEY["wheel_flat"].evidence(_ctx(meas, base))
    assert ev.score > 0.6
    assert ev.init["bogie"] == "front_bogie"


def _resonance(f0: float, zeta: float = 0.15):  # noqa: ANN202
    def h(f: np.ndarray) -> np.ndarray:
        r = f / f0
        return 1 / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2)
    return h


def test_conicity_moves_the_lateral_resonance_only() -> None:
    """The kinematic resonance moved from 1.8 Hz (v/lambda_k) to 3.0 Hz in the lateral only: conicity;
    the same change on both axes (a rigid-body change) is not."""
    base = _base()
    h0, h1 = _resonance(1.8), _resonance(3.0)

    def ratio(f: np.ndarray) -> np.ndarray:
        return h1(f) / h0(f)

    lat = {p: np.column_stack([a[:, 0], _shape(a[:, 1], ratio), a[:, 2]]) for p, a in base.items()}
    ev = BY_KEY["conicity"].evidence(_ctx(lat, base))
    assert ev.score > 0.8
    both = {p: np.column_stack([a[:, 0], _shape(a[:, 1], ratio), _shape(a[:, 2], ratio)]) for p, a in base.items()}
    assert BY_KEY["conicity"].evidence(_ctx(both, base)).score < 0.3


def _run(scn: sg.SurrogateScenario) -> Recording:
    t = np.arange(0, 30.0, 1 / scn.fs_hz)
    return sg.simulate(scn, t, np.full_like(t, 30.0), 400.0, noise_seed=1)


def _levels_db(rec: Recording, axis: int, lo: float, hi: float) -> np.ndarray:
    sp = spectra(rec)
    sel = (sp.f_hz >= lo) & (sp.f_hz <= hi)
    return 10 * np.log10(sp.psd["centre"][sel, axis])


def test_payload_is_a_suspension_scaled_alike_for_the_rigid_car_body() -> None:
    """Reference model, rigid car body, no sensor noise: payload M = 1.5 against k and c x 1/1.5: the
    rigid band (0.5-4 Hz) of the car-body centre agrees within 1 dB on both axes (the remaining
    difference is the bogies' reaction: the suspension force differs by M); against k x 1/1.5 alone
    (c unchanged) it does not."""
    user = sg.SurrogateScenario(track_seed=3, route_length_m=2000.0, base_noise_mps2_rthz=0.0)
    user.effects.flexible = False
    pay, sus, stiff = user.copy(), user.copy(), user.copy()
    pay.effects.payload_scale = 1.5
    sus.effects.k2_scale = sus.effects.c2_scale = 1 / 1.5
    stiff.effects.k2_scale = 1 / 1.5
    rp, rs, rk = _run(pay), _run(sus), _run(stiff)
    for axis in (1, 2):
        d = _levels_db(rp, axis, 0.5, 4.0) - _levels_db(rs, axis, 0.5, 4.0)
        assert float(np.sqrt(np.mean(d**2))) < 1.0
        dk = _levels_db(rp, axis, 0.5, 4.0) - _levels_db(rk, axis, 0.5, 4.0)
        assert float(np.sqrt(np.mean(dk**2))) > 2.0


def _bending_peak_hz(rec: Recording) -> float:
    sp = spectra(rec)
    sel = (sp.f_hz > 6.0) & (sp.f_hz < 16.0)
    return float(sp.f_hz[sel][int(np.argmax(sp.psd["centre"][sel, 2]))])


def test_bending_moves_with_the_mass_not_with_the_suspension() -> None:
    """f_bend = (4.730/L)²·sqrt(EI/mu): x sqrt(1/M) with payload M; a secondary suspension change
    leaves it (within 5 %: the peak of the mode coupled to the bogies through the secondary
    suspension, read on a 1/8 Hz grid)."""
    user = sg.SurrogateScenario(track_seed=3, route_length_m=2000.0, base_noise_mps2_rthz=0.0)
    f0 = _bending_peak_hz(_run(user))
    pay, sus = user.copy(), user.copy()
    pay.effects.payload_scale = 1.5
    sus.effects.k2_scale = sus.effects.c2_scale = 1 / 1.5
    assert _bending_peak_hz(_run(pay)) == pytest.approx(f0 / np.sqrt(1.5), rel=0.05)
    assert _bending_peak_hz(_run(sus)) == pytest.approx(f0, rel=0.05)


def _bending_fixture(f_meas: float) -> Context:
    rng = np.random.default_rng(6)
    base = _base()

    def mode(f0: float) -> np.ndarray:
        w0 = 2 * np.pi * f0
        b, a = signal.bilinear([w0**2], [1, 2 * 0.03 * w0, w0**2], FS)
        q = signal.lfilter(b, a, rng.normal(size=N))
        return 0.12 * q / q.std()

    qb, qm = mode(10.5), mode(f_meas)
    b_acc = {p: a + np.column_stack([np.zeros(N), np.zeros(N), qb]) for p, a in base.items()}
    m_acc = {p: a + np.column_stack([np.zeros(N), np.zeros(N), qm]) for p, a in base.items()}
    return _ctx(m_acc, b_acc)


def test_rigid_family_decides_by_k_c_equality_and_the_bending_peak() -> None:
    m = 1.5
    # k and c scaled alike: payload-like; the bending peak moved by sqrt(1/M): payload
    w = rigid_family(_bending_fixture(10.5 / np.sqrt(m)), 1 / m, 1 / m, True)
    assert w["equivalent"] > 0.95 and w["mass_eq"] == pytest.approx(m)
    assert w["w_payload"] > 0.8
    # payload-like rigid band but the bending peak in place: suspension
    assert rigid_family(_bending_fixture(10.5), 1 / m, 1 / m, True)["w_payload"] < 0.2
    # stiffness alone (c unchanged): no payload can do that, whatever the bending says
    assert rigid_family(_bending_fixture(10.5 / np.sqrt(m)), 0.5, 1.0, True)["w_payload"] < 0.05
    # no bending mode to compare with: the one-parameter explanation is preferred, not certain
    assert 0.5 < rigid_family(_bending_fixture(10.5), 1 / m, 1 / m, False)["w_payload"] < 0.7


def test_polygon_line_in_the_top_band_over_a_raised_floor() -> None:
    """Order 8 at 39.5 m/s: f = N·v/(2·pi·r0) = 109 Hz, inside the 100 Hz one-third-octave band
    (89-112 Hz) the fit objective uses; with the noise floor raised by 3 dB on every channel (which
    lifts the power excess of every order near the top) the line is still found by its prominence,
    at its order and over its bogie, and the raised floor is no comb."""
    rng = np.random.default_rng(11)
    v = 39.5 * (1 + 0.03 * np.sin(2 * np.pi * T / 29.0))
    x = 300.0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / FS)])
    base = _base(3)
    floor = 3e-4 * np.sqrt(FS / 2)
    meas = {p: a + rng.normal(0, floor, a.shape) for p, a in base.items()}  # +3 dB floor everywhere
    meas["front_bogie"][:, 2] += 0.01 * np.sin(8 * (x + 10.25) / R0)
    m = Recording(T, v, x, meas, "meas")
    ctx = Context(m, Recording(T, v, x, base, "base"), _Backend(), 300.0, split_mask(m))
    assert ctx.max_order == 8
    ev = BY_KEY["wheel_polygon"].evidence(ctx)
    assert ev.init["order"] == 8 and ev.init["bogie"] == "front_bogie"
    assert ev.score > 0.4
    assert BY_KEY["wheel_flat"].evidence(ctx).score < 0.3


# ------------------------------------------------------------------ soft track against the rescalings
def _hw(f: np.ndarray, kt_scale: float) -> np.ndarray:
    """Wheelset on the track spring under the primary (bogie still), reference model's nominal values:
    H_w = (k_t + iω·c_t) / (k_t + k_1 - ω²·m_w + iω·c_t)."""
    v = sg.Vehicle()
    w = 2 * np.pi * np.asarray(f, dtype=float)
    kt = v.k_t * kt_scale
    return (kt + 1j * w * v.c_t) / (kt + v.k1 - w**2 * v.m_w + 1j * w * v.c_t)


def _carbody_frf(e: sg.Effects, f: np.ndarray) -> np.ndarray:
    """|acceleration / rail input|² at the five sensors, wheelset inputs summed in power, from the
    reference model's own M, C, K (its equations, no simulation)."""
    v = sg.Vehicle()
    m, c, k, ku, cu, rows, _ = sg.vertical_model(v, e, np.array([9.0, 5.0, 0.0, -5.0, -9.0]))
    out = []
    for fi in f:
        w = 2 * np.pi * fi
        h = np.linalg.solve(-(w**2) * m + 1j * w * c + k, ku + 1j * w * cu)
        out.append(np.sum(np.abs(-(w**2) * rows @ h) ** 2, axis=1))
    return np.array(out)


@pytest.mark.parametrize("kt_scale", [1.0, 0.3, 0.16])
def test_p2_resonance_of_the_reference_model(kt_scale: float) -> None:
    """The reference model's wheelset modes sit at f_P2 = sqrt((k_t + k_1)/m_w)/2π within 5 % (46 Hz;
    25 and 19 Hz for a track x0.3 / x0.16), the closed form of a wheelset on the track spring under a
    still bogie (m_b = 1.4 m_w, so the bogie moves a little)."""
    v = sg.Vehicle()
    m, c, k, *_ = sg.vertical_model(v, sg.Effects(kt_scale=kt_scale), np.zeros(1))
    f_modes = np.sqrt(np.abs(np.linalg.eigvals(np.linalg.solve(m, k)))) / (2 * np.pi)
    f_p2 = np.sqrt((v.k_t * kt_scale + v.k1) / v.m_w) / (2 * np.pi)
    assert np.min(np.abs(f_modes / f_p2 - 1)) < 0.05


def test_soft_track_reshapes_above_the_rigid_band_the_rescalings_do_not() -> None:
    """Reference model, 16-100 Hz at the bogie sensors: a track x0.2 multiplies the car-body response at
    every position by the same factor (the wheelsets' input: spread over positions < 0.1 dB) that swings
    by > 15 dB (P2 moved from 46 to 21 Hz) and follows |H_w(0.2)/H_w(1)|² of the closed form within
    3 dB at the bands below and at the new P2 (its excess) and in sign above it (its deficit); a payload
    x1.5 changes it by the constant -20·log10(1.5) dB, a secondary damping x2 by +20·log10(2) dB,
    within 0.7 dB (above the rigid modes the car body is driven through the secondary damper)."""
    f = np.array([16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0, 100.0])
    base = _carbody_frf(sg.Effects(), f)
    soft = 10 * np.log10(_carbody_frf(sg.Effects(kt_scale=0.2), f) / base)
    assert np.max(np.ptp(soft, axis=1)) < 0.1
    assert np.ptp(soft[:, 0]) > 15.0
    closed = 20 * np.log10(np.abs(_hw(f, 0.2) / _hw(f, 1.0)))
    below = f <= 21.0
    assert np.max(np.abs(soft[below, 0] - closed[below])) < 3.0
    assert np.all(np.sign(soft[f >= 40, 0]) == np.sign(closed[f >= 40])) and np.all(soft[f >= 40, 0] < -5)
    for e, expect in ((sg.Effects(payload_scale=1.5), -20 * np.log10(1.5)), (sg.Effects(c2_scale=2.0), 20 * np.log10(2.0))):
        d = 10 * np.log10(_carbody_frf(e, f) / base)[:, [0, 4]]
        assert np.max(np.abs(d - expect)) < 0.7


def _shaped(base: dict, gain_z, gain_y=None, extra_noise: float = 0.0, seed: int = 9) -> dict:  # noqa: ANN001
    rng = np.random.default_rng(seed)
    out = {}
    for p, a in base.items():
        cols = [a[:, 0], _shape(a[:, 1], gain_y) if gain_y else a[:, 1], _shape(a[:, 2], gain_z)]
        b = np.column_stack(cols)
        out[p] = b + (rng.normal(0, extra_noise * np.sqrt(FS / 2), b.shape) if extra_noise else 0.0)
    return out


def _rec(acc: dict) -> Recording:
    return Recording(T, np.full(N, 30.0), X, acc, "sim")


def test_track_family_names_the_track_where_the_p2_gap_is() -> None:
    """Synthetic (band-limited noise over 0.3-60 Hz, floor 3e-4 (m/s²)/√Hz): the measured vertical is
    the user's shaped by the closed-form |H_w(0.25)/H_w(1)| at every position. The track fitted at x0.3
    explains the vibration-dominated bands above 14 Hz; a payload-like flat -2 dB above 8 Hz on both
    axes and a noise floor raised x1.25 do not: weight of the track > 0.8, and the stage-1 arbitration
    puts the track first though its unarbitrated score was a third of the rival's. The reverse (the
    gap is the flat rescaling, the track fitted to it) gives the track no weight."""
    from comfort_nodes.diagnosis.diagnose import CandidateResult, _apply_track_family, track_family

    base = _base()

    def track(s: float):  # noqa: ANN202
        return lambda f: np.abs(_hw(f, s) / _hw(f, 1.0))

    def flat(db: float):  # noqa: ANN202
        g = 10 ** (db / 20)
        return lambda f: 1 + (g - 1) / (1 + (8.0 / np.maximum(f, 1e-3)) ** 4)

    meas = _shaped(base, track(0.25))
    ctx = _ctx(meas, base)
    sims = {"track_stiffness": _rec(_shaped(base, track(0.3))), "payload": _rec(_shaped(base, flat(-2.0), flat(-2.0))),
            "sensor_noise": _rec(_shaped(base, lambda f: np.ones_like(f), extra_noise=2.25e-4))}
    fam = track_family(ctx, sims, 3e-4, None)
    assert fam["n_bands"] >= 10 and fam["e_track"] > 0.8 and fam["w_track"] > 0.8, fam

    def cand(key: str, score: float, params: dict) -> CandidateResult:
        return CandidateResult(key, key, "", 0.5, [], [], params, 1.0, 0.9, 0.1, score, sims[key])

    by = {"track_stiffness": cand("track_stiffness", 0.03, {"scale": 0.3}),
          "payload": cand("payload", 0.09, {"mass_scale": 1.26}),
          "sensor_noise": cand("sensor_noise", 0.05, {"density_mps2_rthz": 2.25e-4})}
    _apply_track_family(ctx, by, 3e-4, None, 0.2)
    assert max(by, key=lambda k: by[k].score) == "track_stiffness"

    rescaled = _ctx(_shaped(base, flat(-2.0), flat(-2.0)), base)
    assert track_family(rescaled, sims, 3e-4, None)["w_track"] < 0.1
