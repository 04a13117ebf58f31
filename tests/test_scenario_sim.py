"""Scenario YAML validation and simulate()/simulate_chunks() contracts."""

import numpy as np
import pytest

from track_sim.scenario import Scenario, simulate, simulate_chunks
from track_sim.vehicle.lateral import UnstableScenarioError


def test_validation_messages_name_the_key(tmp_path):
    bad = {"speedz": 3}
    with pytest.raises(ValueError, match="speedz"):
        Scenario.from_dict(bad)
    with pytest.raises(ValueError, match="speed_mps"):
        Scenario.from_dict({"speed_mps": 500})
    with pytest.raises(ValueError, match="fs_hz"):
        Scenario.from_dict({"sensors": {"imu": {"fs_hz": 300}}})
    with pytest.raises(ValueError, match="wheels\\[0\\].wheel"):
        Scenario.from_dict({"wheels": [{"wheel": 9, "order": 2, "amplitude_m": 1e-4}]})
    with pytest.raises(ValueError, match="unknown preset"):
        Scenario.from_dict({"vehicle": {"preset": "tgv"}})
    with pytest.raises(ValueError, match="overrides"):
        Scenario.from_dict({"vehicle": {"overrides": {"secondary.kq_npm": 1.0}}}).vehicle_params()
    p = tmp_path / "s.yaml"
    p.write_text("duration_s: -1\n")
    with pytest.raises(ValueError, match=r"s\.yaml.*duration_s"):
        Scenario.from_yaml(p)


def test_unstable_speed_refused_unless_allowed():
    s = Scenario(preset="seed004_lrv", speed_mps=25.0, duration_s=10, allow_unstable=True, irregularity=None,
                 overrides={"wheel_rail.conicity": 0.4})
    with pytest.raises(UnstableScenarioError, match="critical speed"):
        next(simulate_chunks(s.replace(allow_unstable=False)))


def test_simulate_contract_and_determinism():
    s = Scenario(duration_s=12.0, segment_s=10.0, pad_s=5.0, positions=("front_bogie", "centre"),
                 wheels=(), seed=4)
    r = simulate(s)
    n = int(12.0 * 256)
    assert r.t_ns.dtype == np.int64 and r.t_ns.shape == (n,)
    assert set(r.imu) == {"front_bogie", "centre"}
    assert r.imu["centre"].acc_mps2.shape == (n, 3) and r.imu["centre"].gyro_radps.shape == (n, 3)
    assert r.imu["centre"].acc_mps2[:, 2].mean() == pytest.approx(9.80665, abs=0.05)   # REP 145
    assert r.chainage_m[-1] == pytest.approx(s.speed_mps * (n - 1) / 256)
    chunks = list(simulate_chunks(s, chunk_s=1.5))
    assert len(chunks) == 8
    np.testing.assert_array_equal(np.concatenate([c.imu["centre"].acc_mps2 for c in chunks]), r.imu["centre"].acc_mps2)
    r2 = simulate(s)
    np.testing.assert_array_equal(r2.imu["front_bogie"].acc_mps2, r.imu["front_bogie"].acc_mps2)


def test_curve_quasi_static_cant_deficiency():
    # steady curve R = 4500 m, cant 140 mm at 250 km/h (seed 000 s.4.4 design curve): the floor IMU
    # reads v^2/R cos(phi) - g sin(phi) laterally and yaw rate v/R (seed 002 s.3)
    al = {"horizontal": [{"type": "straight", "length_m": 500},
                         {"type": "transition", "length_m": 270, "shape": "clothoid"},
                         {"type": "curve", "length_m": 3000, "radius_m": 4500, "cant_m": 0.14}]}
    v = 250 / 3.6
    s = Scenario(duration_s=30, speed_mps=v, irregularity=None, alignment=al, positions=("centre",),
                 segment_s=30.0)
    r = simulate(s)
    phi = np.arcsin(0.14 / 1.5)
    acc, gyro = r.imu["centre"].acc_mps2[-1], r.imu["centre"].gyro_radps[-1]
    assert acc[1] == pytest.approx(v**2 / 4500 * np.cos(phi) - 9.80665 * np.sin(phi), rel=1e-6)
    assert acc[2] == pytest.approx(v**2 / 4500 * np.sin(-phi) + 9.80665 * np.cos(phi), rel=1e-6)
    assert gyro[2] == pytest.approx(v / 4500, rel=1e-9)
    with pytest.raises(ValueError, match="alignment: covers"):
        s.replace(duration_s=300)


