"""Validation runs against the seeds (issue items 3 and 4): seed 000 section 4 ratios and seed 004
chapter 4 ride indices. Weighting: ``comfort_nodes.weighting`` (ISO 8041 / EN 12299 Wb, Wd, Wk) and
``comfort_nodes.statistics.en12299.n_mv``; if those are missing a local scipy fallback is NOT provided
(the comparison is then skipped with a message)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..scenario import Scenario, WheelPolygon, simulate

SEED000_PUBLISHED = {
    "a_w(300)/a_w(200)": 2.0,
    "a_w(400)/a_w(200)": 3.5,
    "underestimate >35 m removed, 250 km/h": 0.28,
    "underestimate >35 m removed, 400 km/h": 0.33,
    "underestimate no flexible modes, 200 km/h": 0.061,
    "underestimate no flexible modes, 400 km/h": 0.26,
}
SEED004_T43 = {30: (1.87, 1.85), 40: (2.04, 2.03), 50: (2.33, 2.28), 60: (2.52, 2.51), 70: (2.81, 2.79)}
SEED004_T49 = {30: (2.00, 2.57, 3.07), 40: (2.24, 2.94, 3.42), 50: (2.55, 3.24, 3.67), 60: (2.83, 3.47, 3.89),
               70: (3.14, 3.67, 4.07)}
SEED004_T41 = {1e-4: 2.86, 2e-4: 2.92, 3e-4: 3.01}


def _weighted(acc: np.ndarray, fs: float, names: tuple[str, str, str]) -> np.ndarray:
    from comfort_nodes.weighting import weight
    return np.stack([weight(acc[:, k] - acc[:, k].mean(), fs, names[k]) for k in range(3)], axis=1)


SEAT_000 = {"name": "seat", "x_m": -7.1, "y_m": 1.0}   # seed 000 s.2.1: window seat over the rear bogie


# ISO 2631-1 s.8.2 overall vibration total value as seed 000 s.4.1 uses it (seat pan, backrest and feet,
# root-sum-of-squares of the axis values times the multiplying factors). Rows: (location, floor axis
# feeding it, weighting, factor). The feet rest on the floor (exact); seat pan and backrest are the floor
# signal through a unity transmissibility (ASSUMED: seed 000 Fig. 6 is not in the text); the fore-and-aft
# backrest is derived from the vertical floor acceleration as seed 000 s.3.3 does (Fig. 6e); rotations
# are left out (seed 000 s.4.1: little contribution). Factors: ISO 2631-1 s.8.2.3 (backrest z 0.4; feet z 0.25,
# /work/shared/reference/weightings.md lists 0.4 as unverified).
ISO2631_TOTAL = (("seat x", 0, "Wd", 1.0), ("seat y", 1, "Wd", 1.0), ("seat z", 2, "Wk", 1.0),
                 ("backrest x", 2, "Wc", 0.8), ("backrest y", 1, "Wd", 0.5), ("backrest z", 2, "Wd", 0.4),
                 ("feet x", 0, "Wk", 0.25), ("feet y", 1, "Wk", 0.25), ("feet z", 2, "Wk", 0.25))
SEAT_PAN_PROXY = (("seat x", 0, "Wd", 1.0), ("seat y", 1, "Wd", 1.0), ("seat z", 2, "Wk", 1.0))


#: seed 000 s.4.1: "0.356 m/s^2 when applying a low-pass filter at 30 Hz to all the accelerations. The remaining
#: comparisons are therefore limited to 30 Hz." (filter type not given: 4th-order Butterworth, zero phase, ASSUMED)
SEED000_LOWPASS_HZ = 30.0


def axis_values_mps2(scen: Scenario, position: str = "seat",
                     terms: tuple[tuple[str, int, str, float], ...] = ISO2631_TOTAL,
                     lowpass_hz: float | None = SEED000_LOWPASS_HZ) -> dict[str, float]:
    """Factor x r.m.s. weighted acceleration of each ISO 2631-1 term (first 2 s dropped: filter settling);
    all accelerations low-passed at ``lowpass_hz`` first (seed 000 s.4.1; None: off)."""
    from comfort_nodes.weighting import weight
    r = simulate(scen)
    acc = r.imu[position].acc_mps2
    fs = scen.imu.fs_hz
    if lowpass_hz:
        import scipy.signal
        acc = scipy.signal.sosfiltfilt(scipy.signal.butter(4, lowpass_hz, fs=fs, output="sos"), acc, axis=0)
    skip = int(2 * fs)
    out = {}
    for name, axis, w, factor in terms:
        x = acc[:, axis] - acc[:, axis].mean()
        out[name] = factor * float(np.sqrt(np.mean(weight(x, fs, w)[skip:] ** 2)))
    return out


def overall_weighted_mps2(scen: Scenario, position: str = "seat",
                          terms: tuple[tuple[str, int, str, float], ...] = ISO2631_TOTAL,
                          lowpass_hz: float | None = SEED000_LOWPASS_HZ) -> float:
    """ISO 2631-1 overall value sqrt(sum (k a_w)^2) over ``terms`` (default: seed 000's total value)."""
    return float(np.sqrt(sum(v**2 for v in axis_values_mps2(scen, position, terms, lowpass_hz).values())))


def n_mv_of(scen: Scenario, position: str = "front_bogie") -> float:
    """EN 12299 N_MV (seed 004 eq. 3.18): 95th percentiles of 5 s RMS of Wd, Wd, Wb accelerations."""
    from comfort_nodes.statistics.en12299 import n_mv
    from comfort_nodes.statistics.percentile import percentile
    r = simulate(scen)
    fs = scen.imu.fs_hz
    aw = _weighted(r.imu[position].acc_mps2, fs, ("Wd", "Wd", "Wb"))[int(2 * fs):]
    n5 = int(5 * fs)
    nw = len(aw) // n5
    rms = np.sqrt(np.mean(aw[: nw * n5].reshape(nw, n5, 3) ** 2, axis=1))
    p95 = np.asarray(percentile(rms, 95.0, axis=0))
    return float(n_mv(*p95))


def seed000_hst_track(speed_kmh: float, **kw: Any) -> Scenario:
    """Representative high-speed track: German low-disturbance spectrum 1-300 m, 5 km (seed 000: 5 km),
    floor under the window seat over the rear bogie (y = 1.0 m, ASSUMED from 'by the window')."""
    base: dict[str, Any] = dict(name=f"seed000-{speed_kmh:.0f}", seed=3, preset="seed000_hst", speed_mps=speed_kmh / 3.6,
                duration_s=5000.0 / (speed_kmh / 3.6),
                irregularity={"family": "german_low", "lambda_min_m": 1.0, "lambda_max_m": 300.0},
                positions=(SEAT_000,), segment_s=120.0, pad_s=20.0)
    base.update(kw)
    return Scenario(**base)


#: seed 000 s.2.2-2.3: recording-car data (35 m high-pass) + 'extended track geometry' 35-300 m, the same on
#: the two rails (s.3.2/s.4.1 name this as the cause of the under-predicted roll)
SEED000_EXTENSION = {"cutoff_m": 35.0, "lambda_max_m": 300.0, "identical_rails": True}


def seed000_findings(family: str = "german_low", terms: tuple[tuple[str, int, str, float], ...] = ISO2631_TOTAL,
                     construction: str = "extended", lowpass_hz: float | None = SEED000_LOWPASS_HZ
                     ) -> list[tuple[str, float, float, float]]:
    """Rows (finding, published, predicted, predicted/published) on a track of spectrum ``family``.

    ``construction="extended"`` builds the track as seed 000 did (recording-car data high-passed at 35 m plus
    an extension 35-300 m identical on both rails, ``SEED000_EXTENSION``); the '>35 m removed' run is the
    recording-car data alone. ``"plain"``: the spectrum 1-300 m on independent rails (before H4c)."""
    irr = {"family": family, "lambda_min_m": 1.0, "lambda_max_m": 300.0}
    full: dict[str, Any] = {"geometry_extension": dict(SEED000_EXTENSION)} if construction == "extended" else {}
    if construction not in ("extended", "plain"):
        raise ValueError(f"construction {construction!r}: 'extended' or 'plain'")

    def ow(v: float, **kw: Any) -> float:
        return overall_weighted_mps2(seed000_hst_track(v, irregularity=irr, **kw), terms=terms, lowpass_hz=lowpass_hz)
    aw = {v: ow(v, **full) for v in (200, 250, 300, 400)}
    filt = {v: ow(v, geometry_filter_m=35.0) for v in (250, 400)}
    eff = {"flexible_modes": False, "polygon": True, "irregularity": True, "lateral": True, "vertical": True,
           "quasi_static": True}
    rigid = {v: ow(v, effects=eff, **full) for v in (200, 400)}
    pred = {
        "a_w(300)/a_w(200)": aw[300] / aw[200],
        "a_w(400)/a_w(200)": aw[400] / aw[200],
        "underestimate >35 m removed, 250 km/h": 1 - filt[250] / aw[250],
        "underestimate >35 m removed, 400 km/h": 1 - filt[400] / aw[400],
        "underestimate no flexible modes, 200 km/h": 1 - rigid[200] / aw[200],
        "underestimate no flexible modes, 400 km/h": 1 - rigid[400] / aw[400],
    }
    return [(k, SEED000_PUBLISHED[k], pred[k], pred[k] / SEED000_PUBLISHED[k]) for k in SEED000_PUBLISHED]


def seed000_contributions(family: str = "german_low", speeds_kmh: tuple[float, ...] = (200, 250, 300, 350, 400)
                          ) -> list[tuple[float, float, float, float]]:
    """Seed 000 Fig. 9 analogue: rows (speed, all, vertical irregularities only, lateral irregularities only)
    of the overall weighted acceleration (m/s^2) on the extended track. Seed 000 s.4.2: 'At all speeds, the
    vibration caused by the vertical irregularities dominates the overall level'."""
    irr = {"family": family, "lambda_min_m": 1.0, "lambda_max_m": 300.0}
    on = {k: True for k in ("flexible_modes", "polygon", "irregularity", "lateral", "vertical", "quasi_static")}
    rows = []
    for v in speeds_kmh:
        vals = [overall_weighted_mps2(seed000_hst_track(v, irregularity=irr, geometry_extension=dict(SEED000_EXTENSION),
                                                        effects={**on, **off}))
                for off in ({}, {"lateral": False}, {"vertical": False})]
        rows.append((float(v), vals[0], vals[1], vals[2]))
    return rows


LRV_TRACK = {"family": "german_high", "lambda_min_m": 1.0, "lambda_max_m": 120.0}


def lrv_scenario(speed_kmh: float, scale: float, wheels: tuple[WheelPolygon, ...] = (),
                 payload: str = "rated", sensor: str = "front_bogie",
                 irregularity: dict[str, Any] | None = None) -> Scenario:
    """Seed 004 run: LRV, straight track (default German high-disturbance spectrum 1-120 m), 300 s (one N_MV block)."""
    return Scenario(name=f"lrv-{speed_kmh:.0f}", seed=5, preset="seed004_lrv", payload=payload,
                    speed_mps=speed_kmh / 3.6, duration_s=302.0,
                    irregularity=dict(irregularity or LRV_TRACK),
                    irregularity_scale=scale, wheels=wheels, positions=(sensor,), segment_s=310.0,
                    pad_s=20.0)


def seed004_tables() -> dict[str, list[tuple]]:
    """Calibrate the track scale at 70 km/h (Table 4.3, no polygon, 2.79) then predict Tables 4.3, 4.9, 4.1.

    Polygon on the right wheel of the first wheelset (wheel 1), seed 004 chapter 4. Amplitudes not
    given for Tables 4.3/4.9 are ASSUMED 0.1 mm (first order for Table 4.3).
    """
    n1 = n_mv_of(lrv_scenario(70, 1.0))
    scale = 2.79 / n1                      # N_MV is linear in the track amplitude for the linear model
    out: dict[str, list[tuple]] = {"calibration": [("track scale", scale)]}
    rows = []
    for v, (pub_p, pub_np) in SEED004_T43.items():
        np_ = n_mv_of(lrv_scenario(v, scale))
        pp = n_mv_of(lrv_scenario(v, scale, (WheelPolygon(1, 1, 1e-4),)))
        rows.append((v, pub_p, pp, pub_np, np_))
    out["table 4.3"] = rows
    rows2: list[tuple] = []
    for v, pubs in SEED004_T49.items():
        pred = [n_mv_of(lrv_scenario(v, scale, (WheelPolygon(1, order, 1e-4),))) for order in (2, 4, 6)]
        rows2.append((v, *pubs, *pred))
    out["table 4.9"] = rows2
    out["table 4.1"] = [(a, pub, n_mv_of(lrv_scenario(70, scale, (WheelPolygon(1, 1, a),))))
                        for a, pub in SEED004_T41.items()]
    return out


def seed004_speed_trend(irregularity: dict[str, Any] | None = None) -> tuple[float, list[tuple[int, float, float]]]:
    """Table 4.3 without polygon on another track: scale calibrated at 70 km/h to 2.79, then rows
    (speed, published, predicted) for 30-70 km/h (H4c diagnosis of the low-speed deficit)."""
    scale = 2.79 / n_mv_of(lrv_scenario(70, 1.0, irregularity=irregularity))
    return scale, [(v, pub_np, n_mv_of(lrv_scenario(v, scale, irregularity=irregularity)))
                   for v, (_pub_p, pub_np) in SEED004_T43.items()]


def seed004_table49_axle() -> tuple[float, list[tuple]]:
    """Table 4.9 with the accelerometer on the leading axle (seed 004 s.3.9: "the sensors were defined in
    the front wheelset"), track scale calibrated there to 2.79 at 70 km/h without polygon."""
    pos = "wheelset_front"
    scale = 2.79 / n_mv_of(lrv_scenario(70, 1.0, sensor=pos), pos)
    rows: list[tuple] = []
    for v, pubs in SEED004_T49.items():
        pred = [n_mv_of(lrv_scenario(v, scale, (WheelPolygon(1, order, 1e-4),), sensor=pos), pos)
                for order in (2, 4, 6)]
        rows.append((v, *pubs, *pred))
    return scale, rows


def speed_exponent(speeds_kmh: list[float], values: list[float]) -> float:
    """Least-squares slope p of log(value) = p log(v) + c (N_MV ~ v^p)."""
    return float(np.polyfit(np.log(speeds_kmh), np.log(values), 1)[0])


def polygon_increment_mps2(n_with: float, n_without: float) -> float:
    """Weighted a95 the polygon adds, from N_MV = 6 sqrt(sum a95^2) (seed 004 eq. 3.18), taking the
    polygon response as an extra component uncorrelated with the track response."""
    return float(np.sqrt(max(n_with**2 - n_without**2, 0.0)) / 6.0)


def sdof_transmissibility(f_hz: float, k_npm: float, c_nspm: float, m_kg: float) -> float:
    """|X/Y| of a base-excited Kelvin-Voigt SDOF: sqrt(1 + (2 zeta r)^2) / sqrt((1 - r^2)^2 + (2 zeta r)^2)."""
    fn = np.sqrt(k_npm / m_kg) / (2 * np.pi)
    zeta = c_nspm / (2 * np.sqrt(k_npm * m_kg))
    r = f_hz / fn
    return float(np.sqrt(1 + (2 * zeta * r) ** 2) / np.sqrt((1 - r**2) ** 2 + (2 * zeta * r) ** 2))


def two_stage_transmissibility(params: Any, f_hz: float) -> float:
    """Closed-form axle-to-car-body bounce transmissibility: car body on the 4 secondary elements times
    bogie on its 4 primary elements, each stage an SDOF (stages uncoupled, upper bound away from the
    resonances). Ignores pitch/roll paths and the rail; an order-of-magnitude check of the model."""
    sec, pri = params.secondary, params.primary
    return (sdof_transmissibility(f_hz, 4 * sec.kz_npm, 4 * sec.cz_nspm, params.carbody.mass_kg)
            * sdof_transmissibility(f_hz, 4 * pri.kz_npm, 4 * pri.cz_nspm, params.bogie.mass_kg))


def seed004_polygon_plausibility(order: int = 6, amplitude_m: float = 1e-4, speed_kmh: float = 70.0
                                 ) -> dict[str, float]:
    """Is the thesis's polygon effect on the car floor physically possible? (seed 004 Tables 4.3, 4.9)

    Compares the weighted a95 that the polygon adds at the floor over the front bogie, as implied by the
    thesis (Table 4.9 with polygon vs Table 4.3 without, 70 km/h), with what the model gives at the floor
    and at the leading axle, each on a track calibrated to N_MV 2.79 at that position. The ratio
    floor/axle is the transmissibility the thesis's figure would need (rigid car body, seed 004 s.5).
    """
    params = lrv_scenario(speed_kmh, 1.0).vehicle_params()
    r0 = params.geometry.wheel_radius_m
    v = speed_kmh / 3.6
    pub_with = SEED004_T49[int(speed_kmh)][(2, 4, 6).index(order)]
    pub_without = SEED004_T43[int(speed_kmh)][1]
    out: dict[str, float] = {"order": order, "amplitude_m": amplitude_m, "speed_kmh": speed_kmh,
                             "frequency_hz": order * v / (2 * np.pi * r0),
                             "wheel_centre_acc_amplitude_mps2": amplitude_m * (order * v / r0) ** 2,
                             "thesis_floor_increment_mps2": polygon_increment_mps2(pub_with, pub_without)}
    for pos, key in (("front_bogie", "floor"), ("wheelset_front", "axle")):
        scale = 2.79 / n_mv_of(lrv_scenario(speed_kmh, 1.0, sensor=pos), pos)
        n0 = n_mv_of(lrv_scenario(speed_kmh, scale, sensor=pos), pos)
        n1 = n_mv_of(lrv_scenario(speed_kmh, scale, (WheelPolygon(1, order, amplitude_m),), sensor=pos), pos)
        out[f"model_{key}_increment_mps2"] = polygon_increment_mps2(n1, n0)
    out["model_floor_over_axle"] = out["model_floor_increment_mps2"] / out["model_axle_increment_mps2"]
    out["closed_form_floor_over_axle"] = two_stage_transmissibility(params, out["frequency_hz"])
    out["needed_floor_over_axle"] = out["thesis_floor_increment_mps2"] / out["model_axle_increment_mps2"]
    return out


#: seed 000 s.4.1: overall r.m.s. weighted acceleration measured at the passenger seat, 210 km/h, 30 Hz low-pass
SEED000_MEASURED_210_MPS2 = 0.356


def seed000_level_210(family: str = "german_low") -> float:
    """Overall weighted acceleration (m/s^2) on the extended track at 210 km/h (compare 0.356 measured)."""
    irr = {"family": family, "lambda_min_m": 1.0, "lambda_max_m": 300.0}
    return overall_weighted_mps2(seed000_hst_track(210, irregularity=irr, geometry_extension=dict(SEED000_EXTENSION)))


def _main() -> None:
    """``python -m track_sim.vehicle.validation``: seed 000 findings (extended track), the absolute level at
    210 km/h and the Fig. 9 analogue."""
    for fam in ("german_low", "china_hsr"):
        print(f"{fam}: overall weighted at 210 km/h {seed000_level_210(fam):.3f} m/s^2 "
              f"(seed 000 s.4.1 measured {SEED000_MEASURED_210_MPS2})")
    print(f"{'finding':45s} {'published':>9s} {'predicted':>9s} {'ratio':>6s}  within x1.5")
    for name, pub, pred, ratio in seed000_findings():
        print(f"{name:45s} {pub:9.3f} {pred:9.3f} {ratio:6.2f}  {'yes' if 1 / 1.5 <= ratio <= 1.5 else 'no'}")
    print("overall weighted acceleration [m/s^2] (seed 000 Fig. 9 analogue): speed, all, vertical irr., lateral irr.")
    for v, a, vv, ll in seed000_contributions():
        print(f"  {v:5.0f} km/h  {a:.3f}  {vv:.3f}  {ll:.3f}{'  <- lateral dominates' if ll > vv else ''}")


if __name__ == "__main__":
    _main()
