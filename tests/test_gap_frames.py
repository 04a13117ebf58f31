"""Bogie-frame IMUs in the reference model and the diagnosis (issue 7, session 12).

Closed forms: well below the bogie's own modes (frame bounce ~7 Hz, P2 ~46 Hz) a bogie frame follows
the track: its vertical acceleration is the mean of its two wheelsets' inputs, -A·ω²·cos(pi·2a/lambda)
for a sinusoidal profile of wavelength lambda (wheelbase 2a); laterally each wheelset follows the
alignment through the kinematic filter, |H| = 1/sqrt((1 - r²)² + (2·zeta·r)²), r = lambda_k/lambda.
"""

from __future__ import annotations

import numpy as np
import pytest

from comfort_nodes.diagnosis import surrogate as sg
from comfort_nodes.diagnosis.backend import SurrogateBackend
from comfort_nodes.diagnosis.candidates import Context
from comfort_nodes.diagnosis.holdout import split_mask
from comfort_nodes.diagnosis.recording import FRAME_POSITIONS
from comfort_nodes.diagnosis.shrink import gap_measures

LAMBDA_M, AMP_M, SPEED = 150.0, 5e-3, 30.0


def _profiles(wavelength_m: float):  # noqa: ANN202 - a stand-in for surrogate.track_profiles
    def profiles(scn: sg.SurrogateScenario) -> tuple[np.ndarray, np.ndarray]:
        s = np.arange(int(round(scn.route_length_m / sg.DX_M))) * sg.DX_M
        z = AMP_M * np.sin(2 * np.pi * s / wavelength_m)
        return z, z.copy()

    return profiles