def test_route_speed_profile_and_longitudinal_acceleration():
    # H3's light-rail route starts from rest with max_accel 1.0 m/s^2 (speed limit 70 km/h)
    s = Scenario.from_dict({"route": "light_rail.yaml", "duration_s": 12.0, "solver": {"kind": "time"},
                            "vehicle": {"preset": "seed004_lrv", "payload": "rated"},
                            "sensors": {"positions": ["centre"], "imu": {"fs_hz": 200}},
                            "effects": {"irregularity": False}})
    r = simulate(s)
    assert r.speed_mps[0] == pytest.approx(0.0, abs=1e-6)
    assert np.all(np.diff(r.chainage_m) >= 0)
    t = (r.t_ns - r.t_ns[0]) / 1e9
    assert r.speed_mps[-1] == pytest.approx(1.0 * t[-1], rel=0.02)          # v = a t from rest
    ax = r.imu["centre"].acc_mps2[400:, 0]
    assert np.mean(ax) == pytest.approx(1.0, abs=0.05)                     # floor feels the traction
    with pytest.raises(ValueError, match="route"):
        s.replace(duration_s=10_000.0)


def test_wheel_defects_use_track_sim_wheels():
    with pytest.raises(ValueError, match="wheel_defects"):
        Scenario.from_dict({"wheel_defects": {"defects": [{"wheelset": 0, "side": "middle"}]}})
    base = dict(duration_s=4.0, segment_s=10.0, pad_s=2.0, positions=("bogie_front",), irregularity=None,
                preset="seed004_lrv", payload="rated", speed_mps=60 / 3.6)
    round_ = simulate(Scenario(**base))
    poly = simulate(Scenario(**base, wheel_defects={"defects": [
        {"wheelset": 0, "side": "right", "harmonics": [{"order": 6, "amplitude_m": 1e-4}]}]}))
    az0 = round_.imu["bogie_front"].acc_mps2[:, 2].std()
    az1 = poly.imu["bogie_front"].acc_mps2[:, 2].std()
    assert az0 < 1e-9 < az1                              # the polygon is the only excitation
    f = np.fft.rfftfreq(len(poly.t_ns), 1 / 256)
    spec = np.abs(np.fft.rfft(poly.imu["bogie_front"].acc_mps2[:, 2] - 9.80665))
    f_peak = f[np.argmax(spec)]
    assert f_peak == pytest.approx(6 * (60 / 3.6) / (2 * np.pi * 0.33), abs=0.5)   # seed 004 eq. 3.17


def test_non_numeric_value_names_the_key():
    with pytest.raises(ValueError, match="speed_kmh = 'fast'"):
        Scenario.from_dict({"speed_kmh": "fast"})


@pytest.mark.parametrize("data, key", [
    ({"speed_kmh": "200 km/h"}, "speed_kmh"), ({"solver": {"segment_s": "long"}}, "solver.segment_s"),
    ({"solver": {"pad_s": float("nan")}}, "solver.pad_s"), ({"start_chainage_m": float("inf")}, "start_chainage_m"),
    ({"start_chainage_m": "0 m"}, "start_chainage_m"), ({"irregularity_scale": float("nan")}, "irregularity_scale"),
    ({"geometry_filter_m": "35m"}, "geometry_filter_m"), ({"solver": {"oversample": "2"}}, "solver.oversample"),
    ({"wheels": [{"wheel": 1, "order": 2, "amplitude_m": "0.1 mm"}]}, "wheels[0].amplitude_m"),
    ({"wheels": [{"wheel": 1, "order": 2.5, "amplitude_m": 1e-4}]}, "wheels[0].order"),
    ({"effects": {"polygon": "yes"}}, "effects.polygon"), ({"truth": "yes"}, "truth"),
    ({"sensors": {"imu": {"acc_bias_mps2": ["a", 0, 0]}}}, "sensors.imu.acc_bias_mps2"),
    ({"sensors": {"imu": {"acc_noise_density_mps2_rthz": float("inf")}}}, "sensors.imu.acc_noise_density"),
])
def test_every_numeric_key_finite_and_typed(data, key):
    """Brief: bad input gets a clear error naming the key, never a silent wrong number (R-S1, R-S2)."""
    with pytest.raises(ValueError, match=key.replace(".", r"\.").replace("[", r"\[").replace("]", r"\]")):
        Scenario.from_dict(data)


