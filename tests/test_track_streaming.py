"""Segment-wise (tiled) track for the simulator (track_sim.track.stream, scenario._Excitation): the same
whole-route realisation in memory bounded by the tile, deterministic, continuous across tile joints."""

from __future__ import annotations

import tracemalloc
from importlib.resources import files

import numpy as np
import pytest
from scipy import signal

import track_sim.scenario as sc
import track_sim.track.stream as ts
from track_sim.sensors.imu import TimestampStream, timestamps_ns
from track_sim.track import IrregularitySpec, generate_irregularity
from track_sim.track.measured import extend_geometry, recording_car_filter, recording_car_sos
from track_sim.track.stream import ExtensionStage, SpectrumStage, TileCache, ZeroPhaseSosStage, whole
from track_sim.vehicle.model import build_model

RAILS = ("z_left_m", "z_right_m", "y_left_m", "y_right_m")
SPEC = IrregularitySpec(family="german_low", lambda_min_m=1.0, lambda_max_m=150.0)
DX = 0.125
K0, N = -1234, 120_000          # 15 km from -154 m, tiles of 2^14 samples: 7 joints
TILE = 1 << 14


def _rel(a, b) -> float:
    """Largest |a - b| over the four rails, in units of each rail's standard deviation."""
    return max(float(np.max(np.abs(getattr(a, k) - getattr(b, k))) / np.std(getattr(b, k))) for k in RAILS)


@pytest.fixture(scope="module")
def whole_route():
    return generate_irregularity(SPEC, N * DX, dx_m=DX, seed=3, start_m=K0 * DX)


def test_spectrum_tiles_are_the_whole_route_realisation(whole_route):
    tc = TileCache(SpectrumStage(SPEC, DX, 3, K0, K0 + N), tile_n=TILE)
    w = tc.window(K0, K0 + N)
    assert np.array_equal(w.chainage_m, whole_route.chainage_m)
    assert _rel(w, whole_route) < 1e-12          # seen 4e-15 (FFT convolution rounding)
    part = tc.window(K0 + 3 * TILE - 100, K0 + 3 * TILE + 100)   # across a joint, from the cache
    assert np.array_equal(part.z_left_m, w.z_left_m[3 * TILE - 100:3 * TILE + 100])


def test_zero_phase_stage_is_scipy_sosfiltfilt_of_the_whole_route(whole_route):
    sos = recording_car_sos(whole_route.dx_m, 35.0)
    ref = {k: signal.sosfiltfilt(sos, getattr(whole_route, k)) for k in RAILS}   # scipy on the whole array
    st = ZeroPhaseSosStage(SpectrumStage(SPEC, DX, 3, K0, K0 + N), sos)
    one = whole(st)                                  # a window covering both ends: scipy's computation
    assert all(np.array_equal(getattr(one, k), ref[k]) for k in RAILS)
    w = TileCache(st, tile_n=TILE).window(K0, K0 + N)
    for k in RAILS:                                  # interior tiles start from zero states r^margin < 1e-18 away
        assert np.max(np.abs(getattr(w, k) - ref[k])) < 1e-12 * np.std(ref[k])   # seen 5e-13 (IIR rounding)
    assert _rel(w, recording_car_filter(whole_route, 35.0)) < 1e-12


def test_extension_stage_is_extend_geometry_of_the_whole_route(whole_route):
    filt = recording_car_filter(whole_route, 35.0)
    ref = extend_geometry(filt, SPEC, cutoff_wavelength_m=35.0, lambda_max_m=300.0, seed=100_003)
    st = ExtensionStage(ZeroPhaseSosStage(SpectrumStage(SPEC, DX, 3, K0, K0 + N), recording_car_sos(DX, 35.0)),
                        SPEC, 35.0, 300.0, seed=100_003)
    w = TileCache(st, tile_n=TILE).window(K0, K0 + N)
    # 2e-11, not 1e-12: the reference's own low-pass sqrt(1 - H^2) cancels to ~1e-8 noise at short wavelengths,
    # whose kernel tail (~1e-12 at 1.5 km) depends on the FFT length (seen 4e-12..6e-12)
    assert _rel(w, ref) < 2e-11


def _route_scenario() -> sc.Scenario:
    route = {"name": "straight_filtered",
             "alignment": {"start_chainage_m": 0.0, "horizontal": [{"type": "straight", "length_m": 6000.0}]},
             "irregularity": {"spectrum": {"family": "german_high", "lambda_min_m": 1.0, "lambda_max_m": 120.0},
                              "seed": 2, "dx_m": 0.25, "recording_car_cutoff_m": 35.0},
             "speed": {"constant_kmh": 160}}
    return sc.Scenario.from_dict({"route": route, "duration_s": 40.0, "seed": 5,
                                  "solver": {"segment_s": 10.0, "pad_s": 5.0},
                                  "sensors": {"positions": ["centre"], "imu": {"fs_hz": 200}}})