def _sine_track(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(sg, "track_profiles", _profiles(LAMBDA_M))


def _amplitude(x: np.ndarray, fs: float, f: float) -> float:
    t = np.arange(len(x)) / fs
    return float(2 * abs(np.mean((x - x.mean()) * np.exp(-2j * np.pi * f * t))))


def test_frame_follows_the_track_below_its_modes(monkeypatch: pytest.MonkeyPatch) -> None:
    _sine_track(monkeypatch)
    scn = sg.SurrogateScenario(route_length_m=2000.0, frame_sensors=True, base_noise_mps2_rthz=0.0)
    f = SPEED / LAMBDA_M  # 0.2 Hz
    n_per = int(round(scn.fs_hz / f))
    t = np.arange(8 * n_per) / scn.fs_hz  # 8 whole periods
    rec = sg.simulate(scn, t, np.full(len(t), SPEED), 200.0)
    assert rec.positions[-2:] == list(FRAME_POSITIONS)
    v = scn.vehicle
    w = 2 * np.pi * f
    z_exp = AMP_M * w**2 * np.cos(np.pi * 2 * v.a_w / LAMBDA_M)
    lam_k = 2 * np.pi * np.sqrt(v.wheel_radius_m * v.half_gauge_m / v.conicity)
    r = lam_k / LAMBDA_M
    y_exp = z_exp / np.hypot(1 - r**2, 2 * v.zeta_kin * r)
    for p in FRAME_POSITIONS:
        a = rec.acc[p][n_per:]  # past the start-up transient
        assert np.mean(a[:, 2]) == pytest.approx(sg.G, abs=1e-3)  # REP 145: gravity on z
        assert _amplitude(a[:, 2], scn.fs_hz, f) == pytest.approx(z_exp, rel=0.02)
        assert _amplitude(a[:, 1], scn.fs_hz, f) == pytest.approx(y_exp, rel=0.02)


@pytest.mark.parametrize("wavelength_m", [150.0, 15.0])
def test_time_integration_matches_the_frequency_response(monkeypatch: pytest.MonkeyPatch, wavelength_m: float) -> None:
    """The modal recursion against a direct frequency-domain solve of the same M, C, K
    (-w²M + iwC + K) q = (K_u + iwC_u) u, at 0.2 and 2 Hz. A bogie frame's acceleration is the small
    difference of large spring forces (2·k1·A is ~1000 x m_b·a at 0.2 Hz): a zero-order hold on the inputs
    read it 5.6 % high there, the first-order hold is within 0.1 %."""
    monkeypatch.setattr(sg, "track_profiles", _profiles(wavelength_m))
    scn = sg.SurrogateScenario(route_length_m=2000.0, frame_sensors=True, base_noise_mps2_rthz=0.0)
    f = SPEED / wavelength_m
    n_per = int(round(scn.fs_hz / f))
    n = max(8, int(np.ceil(30.0 * f))) * n_per  # whole periods, >= 30 s
    t = np.arange(n) / scn.fs_hz
    rec = sg.simulate(scn, t, np.full(len(t), SPEED), 200.0)
    v = scn.vehicle
    m, c, k, ku, cu, rows, _ = sg.vertical_model(v, scn.effects, np.array(scn.sensor_x_m))
    w = 2 * np.pi * f
    offs = np.array([v.l_s + v.a_w, v.l_s - v.a_w, -v.l_s + v.a_w, -v.l_s - v.a_w])
    q = np.linalg.solve(-w**2 * m + 1j * w * c + k, (ku + 1j * w * cu) @ np.exp(1j * w * offs / SPEED))
    interp = np.sinc(sg.DX_M / wavelength_m) ** 2  # the profile is read by linear interpolation on 0.25 m
    skip = n // 2  # the start-up transient (body bounce ~1 Hz, zeta ~0.15: e^-14 after 15 s) has decayed
    out = {"centre": rows[scn.positions.index("centre")], "bogie_front": np.eye(len(q))[3], "bogie_rear": np.eye(len(q))[5]}
    for pos, row in out.items():  # centre: bounce + bending mode shape at x = 0; frames: bogie bounce
        expected = AMP_M * w**2 * abs(row @ q) * interp
        assert _amplitude(rec.acc[pos][skip:, 2], scn.fs_hz, f) == pytest.approx(expected, rel=2e-3), pos


def test_comfort_measures_read_the_floor_only() -> None:
    """EN 12299 comfort (weighted RMS, N_MV, C_C) belongs to the car body: a gap on a bogie frame alone
    moves the band-level distance but none of the comfort measures."""
    scn = sg.SurrogateScenario(route_length_m=1500.0, frame_sensors=True)
    t = np.arange(0, 20.0, 1 / scn.fs_hz)
    rec = sg.simulate(scn, t, np.full(len(t), 30.0), 200.0)
    sim = rec.with_acc({p: a * (2.0 if p in FRAME_POSITIONS else 1.0) for p, a in rec.acc.items()})
    g = gap_measures(rec, sim)
    assert g["band_db"] > 1.0
    assert g["rms_rel_err"] == pytest.approx(0.0, abs=1e-12)
    assert g["nmv_diff"] == pytest.approx(0.0, abs=1e-12)


def test_wheel_sources_are_read_on_the_frames() -> None:
    scn = sg.SurrogateScenario(route_length_m=1500.0, frame_sensors=True)
    t = np.arange(0, 20.0, 1 / scn.fs_hz)
    rec = sg.simulate(scn, t, np.full(len(t), 30.0), 200.0)
    ctx = Context(rec, rec, SurrogateBackend(scn), 200.0, split_mask(rec))
    assert ctx.bogies == list(FRAME_POSITIONS)
    assert ctx.body_ends == ["front_bogie", "rear_bogie"] and not set(ctx.body) & set(FRAME_POSITIONS)
    floor = rec.with_acc({p: a for p, a in rec.acc.items() if p not in FRAME_POSITIONS})
    assert Context(floor, floor, SurrogateBackend(scn), 200.0, split_mask(floor)).bogies == ["front_bogie", "rear_bogie"]


def test_order_tracking_keeps_a_strong_high_line_sharp() -> None:
    """A pure wheel-fixed line of order 7 at 38.8 m/s (94 Hz at fs = 256 Hz) under a ±4 % speed variation:
    in the order spectrum its neighbourhood (0.12-1 order away) holds only the Hann window's leakage,
    far below -50 dB (the ±1-order median of a Hann main lobe's sidelobes at >= 6 bins: < -60 dB). Linear
    interpolation at the recorded rate modulated it into a plateau 24 dB under the line (session 12)."""
    from comfort_nodes.diagnosis.recording import Recording
    from comfort_nodes.diagnosis.signatures import line_prominence_db, order_spectrum

    fs, r0 = 256.0, 0.46
    t = np.arange(0, 40.0, 1 / fs)
    v = 38.8 * (1 + 0.04 * np.sin(2 * np.pi * t / 31.0))
    x = 400.0 + np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) / fs)])
    z = np.cos(7 * x / r0)
    rec = Recording(t, v, x, {"bogie_rear": np.column_stack([0 * z, 0 * z, z])})
    assert 7 * v.max() / (2 * np.pi * r0) < 0.45 * fs
    os_ = order_spectrum(rec, r0)
    assert line_prominence_db(os_, 7, "bogie_rear", half_width=0.06) > 50.0


def test_recorded_positions_the_scenario_lacks_are_left_out_and_said() -> None:
    """A recording with bogie-frame IMUs against a scenario with floor sensors only: the diagnosis runs on
    the positions both have and the verdict and gap.json name the ones left out."""
    from comfort_nodes.diagnosis import benchmark as bm
    from comfort_nodes.diagnosis.diagnose import diagnose
    from comfort_nodes.diagnosis.report import verdict

    case = bm.make_case(3, 24680, frame_sensors=True)  # dev seed: a bending mode missing
    meas = bm._run(case.truth, case.speed_mps, 400.0, case.offset_m, 30.0, 1, "measured")
    user = case.user.copy()
    user.frame_sensors = False
    d = diagnose(meas, SurrogateBackend(user))
    assert d.unsimulated == list(FRAME_POSITIONS)
    assert not set(d.bands.level_db) & set(FRAME_POSITIONS)
    assert d.ranking[0] == "flexible_modes"
    assert "/imu/bogie_front, /imu/bogie_rear" in verdict(d)