def test_time_solver_segments_are_seamless():
    base = Scenario(duration_s=20.0, positions=("centre",), solver="time", seed=2)
    one = simulate(base.replace(segment_s=30.0)).imu["centre"].acc_mps2
    many = simulate(base.replace(segment_s=10.0)).imu["centre"].acc_mps2
    np.testing.assert_allclose(many, one, rtol=0, atol=1e-9 * np.abs(one).max())


def test_packaged_scenarios_load():
    from importlib.resources import files
    names = [p.name for p in files("track_sim").joinpath("scenarios").iterdir() if p.name.endswith(".yaml")]
    assert "default.yaml" in names
    for name in names:
        Scenario.from_yaml(str(files("track_sim") / "scenarios" / name))


def test_geometry_extension_is_seed000_construction():
    """seed 000 s.2.2-2.3: recording-car data (35 m high-pass) + an extension 35-300 m the same on both rails.
    Check with the wheel inputs (truth): the left-right difference has no content beyond 35 m (filter skirt
    aside), while the common vertical does; the spectrum level beyond 35 m is restored (vs the filtered track)."""
    from scipy.signal import welch
    base = dict(name="ext", seed=2, speed_mps=50.0, duration_s=100.0, positions=("centre",), truth=True,
                irregularity={"family": "german_low", "lambda_min_m": 1.0, "lambda_max_m": 300.0})
    ext = simulate(Scenario(**base, geometry_extension={"cutoff_m": 35.0, "lambda_max_m": 300.0}))
    filt = simulate(Scenario(**base, geometry_filter_m=35.0))
    plain = simulate(Scenario(**base))
    fs = 256.0

    def band(x, lam_lo, lam_hi):   # variance between wavelengths lam_lo..lam_hi at 50 m/s
        f, p = welch(x, fs, nperseg=8192)
        m = (f >= 50.0 / lam_hi) & (f <= 50.0 / lam_lo)
        return float(np.sum(p[m]) * (f[1] - f[0]))
    z = {k: r.excitation["vertical_m"] for k, r in (("ext", ext), ("filt", filt), ("plain", plain))}
    diff = {k: v[0] - v[1] for k, v in z.items()}
    mean = {k: 0.5 * (v[0] + v[1]) for k, v in z.items()}
    # cross level 60-250 m: far below the independent-rail track's
    assert band(diff["ext"], 60, 250) < 0.05 * band(diff["plain"], 60, 250)
    # common vertical 60-250 m: restored to the spectrum level (filtered track has < 10 % of it)
    assert 0.5 < band(mean["ext"], 60, 250) / band(mean["plain"], 60, 250) < 2.0
    assert band(mean["filt"], 60, 250) < 0.1 * band(mean["plain"], 60, 250)
    # below 35 m the extended track is the recording-car data (same as the filtered one)
    assert np.allclose(band(diff["ext"], 2, 10), band(diff["filt"], 2, 10), rtol=1e-6)


def test_geometry_extension_validation():
    with pytest.raises(ValueError, match="geometry_extension: unknown key"):
        Scenario.from_dict({"geometry_extension": {"cut": 35}})
    with pytest.raises(ValueError, match="give one"):
        Scenario.from_dict({"geometry_extension": {}, "geometry_filter_m": 35.0}).validate()
    with pytest.raises(ValueError, match="lambda_max_m"):
        Scenario.from_dict({"geometry_extension": {"cutoff_m": 35.0, "lambda_max_m": 20.0}}).validate()
    with pytest.raises(ValueError, match="identical_rails"):
        Scenario.from_dict({"geometry_extension": {"identical_rails": "yes"}}).validate()
    s = Scenario.from_dict({"geometry_extension": {"cutoff_m": 35}})
    s.validate()
    assert s.extension() == {"cutoff_m": 35.0, "lambda_max_m": 300.0, "identical_rails": True}