def _default(**kw) -> sc.Scenario:
    s = sc.Scenario.from_yaml(str(files("track_sim") / "scenarios" / "default.yaml"))   # sim_node's default
    return s.replace(duration_s=40.0, segment_s=10.0, pad_s=5.0, positions=("centre", "front_bogie"), **kw)


CASES = {
    "spectrum": lambda: _default(),
    "recording_car_filter": lambda: _default(geometry_filter_m=35.0),
    "geometry_extension": lambda: _default(geometry_extension={"cutoff_m": 35.0, "identical_rails": False}),
    "route_with_cutoff": _route_scenario,
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_wheel_inputs_equal_the_whole_route_ones(case, monkeypatch):
    monkeypatch.setattr(ts, "DEFAULT_TILE_N", 4096)      # many tiles and joints in a short run
    s = CASES[case]()
    params = s.vehicle_params()
    model = build_model(params)
    old = sc._Excitation(s, params, model, whole_route=True)
    new = sc._Excitation(s, params, model)
    assert new.track is not None and old.irr is not None
    fs = s.fs_solver_hz
    seg, pad = int(round(s.segment_s * fs)), int(round(s.pad_s * fs))
    n_total = int(round(s.duration_s * fs))
    for start in range(0, n_total, seg):                 # the frequency solver's padded segments
        idx = np.arange(start - pad, min(start + seg, n_total) + pad)
        s_c = s.chainage_at_time(idx / fs)
        u_old, u_new = old.inputs(s_c), new.inputs(s_c)
        tol = (2e-11 if case == "geometry_extension" else 1e-12) * np.max(np.abs(u_old))
        assert np.max(np.abs(u_new - u_old)) <= tol
    assert new.track.computed <= -(-(new.track.k1 - new.track.k0) // new.track.tile_n)   # each tile once


def _sim_case(jitter_ns: float) -> sc.Scenario:
    s = _default(geometry_filter_m=35.0)
    return s.replace(imu=sc.ImuConfig(**{**s.imu.__dict__, "timestamp_jitter_ns": jitter_ns}))


def test_published_stream_deterministic_and_equal_to_whole_route(monkeypatch):
    monkeypatch.setattr(ts, "DEFAULT_TILE_N", 4096)
    s = _sim_case(2000.0)
    a = sc.simulate(s)
    b = sc.simulate(s)                                    # deterministic for a seed: bit for bit
    assert np.array_equal(a.t_ns, b.t_ns)
    for p in a.imu:
        assert np.array_equal(a.imu[p].acc_mps2, b.imu[p].acc_mps2)
        assert np.array_equal(a.imu[p].gyro_radps, b.imu[p].gyro_radps)
    monkeypatch.setattr(sc, "_WHOLE_ROUTE", True)
    ref = sc.simulate(s)
    assert np.array_equal(ref.t_ns, a.t_ns)               # stamps (with jitter) streamed bit for bit
    assert np.array_equal(ref.chainage_m, a.chainage_m)
    for p in a.imu:
        for x, y in ((ref.imu[p].acc_mps2, a.imu[p].acc_mps2), (ref.imu[p].gyro_radps, a.imu[p].gyro_radps)):
            # the track differs by <= 1e-12 of its std (rounding); the solver's float32 input cast turns a
            # few of those into 1-ulp (6e-8) flips (seen 2e-7 of the lateral std; vertical bit-identical)
            assert np.all(np.max(np.abs(x - y), axis=0) <= 1e-6 * np.std(y, axis=0))


def test_timestamp_stream_equals_timestamps_ns():
    ref = timestamps_ns(0, 100_001, 200.0, 3000.0, np.random.default_rng([9, 11]))
    st = TimestampStream(0, 100_001, 200.0, 3000.0, np.random.default_rng([9, 11]))
    parts, k = [], 0
    for m in (1, 333, 40_000, 59_667):
        parts.append(st.take(k, k + m))
        k += m
    assert np.array_equal(np.concatenate(parts), ref)
    with pytest.raises(ValueError):
        st.take(0, 10)


def _walk_peak_bytes(duration_s: float) -> tuple[int, int]:
    """tracemalloc peak (bytes) of building the excitation and reading every solver segment's wheel inputs,
    as simulate_chunks does; and the size the whole-route arrays would have had."""
    s = sc.Scenario.from_dict({"seed": 4, "duration_s": duration_s, "speed_kmh": 200,
                               "irregularity": {"family": "german_low", "lambda_min_m": 1.0, "lambda_max_m": 50.0},
                               "sensors": {"positions": ["centre"], "imu": {"fs_hz": 200}},
                               "solver": {"oversample": 1, "segment_s": 300.0, "pad_s": 20.0}})
    params = s.vehicle_params()
    model = build_model(params)
    fs = s.fs_solver_hz
    seg, pad = int(round(s.segment_s * fs)), int(round(s.pad_s * fs))
    n_total = int(round(s.duration_s * fs))
    tracemalloc.start()
    try:
        exc = sc._Excitation(s, params, model)
        for start in range(0, n_total, seg):
            idx = np.arange(start - pad, min(start + seg, n_total) + pad)
            exc.inputs(s.chainage_at_time(idx / fs))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak, 5 * 8 * (exc.track.k1 - exc.track.k0)


def test_memory_bounded_independently_of_route_length():
    peak_2h, whole_2h = _walk_peak_bytes(2 * 3600.0)      # 400 km
    peak_8h, whole_8h = _walk_peak_bytes(8 * 3600.0)      # 1600 km
    assert whole_8h > 3.9 * whole_2h                      # the former whole-route arrays: 64 MB -> 256 MB
    assert peak_8h < 1.15 * peak_2h                       # tiles: the same peak whatever the length
    assert peak_8h < 0.5 * whole_8h


def test_joints_continuous_and_psd_is_the_standard_spectrum():
    """Tiles of 2^13 samples (1 km at 0.125 m): the first and second differences across the joints have
    the interior statistics, and the Welch PSD of the tiled vertical level matches the ORE B176 / DB
    low-disturbance spectrum S_v = A_v Oc^2 / ((W^2 + Or^2)(W^2 + Oc^2)) (Claus & Schiehlen 1998, Zhai
    2020: A_v = 4.032e-7 m rad, Oc = 0.8246, Or = 0.0206 rad/m; one-sided m^2/(rad/m), G(f) = 2 pi S(2 pi f))
    within +-1 dB in every base-2 one-third-octave band from 2 m to 80 m."""
    n, tile, dx = 480_000, 1 << 13, 0.125                 # 60 km
    tc = TileCache(SpectrumStage(SPEC, dx, 11, 0, n), tile_n=tile, keep=2)
    z = np.concatenate([tc.window(a, min(a + tile, n)).vertical_m for a in range(0, n, tile)])
    joints = np.arange(tile, n, tile)
    for order in (1, 2):
        d = np.diff(z, n=order)
        at = np.abs(d[joints - 1])                        # the difference that straddles each joint
        assert np.max(at) < 4.5 * np.std(d)               # Gaussian: 58 joints, P(|x| > 4.5 sigma) ~ 4e-4
        assert np.sqrt(np.mean(at**2)) == pytest.approx(np.std(d), rel=0.35)
    f, pxx = signal.welch(z, fs=1 / dx, window="hann", nperseg=1 << 15)
    a_v, oc, o_r = 4.032e-7, 0.8246, 0.0206
    w = 2 * np.pi * f
    g = 2 * np.pi * a_v * oc**2 / ((w**2 + o_r**2) * (w**2 + oc**2))
    for k in range(-19, -3):                              # band centres 2^(k/3) cycle/m: 80 m .. 2 m
        fc = 2.0 ** (k / 3)
        if not (1 / 80 <= fc <= 1 / 2):
            continue
        sel = (f >= fc * 2 ** (-1 / 6)) & (f < fc * 2 ** (1 / 6))
        db = 10 * np.log10(np.mean(pxx[sel]) / np.mean(g[sel]))
        assert abs(db) < 1.0, (1 / fc, db)


def _first_chunks_peak_bytes(duration_s: float) -> tuple[int, sc.SimulationResult]:
    """tracemalloc peak (bytes) of opening the stream of a run and taking its first two 1 s chunks."""
    s = sc.Scenario.from_dict({"seed": 4, "duration_s": duration_s, "speed_kmh": 200,
                               "irregularity": {"family": "german_low", "lambda_min_m": 1.0, "lambda_max_m": 50.0},
                               "sensors": {"positions": ["centre"], "imu": {"fs_hz": 200}},
                               "solver": {"oversample": 1, "segment_s": 60.0, "pad_s": 10.0}})
    tracemalloc.start()
    try:
        it = sc.simulate_chunks(s, chunk_s=1.0)
        first = next(it)
        next(it)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak, first


def test_month_long_stream_starts_in_bounded_memory_and_batch_refuses_it():
    """A 30-day scenario is valid for the streaming path (sim_node): opening it costs what a 1 h run
    costs (no per-duration arrays: 30 days at 200 Hz would be 518 M stamps = 4 GB), and its first
    chunk is the first chunk of the 1 h run with the same seed. The whole-run simulate() refuses it
    with a message naming duration_s."""
    peak_1h, first_1h = _first_chunks_peak_bytes(3600.0)
    peak_30d, first_30d = _first_chunks_peak_bytes(30 * 86400.0)
    assert peak_30d < 1.2 * peak_1h + 2e6
    assert np.array_equal(first_30d.t_ns, first_1h.t_ns)
    assert np.array_equal(first_30d.imu["centre"].acc_mps2, first_1h.imu["centre"].acc_mps2)
    month = sc.Scenario.from_dict({"duration_s": 30 * 86400.0, "speed_kmh": 200})
    month.validate()
    with pytest.raises(ValueError, match="duration_s"):
        sc.simulate(month)
    with pytest.raises(ValueError, match=r"duration_s.*2678400"):
        sc.Scenario.from_dict({"duration_s": 32 * 86400.0, "speed_kmh": 200}).validate()
