"""IMU model effects (REP 145 gravity, noise density, bias, saturation, quantisation, piezo, anti-alias,
jitter, misalignment) and the seat transmissibility H = G_ab / G_aa (seed 000 eq. 1)."""

import dataclasses

import numpy as np
import pytest

from track_sim.sensors.imu import ImuConfig, ImuModel, gravity_body, measure, timestamps_ns
from track_sim.sensors.seat import apply_transmissibility, estimate_transmissibility

G = 9.80665
OFF = ImuConfig(fs_hz=256.0, gravity=False, antialias=False)


def _run(cfg, acc, gyro=None, roll=None, pitch=None, fs=512.0, seed=0):
    n = len(acc)
    gyro = np.zeros((n, 3)) if gyro is None else gyro
    roll = np.zeros(n) if roll is None else roll
    pitch = np.zeros(n) if pitch is None else pitch
    return measure(acc, gyro, roll, pitch, fs, cfg, np.random.default_rng(seed))


def test_gravity_projection_rep145():
    assert gravity_body(np.array(0.0), np.array(0.0)) == pytest.approx([0, 0, G])
    # positive roll lifts the left (+y) side: +g sin(roll) on y; positive pitch (nose down): -g sin on x
    assert gravity_body(np.array(0.1), np.array(0.0)) == pytest.approx([0, G * np.sin(0.1), G * np.cos(0.1)])
    assert gravity_body(np.array(0.0), np.array(0.05)) == pytest.approx([-G * np.sin(0.05), 0, G * np.cos(0.05)])
    acc, _ = _run(dataclasses.replace(OFF, gravity=True), np.zeros((1024, 3)))
    assert acc.mean(0) == pytest.approx([0, 0, G])


def test_noise_density_bias_range_lsb():
    n = 2 ** 16
    cfg = dataclasses.replace(OFF, acc_noise_density_mps2_rthz=1e-3, acc_bias_mps2=(0.1, 0.0, -0.2))
    acc, _ = _run(cfg, np.zeros((n, 3)))
    assert acc.std(0) == pytest.approx(np.full(3, 1e-3 * np.sqrt(128.0)), rel=0.03)
    assert acc.mean(0) == pytest.approx([0.1, 0, -0.2], abs=2e-4)
    big = np.full((512, 3), 50.0)
    acc, _ = _run(dataclasses.replace(OFF, acc_range_mps2=20.0), big)
    assert np.all(acc == 20.0)
    acc, _ = _run(dataclasses.replace(OFF, acc_lsb_mps2=0.01), np.full((512, 3), 0.123456))
    assert acc[0] == pytest.approx([0.12, 0.12, 0.12])


def test_piezo_highpass_starts_in_steady_state():
    # the sensor ran before the simulation: gravity (DC) gives no start-up ring on z from the first sample
    fs = 512.0
    acc = np.zeros((int(fs * 4), 3))
    acc[:, 2] = 9.81
    out, _ = _run(dataclasses.replace(OFF, piezo_highpass_hz=1.0), acc, fs=fs)
    assert np.max(np.abs(out[:, 2])) < 1e-9


def test_piezo_highpass_removes_dc_and_antialias():
    fs = 1024.0
    t = np.arange(int(fs * 20)) / fs
    acc = np.zeros((len(t), 3))
    acc[:, 2] = 1.0 + 0.1 * np.sin(2 * np.pi * 5 * t)
    out, _ = _run(dataclasses.replace(OFF, piezo_highpass_hz=0.2), acc, fs=fs)
    tail = out[len(out) // 2:, 2]
    assert abs(tail.mean()) < 5e-3                    # no DC (seed 000 s.2.1)
    assert tail.std() == pytest.approx(0.1 / np.sqrt(2), rel=0.05)
    # 200 Hz tone aliases to 56 Hz at 256 Hz without the filter; the filter removes it
    acc = np.zeros((len(t), 3))
    acc[:, 0] = np.sin(2 * np.pi * 200 * t)
    raw, _ = _run(OFF, acc, fs=fs)
    filt, _ = _run(dataclasses.replace(OFF, antialias=True), acc, fs=fs)
    assert raw[1000:, 0].std() > 0.5
    assert filt[1000:, 0].std() < 0.01


def test_misalignment_and_jitter():
    cfg = dataclasses.replace(OFF, gravity=True, misalignment_rad=(0.0, 0.0, np.pi / 2))
    acc = np.zeros((512, 3))
    acc[:, 0] = 1.0                                    # 1 m/s^2 forward
    out, _ = _run(cfg, acc)
    assert out[0] == pytest.approx([0.0, -1.0, G], abs=1e-9)   # sensor yawed +90 deg: body x is sensor -y
    t = timestamps_ns(0, 10000, 256.0, 1e5, np.random.default_rng(0))
    nominal = np.round(np.arange(10000) * 1e9 / 256).astype(np.int64)
    assert np.std(t - nominal) == pytest.approx(1e5, rel=0.05)
    assert np.all(np.diff(t) > 0)


def test_streaming_equals_batch():
    cfg = ImuConfig(fs_hz=256.0, acc_noise_density_mps2_rthz=1e-3, gyro_noise_density_radps_rthz=1e-4,
                    piezo_highpass_hz=0.3)
    rng = np.random.default_rng(3)
    n = 4096
    acc, gyro, roll = rng.standard_normal((n, 3)), rng.standard_normal((n, 3)), 0.01 * rng.standard_normal(n)
    a1, g1 = ImuModel(cfg, 1024.0, np.random.default_rng(9)).process(acc, gyro, roll, roll)
    m = ImuModel(cfg, 1024.0, np.random.default_rng(9))
    parts = [m.process(acc[i:i + 777], gyro[i:i + 777], roll[i:i + 777], roll[i:i + 777]) for i in range(0, n, 777)]
    np.testing.assert_allclose(np.vstack([p[0] for p in parts]), a1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.vstack([p[1] for p in parts]), g1, rtol=0, atol=1e-12)


def test_seat_transmissibility_recovers_known_filter():
    import scipy.signal
    fs = 256.0
    rng = np.random.default_rng(0)
    a = rng.standard_normal(2 ** 17)
    b_, a_ = scipy.signal.butter(2, 4.0, fs=fs)        # a "seat" with a 4 Hz low-pass
    b = scipy.signal.lfilter(b_, a_, a)
    tr = estimate_transmissibility(a, b, fs, nperseg=1024)
    _, h_true = scipy.signal.freqz(b_, a_, worN=tr.freq_hz, fs=fs)
    band = (tr.freq_hz > 0.5) & (tr.freq_hz < 20)
    np.testing.assert_allclose(np.abs(tr.h[band]), np.abs(h_true[band]), rtol=0.05, atol=0.01)
    est = apply_transmissibility(a, fs, tr)
    assert np.std(est - b) < 0.1 * np.std(b)