def _seat_run(seat, **kw):
    return simulate(Scenario(name="seat", seed=4, speed_mps=55.0, duration_s=60.0,
                             positions=("centre", {"name": "seat", "x_m": -7.1, "y_m": 1.0}), seat=seat, **kw))


def test_seat_channels_default_set_is_seed000_unity():
    """sensors.seat: true -> seed 000 s.3.3 channels; unity H: the floor signal of the first position, no DC;
    the fore-and-aft backrest comes from the vertical floor acceleration (seed 000 Fig. 6e)."""
    r = _seat_run(True)
    assert sorted(r.seat) == sorted(["seat_pan_x", "seat_pan_y", "seat_pan_z", "backrest_x", "backrest_y", "backrest_z"])
    floor = r.imu["centre"].acc_mps2
    z = floor[:, 2] - floor[:, 2].mean()
    assert np.allclose(r.seat["seat_pan_z"], z, atol=1e-9)
    assert np.allclose(r.seat["backrest_x"], z, atol=1e-9)
    assert np.allclose(r.seat["seat_pan_y"], floor[:, 1] - floor[:, 1].mean(), atol=1e-9)
    assert abs(r.seat["seat_pan_z"].mean()) < 1e-9
    # chunks carry no seat channels (simulate() only); IMU samples unchanged by the seat key
    r0 = _seat_run(None)
    assert r0.seat is None and np.array_equal(r0.imu["centre"].acc_mps2, floor)


def test_seat_sdof_and_measured_csv_transmissibility(tmp_path):
    """H = G_ab/G_aa (seed 000 eq. 1) re-estimated from the simulated floor and seat signals equals the SDOF
    closed form (1 + 2j zeta r)/(1 - r^2 + 2j zeta r) within 5 %; a measured H written to CSV gives the same."""
    from track_sim.sensors.seat import (
        SeatChannel,
        Transmissibility,
        estimate_transmissibility,
        write_transmissibility_csv,
    )
    fn, zeta = 4.5, 0.3
    r = _seat_run({"position": "seat", "channels": {"z": {"from": "z", "sdof": {"f_hz": fn, "zeta": zeta}}}})
    a = r.imu["seat"].acc_mps2[:, 2]
    t = estimate_transmissibility(a - a.mean(), r.seat["z"], 256.0, nperseg=2048)
    for f0 in (1.0, 2.0, 4.5, 8.0, 12.0):
        k = int(np.argmin(abs(t.freq_hz - f0)))
        rr = t.freq_hz[k] / fn
        h = (1 + 2j * zeta * rr) / (1 - rr**2 + 2j * zeta * rr)
        assert abs(t.h[k] - h) < 0.05 * abs(h), f0
    f = np.linspace(0.0, 128.0, 4097)
    meas = Transmissibility(f, SeatChannel("z", 2, sdof_f_hz=fn, sdof_zeta=zeta).response(f), np.ones_like(f))
    write_transmissibility_csv(str(tmp_path / "h.csv"), meas)
    r2 = _seat_run({"position": "seat", "channels": {"z": {"from": "z", "csv": str(tmp_path / "h.csv")}}})
    assert np.sqrt(np.mean((r2.seat["z"] - r.seat["z"]) ** 2)) < 0.01 * np.std(r.seat["z"])


def test_seat_key_validation():
    base = {"sensors": {"positions": ["centre"]}}
    for seat, msg in (({"channels": {"a": {"from": "q"}}}, "from"),
                      ({"channels": {"a": {"from": "z", "gain": 1, "csv": "x"}}}, "one of"),
                      ({"chanels": {}}, "unknown key"),
                      ({"channels": {"a": {"from": "z", "sdof": {"f_hz": 4.0}}}}, "sdof"),
                      ({"channels": {"a": {"from": "z", "gain": "1"}}}, "gain"),
                      ({"position": "rear_bogie"}, "not one of sensors.positions"),
                      ({"channels": {"a": {"from": "z", "csv": "/nonexistent.csv"}}}, "csv")):
        with pytest.raises(ValueError, match=msg):
            Scenario.from_dict({**base, "sensors": {**base["sensors"], "seat": seat}}).validate()
    Scenario.from_dict({**base, "sensors": {**base["sensors"], "seat": True}}).validate()
