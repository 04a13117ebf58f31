"""The library of candidate unmodelled effects: for each, a signature test (evidence for and
against, a score in 0..1, starting values) and a fit of its parameters by re-simulating the run with
the effect switched on in the user's model (the backend).

Keys: long_wavelength, flexible_modes, wheel_polygon, wheel_flat, suspension, payload, conicity,
sensor_highpass, sensor_noise, sensor_misalignment, track_stiffness.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage, signal, stats

from .backend import Backend
from .fit import (
    COHERENT_MIN_DB,
    LINE_MIN_DB,
    CoherentLines,
    G,
    LineObjective,
    Objective,
    apply_sensor_edits,
    fit_additive,
    max_wheel_order,
    search_log,
)
from .localise import Spectra, spectra
from .recording import FRAME_POSITIONS, Recording, bogie_positions
from .signatures import (
    OrderSpectrum,
    half_power_damping,
    order_spectrum,
    peak_in_band,
    smoothed_ratio_db,
    wheel_order_prominence,
    wheel_orders,
)

SENSOR_KEYS = ("sensor_highpass", "sensor_noise", "sensor_misalignment")


def _sig(x: float) -> float:
    return float(1 / (1 + np.exp(-x)))


@dataclass
class Evidence:
    score: float
    for_: list[str] = field(default_factory=list)
    against: list[str] = field(default_factory=list)
    init: dict = field(default_factory=dict)


@dataclass
class FitResult:
    key: str
    params: dict
    distance_db: float
    sim: Recording
    n_sims: int = 0
    reduction: float | None = None  # set when the candidate's shrink is not the spectral one (DC evidence)

    def shrink(self, d0_db: float) -> float:
        """The candidate's shrink of the gap: ``reduction`` when set, else 1 - distance / d0."""
        if self.reduction is not None:
            return self.reduction
        return (d0_db - self.distance_db) / d0_db if d0_db > 0 else 0.0


class Context:
    """Everything a candidate needs: measured and baseline simulated runs, the fit mask, the backend."""

    def __init__(self, meas: Recording, base: Recording, backend: Backend, x0_m: float, fit_mask: np.ndarray,
                 base_edits: dict | None = None) -> None:
        self.meas, self.base, self.backend, self.x0_m = meas, base, backend, x0_m
        self.fit_mask = fit_mask
        self.base_edits = dict(base_edits or {})
        self.obj = Objective(meas, fit_mask)
        self.d0 = self.obj(base)
        self.p0 = self.obj.powers(base)
        mf, bf = meas.select(fit_mask), base.select(fit_mask)
        self.sp_m: Spectra = self.obj.sp_meas
        self.sp_b: Spectra = spectra(bf)
        self.ratio = smoothed_ratio_db(self.sp_m, self.sp_b, 3)
        self.f = self.sp_m.f_hz
        self.v = mf.mean_speed_mps
        self.r_wheel = backend.wheel_radius_m
        self.positions = [p for p in self.sp_m.psd if p in self.sp_b.psd]
        # car-body floor sensors (what comfort and the car body's modes are read on) and bogie-frame sensors
        # (where wheel and track sources stand out: one suspension stage from the wheelsets, not two)
        self.frames = [p for p in FRAME_POSITIONS if p in self.positions]
        self.body = [p for p in self.positions if p not in FRAME_POSITIONS] or self.positions
        self._om: tuple[OrderSpectrum, OrderSpectrum] | None = None
        self._lines: LineObjective | None = None
        self._coherent: CoherentLines | None = None
        self.mf, self.bf = mf, bf

    def orders(self) -> tuple[OrderSpectrum, OrderSpectrum]:
        if self._om is None:
            self._om = (order_spectrum(self.mf, self.r_wheel), order_spectrum(self.bf, self.r_wheel))
        return self._om

    @property
    def lines(self) -> LineObjective:
        """The wheel-order line objective of this baseline (fitting part, every position)."""
        if self._lines is None:
            om, ob = self.orders()
            self._lines = LineObjective(om, ob, self.fit_mask, self.positions, self.max_order, self.r_wheel)
        return self._lines

    @property
    def coherent(self) -> CoherentLines:
        """The coherent wheel-order lines of this baseline (fitting part, over the bogies)."""
        if self._coherent is None:
            self._coherent = CoherentLines(self.mf, self.bf, self.fit_mask, self.bogies, self.max_order,
                                           self.r_wheel)
        return self._coherent

    def simulate(self, edits: dict) -> Recording:
        allp = {**self.base_edits, **edits}
        model = {k: v for k, v in allp.items() if k not in SENSOR_KEYS}
        rec = self.backend.simulate(model, self.meas.t_s, self.meas.speed_mps, self.x0_m)
        return apply_sensor_edits(rec, {k: v for k, v in allp.items() if k in SENSOR_KEYS})

    def band_mean(self, lo: float, hi: float, axes: tuple[int, ...], positions: list[str] | None = None) -> np.ndarray:
        sel = (self.f >= lo) & (self.f <= hi)
        ps = positions or self.positions
        if not np.any(sel):
            return np.zeros(len(ps))
        return np.array([float(np.mean(self.ratio[p][sel][:, list(axes)])) for p in ps])

    @property
    def model_has_mode(self) -> bool:
        """The simulated run has a car-body bending mode: the user's model has one (optional backend method
        ``bending_mode_hz``; assumed when the backend does not say) or one was fitted in (base_edits)."""
        if "flexible_modes" in self.base_edits:
            return True
        f = getattr(self.backend, "bending_mode_hz", None)
        return f() is not None if callable(f) else True

    @property
    def body_ends(self) -> list[str]:
        """Car-body floor sensors over the bogies (near the bending mode's antinodes at the ends)."""
        return bogie_positions(self.body)

    @property
    def bogies(self) -> list[str]:
        """Where a wheel or track source is read (:func:`recording.bogie_positions`)."""
        return bogie_positions(self.positions)

    @property
    def max_order(self) -> int:
        """Highest wheel order in the analysed bands at the fitting part's mean speed (:func:`max_wheel_order`)."""
        return max_wheel_order(self.meas.fs_hz, self.v, self.r_wheel)


DC_CREDIT = 0.9  # share of the gap credited to a sensor effect for the DC difference it explains (one number)


def dc_explained(ctx: Context, sim: Recording, axis: int) -> float:
    """Share of the measured-minus-simulated mean reading on ``axis`` (position mean, fitting part) that
    ``sim`` removes: 1 - |after| / |before| (a sensor effect's DC: misalignment's gravity leak on y, a
    high-pass's lost gravity on z)."""
    def dc(rec: Recording) -> float:
        return float(np.mean([np.mean(ctx.mf.acc[p][:, axis]) - np.mean(rec.acc[p][:, axis]) for p in ctx.positions]))

    return 1 - abs(dc(sim.select(ctx.fit_mask))) / max(abs(dc(ctx.bf)), 1e-12)


class Candidate:
    key = ""
    title = ""
    kind = ""  # track-fixed | vehicle-fixed | wheel-fixed | sensor

    def evidence(self, ctx: Context) -> Evidence:
        raise NotImplementedError

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        raise NotImplementedError

    def _additive(self, ctx: Context, unit: dict, scale_key: str, unit_value: float, power: float = 2.0) -> FitResult:
        """Fit an effect whose output power grows as (param/unit)^power on top of the baseline."""
        s1 = ctx.simulate(unit)
        p1 = np.maximum(ctx.obj.powers(s1) - ctx.p0, 0.0)
        alpha, _ = fit_additive(ctx.obj.pm, ctx.p0, p1)
        params = dict(unit[self.key])
        params[scale_key] = unit_value * alpha ** (1.0 / power)
        if alpha <= 0:
            return FitResult(self.key, params, ctx.d0, ctx.base, 1)
        sim = ctx.simulate({self.key: params})
        return FitResult(self.key, params, ctx.obj(sim), sim, 2)

    def _scalar(self, ctx: Context, name: str, lo: float, hi: float, maxiter: int = 4) -> FitResult:
        sims: dict[float, Recording] = {}

        def d(x: float) -> float:
            sims[x] = ctx.simulate({self.key: {name: x}})
            return ctx.obj(sims[x])

        x, dist = search_log(d, lo, hi, maxiter)
        return FitResult(self.key, {name: x}, dist, sims.get(x) or ctx.simulate({self.key: {name: x}}), len(sims))


class LongWavelength(Candidate):
    key, title, kind = "long_wavelength", "long-wavelength irregularities missing (e.g. geometry filtered at 35 m)", "track-fixed"

    def evidence(self, ctx: Context) -> Evidence:
        f_cut = ctx.v / 30.0
        low = ctx.band_mean(0.2, f_cut, (1, 2))
        mid = ctx.band_mean(max(f_cut * 2, 2.0), 8.0, (1, 2))
        ev = Evidence(0.0, init={"cutoff_m": 35.0})
        lw = float(np.mean(low))
        ev.score = _sig((lw - 1.5) / 0.8) * (1.0 if np.std(low) < 3 else 0.5) * _sig((lw - float(np.mean(mid)) - 1.0) / 0.8)
        (ev.for_ if lw > 1.5 else ev.against).append(
            f"measured/simulated at wavelengths > 30 m (f < {f_cut:.2f} Hz at {ctx.v:.1f} m/s): {lw:+.1f} dB mean over positions "
            f"(spread {np.std(low):.1f} dB)")
        if np.mean(mid) > lw - 1:
            ev.against.append(f"the excess is not confined to long wavelengths (2-8 Hz: {np.mean(mid):+.1f} dB)")
        return ev

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        return self._additive(ctx, {self.key: {"level": 1.0, "cutoff_m": ev.init["cutoff_m"]}}, "level", 1.0)


class FlexibleModes(Candidate):
    key, title, kind = "flexible_modes", "car-body flexible (bending) modes missing", "vehicle-fixed"

    def evidence(self, ctx: Context) -> Evidence:
        peaks = {p: peak_in_band(ctx.f, ctx.ratio[p][:, 2], 6.0, 22.0) for p in ctx.body}
        ref = "centre" if "centre" in peaks else ctx.body[0]
        f0, ex_c = peaks[ref]
        ends = [peaks[p][1] for p in ctx.body_ends]
        mids = [peaks[p][1] for p in ("front_5m", "rear_5m") if p in peaks]
        ev = Evidence(0.0)
        order = 2 * np.pi * ctx.r_wheel * f0 / ctx.v
        zeta = half_power_damping(ctx.f, ctx.sp_m.psd[ref][:, 2], f0) if np.isfinite(f0) else 0.02
        ev.init = {"f_hz": f0, "zeta": zeta}
        ex = float(max([ex_c, *ends]))
        pattern = (min(float(ex_c), float(np.mean(ends))) - float(np.mean(mids))) if mids and ends else 0.0
        ev.score = _sig((ex - 3.0) / 1.2) * _sig((pattern + 0.5) / 1.0)
        if np.isfinite(f0) and ctx.model_has_mode:  # a mode can only be "off" when the model has one
            near = (np.abs(ctx.f / f0 - 1) < 0.25) & (ctx.f > 4.0)
            deficit = float(np.min(ctx.ratio[ref][near, 2])) if np.any(near) else 0.0
            if deficit < -4.0:
                fd = float(ctx.f[near][int(np.argmin(ctx.ratio[ref][near, 2]))])
                ev.score *= 0.25
                ev.against.append(f"excess at {f0:.2f} Hz paired with a {deficit:.1f} dB deficit at {fd:.2f} Hz: "
                                  "a mode frequency off rather than a mode missing")
        (ev.for_ if ex > 3 else ev.against).append(f"narrow vertical excess {ex_c:+.1f} dB at {f0:.2f} Hz at {ref}")
        if mids and ends:
            (ev.for_ if pattern > 0 else ev.against).append(
                f"position pattern: centre {ex_c:+.1f} dB, ends {np.mean(ends):+.1f} dB, ±5 m (near nodes) {np.mean(mids):+.1f} dB")
        if abs(order - round(order)) < 0.05 and round(order) >= 1:
            ev.against.append(f"{f0:.2f} Hz is also wheel order {order:.2f} at this speed")
        return ev

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        f0, z0 = ev.init["f_hz"], ev.init["zeta"]
        if not np.isfinite(f0):
            return FitResult(self.key, {}, ctx.d0, ctx.base)
        best: FitResult | None = None
        n = 0
        for f, z in ((f0, z0), (f0, z0 * 0.5), (f0, min(z0 * 2, 0.15)), (f0 * 0.98, z0), (f0 * 1.02, z0)):
            sim = ctx.simulate({self.key: {"f_hz": f, "zeta": z}})
            n += 1
            d = ctx.obj(sim)
            if best is None or d < best.distance_db:
                best = FitResult(self.key, {"f_hz": f, "zeta": z}, d, sim)
        assert best is not None
        best.n_sims = n
        return best


class WheelPolygon(Candidate):
    key, title, kind = "wheel_polygon", "polygonised wheel", "wheel-fixed"

    def evidence(self, ctx: Context) -> Evidence:
        om, ob = ctx.orders()
        nmax = ctx.max_order
        # a line shows as power excess or as prominence over its own ±1-order neighbourhood (the latter
        # survives a broadband change of floor or transmission); the comb (many orders: impacts) is
        # counted on the prominence only, so a raised noise floor near the top is no comb
        prom = wheel_order_prominence(om, ob, ctx.bogies, nmax, half_width=0.06)
        # and on the coherent residual (signatures.coherent_line_powers), which sees a line under the track's
        # own content; its threshold COHERENT_MIN_DB maps onto LINE_MIN_DB (one window: noisier entries)
        e = np.maximum(wheel_orders(om, ob, ctx.bogies, nmax), prom)
        if ctx.coherent.seen:  # (a comb there is not: see CoherentLines)
            e = np.maximum(e, ctx.coherent.m0 - (COHERENT_MIN_DB - LINE_MIN_DB))
        i, j = np.unravel_index(int(np.argmax(e)), e.shape)
        n, ex = int(i) + 1, float(e[i, j])
        other = float(e[i, 1 - j]) if e.shape[1] > 1 else ex
        ncomb = int(np.sum(prom[:, j] > 3.0))
        ev = Evidence(0.0, init={"order": n, "wheelset": 2 * int(j), "bogie": ctx.bogies[j]})
        ev.score = _sig((ex - 6.0) / 2.0) * _sig((4.5 - ncomb) / 1.0) * (0.35 + 0.65 * _sig((ex - other - 2.0) / 1.5))
        f = n * ctx.v / (2 * np.pi * ctx.r_wheel)
        (ev.for_ if ex > 6 else ev.against).append(
            f"line at wheel order {n} (f = N·v/(2πr) = {f:.1f} Hz at {ctx.v:.1f} m/s): {ex:+.1f} dB over {ctx.bogies[j]}")
        if e.shape[1] > 1:
            (ev.for_ if ex > other + 2 else ev.against).append(f"other bogie sees {other:+.1f} dB at that order "
                                                               "(a wheel defect is strongest over its own bogie)")
        if ncomb > 4:
            ev.against.append(f"{ncomb} wheel orders raised: a comb (impacts) rather than one polygon line")
        return ev

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        """Amplitude and phase from two unit polygons in quadrature on the coherent residual when it has a
        line at that order (``ctx.coherent``, :class:`fit.CoherentLines`: the measured line as it is,
        phase included); else the amplitude by a power fit of a unit polygon, on the wheel-order line table
        when the measured order spectrum has a line the model lacks (``ctx.lines.seen``,
        :class:`fit.LineObjective`: one line in one of the ~25 bands hardly moves the band distance), else
        on the band levels. (The shrink it is credited with is decided in :func:`diagnose.line_credit`.)"""
        unit = {self.key: {"wheelset": ev.init["wheelset"], "order": ev.init["order"], "amplitude_m": 1e-4}}
        co = ctx.coherent
        if co.seen and np.any(co.entries[ev.init["order"] - 1]):
            # the line is seen coherently: amplitude and phase from two unit runs in quadrature
            u0 = ctx.simulate({self.key: {**unit[self.key], "phase": 0.0}})
            u90 = ctx.simulate({self.key: {**unit[self.key], "phase": np.pi / 2}})
            scale, phase = co.fit_quadrature(ev.init["order"], u0, u90)
            params = dict(unit[self.key], amplitude_m=1e-4 * scale, phase=phase)
            sim = ctx.simulate({self.key: params})
            return FitResult(self.key, params, ctx.obj(sim), sim, 3)
        lo = ctx.lines
        if not lo.seen:
            return self._additive(ctx, unit, "amplitude_m", 1e-4)
        alpha = lo.fit_additive(ctx.simulate(unit))
        params = dict(unit[self.key], amplitude_m=1e-4 * float(np.sqrt(alpha)))
        if alpha <= 0:
            return FitResult(self.key, params, ctx.d0, ctx.base, 1)
        sim = ctx.simulate({self.key: params})
        return FitResult(self.key, params, ctx.obj(sim), sim, 2)


class WheelFlat(Candidate):
    key, title, kind = "wheel_flat", "wheel flat (impacts once per revolution)", "wheel-fixed"

    def evidence(self, ctx: Context) -> Evidence:
        om, ob = ctx.orders()
        # the comb is counted on the lines' prominence over their own neighbourhood (measured minus
        # simulated), not on the power excess: a simultaneous secondary-suspension or payload change
        # reshapes the 0.5-15 Hz transmission smoothly and would lift or bury the low orders' power
        # excess, but it scales a line and its background alike (signatures.wheel_order_prominence)
        # line width ±0.06 orders: the Hann main lobe (±2 bins of 1/48 order) of the order tracking's
        # 48-revolution segments; an impact train is exactly periodic in chainage, its lines that narrow
        e = wheel_order_prominence(om, ob, ctx.bogies, ctx.max_order, half_width=0.06)
        j = int(np.argmax(np.sum(np.maximum(e, 0), axis=0)))
        ncomb = int(np.sum(e[:, j] > 3.0))
        fs = ctx.meas.fs_hz
        sos = signal.butter(2, [15.0, min(100.0, 0.45 * fs)], "bandpass", fs=fs, output="sos")
        p = ctx.bogies[j]
        edge = int(fs)

        def kurt(a: np.ndarray) -> float:
            return float(stats.kurtosis(signal.sosfiltfilt(sos, a - a.mean())[edge:-edge]))

        km, ks = kurt(ctx.mf.acc[p][:, 2]), kurt(ctx.bf.acc[p][:, 2])
        ev = Evidence(0.0, init={"wheelset": 2 * j, "bogie": p})
        ev.score = _sig((ncomb - 3.5) / 1.0) * (0.6 + 0.4 * _sig((km - ks - 0.3) / 0.3))
        (ev.for_ if ncomb > 3 else ev.against).append(
            f"{ncomb} of {e.shape[0]} wheel orders stand out > 3 dB more than in the simulation over {p} (comb at v/(2πr) = {ctx.v / (2 * np.pi * ctx.r_wheel):.1f} Hz)")
        (ev.for_ if km > ks + 0.5 else ev.against).append(f"kurtosis 15-100 Hz at {p}: measured {km:.1f}, simulated {ks:.1f}")
        return ev

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        d_unit = 1e-3
        unit = {self.key: {"wheelset": ev.init["wheelset"], "depth_m": d_unit,
                           "length_m": float(np.sqrt(8 * ctx.r_wheel * d_unit))}}
        res = self._additive(ctx, unit, "depth_m", d_unit, power=3.0)  # impulse area ∝ d·l ∝ d^1.5
        res.params["length_m"] = float(np.sqrt(8 * ctx.r_wheel * res.params["depth_m"]))
        if res.params["depth_m"] != d_unit and res.distance_db < ctx.d0:
            res.sim = ctx.simulate({self.key: res.params})
            res.distance_db = ctx.obj(res.sim)
        return res


def bending_shift(ctx: Context) -> float:
    """log(measured / simulated frequency) of the first vertical bending peak at the centre: payload
    lowers it with the rigid modes (beam mass), secondary stiffness leaves it."""
    ref = "centre" if "centre" in ctx.body else ctx.body[0]

    def peak(psd: np.ndarray, lo: float, hi: float) -> float:
        return peak_in_band(ctx.f, 10 * np.log10(ndimage.uniform_filter1d(psd, 5) + 1e-30), lo, hi)[0]

    fb = peak(ctx.sp_b.psd[ref][:, 2], 6.0, 18.0)
    return float(np.log(peak(ctx.sp_m.psd[ref][:, 2], fb * 0.55, fb * 1.45) / fb))


class Suspension(Candidate):
    key, title, kind = "suspension", "secondary suspension stiffness or damping off", "vehicle-fixed"

    def evidence(self, ctx: Context) -> Evidence:
        rig = ctx.band_mean(0.6, 6.0, (1, 2), ctx.body)
        absdev = float(np.mean(np.abs(rig)))
        ref = "centre" if "centre" in ctx.body else ctx.body[0]
        fm, _ = peak_in_band(ctx.f, 10 * np.log10(ctx.sp_m.psd[ref][:, 2] + 1e-30), 0.6, 2.5)
        fs_, _ = peak_in_band(ctx.f, 10 * np.log10(ctx.sp_b.psd[ref][:, 2] + 1e-30), 0.6, 2.5)
        ev = Evidence(_sig((absdev - 1.5) / 0.8))
        (ev.for_ if absdev > 1.5 else ev.against).append(f"rigid-mode band 0.6-6 Hz differs by {absdev:.1f} dB (mean |dB|)")
        ev.for_.append(f"car-body bounce peak: measured {fm:.2f} Hz, simulated {fs_:.2f} Hz")
        bend = bending_shift(ctx)  # reported here; payload against suspension is decided after both are fitted
        ev.for_.append(f"first bending peak moved {100 * (np.exp(bend) - 1):+.0f} % (a stiffness change leaves it in "
                       "place; see the rigid-body family evidence)")
        return ev

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        sims: dict[tuple[float, float], Recording] = {}

        def d(k: float, c: float) -> float:
            sims[(k, c)] = ctx.simulate({self.key: {"k_scale": k, "c_scale": c}})
            return ctx.obj(sims[(k, c)])

        k, dk = search_log(lambda x: d(x, 1.0), 0.35, 3.0, 4)
        c, dc = search_log(lambda x: d(k, x), 0.35, 3.0, 4)
        if dc > dk:
            c = 1.0
        return FitResult(self.key, {"k_scale": k, "c_scale": c}, min(dk, dc), sims[(k, c)], len(sims))


class Payload(Candidate):
    key, title, kind = "payload", "payload (car-body mass) different", "vehicle-fixed"

    def evidence(self, ctx: Context) -> Evidence:
        rig = ctx.band_mean(0.6, 6.0, (1, 2), ctx.body)
        absdev = float(np.mean(np.abs(rig)))
        bend = bending_shift(ctx)
        ev = Evidence(_sig((absdev - 1.5) / 0.8))
        (ev.for_ if absdev > 1.5 else ev.against).append(f"rigid-mode band 0.6-6 Hz differs by {absdev:.1f} dB (mean |dB|)")
        ev.for_.append(f"first bending peak moved {100 * (np.exp(bend) - 1):+.0f} % (payload lowers it with the rigid "
                       "modes; decided against suspension after both are fitted)")
        return ev

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        return self._scalar(ctx, "mass_scale", 0.6, 2.2, maxiter=6)


class Conicity(Candidate):
    key, title, kind = "conicity", "lateral wheel-rail parameters off (equivalent conicity)", "track-fixed"

    def evidence(self, ctx: Context) -> Evidence:
        y = float(np.mean(np.abs(ctx.band_mean(0.5, 8.0, (1,), ctx.body))))
        z = float(np.mean(np.abs(ctx.band_mean(0.5, 8.0, (2,), ctx.body))))
        ref = "centre" if "centre" in ctx.body else ctx.body[0]
        fm, _ = peak_in_band(ctx.f, ctx.ratio[ref][:, 1], 0.5, 8.0)
        # the kinematic (Klingel) wavelength lambda_k = 2·pi·sqrt(r0·b/gamma) moved: the wheelsets' lateral
        # resonance over chainage sits at another wavelength, so the lateral ratio swings from a deficit at
        # the model's lambda_k to an excess at the true one (or the reverse) while the vertical, which does
        # not see the conicity, stays flat; a suspension or payload change swings both axes alike
        sw_y, f_hi_y, f_lo_y = self._swing(ctx, 1)
        sw_z, _, _ = self._swing(ctx, 2)
        ev = Evidence(max(_sig((y - z - 1.5) / 0.8), _sig((sw_y - sw_z - 6.0) / 1.5)))
        (ev.for_ if y > z + 1.5 else ev.against).append(f"lateral gap {y:.1f} dB against vertical {z:.1f} dB (0.5-8 Hz)")
        (ev.for_ if sw_y > sw_z + 6 else ev.against).append(
            f"lateral ratio swings {sw_y:.1f} dB (deficit at {f_lo_y:.2f} Hz = {ctx.v / f_lo_y:.1f} m, excess at {f_hi_y:.2f} Hz "
            f"= {ctx.v / f_hi_y:.1f} m), vertical {sw_z:.1f} dB: {'a kinematic wavelength moved' if sw_y > sw_z + 6 else 'not a lateral-only resonance shift'}")
        ev.for_.append(f"largest lateral excess at {fm:.2f} Hz = wavelength {ctx.v / fm:.1f} m")
        return ev

    @staticmethod
    def _swing(ctx: Context, axis: int) -> tuple[float, float, float]:
        """(max - min of the position-averaged, smoothed dB ratio over 0.5-8 Hz, f of the max, f of the min)."""
        sel = (ctx.f >= 0.5) & (ctx.f <= 8.0)
        if not np.any(sel):
            return 0.0, float("nan"), float("nan")
        r = ndimage.uniform_filter1d(np.mean([ctx.ratio[p][:, axis] for p in ctx.body], axis=0), 5)[sel]
        fs = ctx.f[sel]
        return float(np.max(r) - np.min(r)), float(fs[int(np.argmax(r))]), float(fs[int(np.argmin(r))])

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        return self._scalar(ctx, "scale", 0.25, 4.0)


class TrackStiffness(Candidate):
    key, title, kind = "track_stiffness", "track stiffness off (wheel-rail P2 resonance moved)", "vehicle-fixed"

    def evidence(self, ctx: Context) -> Evidence:
        top = min(100.0, 0.45 * ctx.meas.fs_hz)
        peaks = [peak_in_band(ctx.f, ndimage.uniform_filter1d(ctx.ratio[p][:, 2], 9), 12.0, top) for p in ctx.bogies]
        j = int(np.argmax([t[1] for t in peaks]))
        f_p, ex = peaks[j]
        lo = ctx.band_mean(0.5, 8.0, (2,), ctx.bogies)
        ev = Evidence(_sig((ex - 4.0) / 1.5) * _sig((3.0 - float(np.mean(np.abs(lo)))) / 1.0))
        (ev.for_ if ex > 4 else ev.against).append(
            f"broad vertical excess over the bogies {ex:+.1f} dB at {f_p:.1f} Hz (wheel-rail P2 region)")
        if len(peaks) > 1 and np.isfinite(f_p):
            # the track is under every wheelset: the other bogie must see the excess too (a wheel defect does not)
            sm = ndimage.uniform_filter1d(ctx.ratio[ctx.bogies[1 - j]][:, 2], 9)
            near = np.abs(ctx.f / f_p - 1) < 0.15
            other = float(np.max(sm[near])) if np.any(near) else 0.0
            both = _sig((other - 0.5 * ex) / 1.0)
            ev.score *= 0.3 + 0.7 * both
            (ev.for_ if both > 0.5 else ev.against).append(
                f"other bogie at that frequency {other:+.1f} dB ({'both bogies: track' if both > 0.5 else 'one bogie only: a wheel rather than the track'})")
        return ev

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        return self._scalar(ctx, "scale", 0.15, 6.0)


class SensorHighpass(Candidate):
    key, title, kind = "sensor_highpass", "sensor: piezo-electric high-pass (no DC)", "sensor"
    JOINT_GAIN = 0.1  # the joint fit with the long waves must leave 10 % of the gap less than the corner alone

    def evidence(self, ctx: Context) -> Evidence:
        mz_m = float(np.mean([np.mean(ctx.mf.acc[p][:, 2]) for p in ctx.positions]))
        mz_s = float(np.mean([np.mean(ctx.bf.acc[p][:, 2]) for p in ctx.positions]))
        low = ctx.band_mean(0.2, 0.8, (0, 1, 2))
        dc_lost = abs(mz_m) < 0.3 * G and abs(mz_s) > 0.7 * G
        ev = Evidence(0.0, init={"dc_lost": dc_lost})
        # the lost DC alone is decisive (nothing else removes gravity from z); the 0.2-0.8 Hz deficit may be
        # filled by what the model lacks as well (missing long waves: ``_fit_with_long_waves``)
        ev.score = (0.4 if dc_lost else 0.1) * _sig((-float(np.mean(low)) - 1.0) / 1.0) + (0.6 if dc_lost else 0.0)
        (ev.for_ if dc_lost else ev.against).append(f"mean vertical reading: measured {mz_m:.2f}, simulated {mz_s:.2f} m/s²")
        (ev.for_ if np.mean(low) < -1 else ev.against).append(f"0.2-0.8 Hz: {np.mean(low):+.1f} dB on all axes and positions")
        return ev

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        sims: dict[float, Recording] = {}

        def d(fc: float) -> float:
            sims[fc] = ctx.simulate({self.key: {"fc_hz": fc}})
            return ctx.obj(sims[fc])

        fc, dist = search_log(d, 0.05, 5.0, 8)
        fr = FitResult(self.key, {"fc_hz": fc}, dist, sims.get(fc) or ctx.simulate({self.key: {"fc_hz": fc}}), 0)
        if not ev.init.get("dc_lost"):
            return fr
        if ctx.backend.supports(LongWavelength.key) and LongWavelength.key not in ctx.base_edits:
            fr = self._fit_with_long_waves(ctx, ev, fr, sims)
        # the lost DC is the high-pass's own part of the gap (the band objective starts at 0.3 Hz): count how
        # much of it is explained, as the misalignment counts its gravity leak (0.9: the DC alone is one number)
        fr.reduction = float(max(fr.shrink(ctx.d0), DC_CREDIT * dc_explained(ctx, fr.sim, 2)))
        return fr

    def _fit_with_long_waves(self, ctx: Context, ev: Evidence, alone: FitResult,
                             sims: dict[float, Recording]) -> FitResult:
        """The corner fitted jointly with the level of the long waves (issue 7, session 13).

        A piezo high-pass removes the 0.2-2 Hz band that missing long waves (geometry filtered at 35 m)
        add: together they can leave that band where the model has it, so the corner fitted alone falls
        to the bottom of its range and neither effect shows. With the DC lost the high-pass is certain;
        the corner is then the one that fits best when the long-wave level is free (powers add:
        ``fit_additive`` on the high-passed unit run). The candidate keeps only the corner (the long
        waves are a candidate of their own, fitted given the high-pass in the conditional stage); its
        shrink is the joint one when the long waves are needed, i.e. when the joint fit leaves clearly
        less than the corner alone (``JOINT_GAIN``). ``sims``: the corner-alone runs already made, by corner."""
        unit = {LongWavelength.key: {"level": 1.0, "cutoff_m": 35.0}}
        fits: dict[float, tuple[float, float]] = {}

        def d(fc: float) -> float:
            hp = {self.key: {"fc_hz": fc}}
            p0 = ctx.obj.powers(sims.get(fc) or ctx.simulate(hp))
            p1 = np.maximum(ctx.obj.powers(ctx.simulate({**hp, **unit})) - p0, 0.0)
            fits[fc] = fit_additive(ctx.obj.pm, p0, p1)
            return fits[fc][1]

        fc, dist = search_log(d, 0.05, 5.0, 8)
        alpha = fits[fc][0] if fc in fits else 0.0
        if alpha <= 0 or dist > alone.distance_db - self.JOINT_GAIN * ctx.d0:
            return alone
        sim = sims.get(fc) or ctx.simulate({self.key: {"fc_hz": fc}})
        ev.for_.append(f"the DC is lost, so the high-pass is certain: fitted with the long-wave level free, the corner is "
                       f"{fc:.2f} Hz (alone {alone.params['fc_hz']:.2f} Hz) and the two together leave "
                       f"{dist:.2f} dB of {ctx.d0:.2f} dB (the corner alone {alone.distance_db:.2f} dB)")
        return FitResult(self.key, {"fc_hz": fc}, ctx.obj(sim), sim, 0,
                         reduction=(ctx.d0 - dist) / ctx.d0 if ctx.d0 > 0 else 0.0)


class SensorNoise(Candidate):
    key, title, kind = "sensor_noise", "sensor: noise floor", "sensor"

    def evidence(self, ctx: Context) -> Evidence:
        top = min(100.0, 0.45 * ctx.meas.fs_hz)
        # on the floor sensors: a bogie frame's own vibration in the top octave is far above a noise floor
        hi = np.array([ctx.band_mean(top * 0.5, top, (k,), ctx.body) for k in range(3)])  # (3, npos) dB
        sel = (ctx.f >= top * 0.5) & (ctx.f <= top)
        dens = np.array([[np.median(ctx.sp_m.psd[p][sel, k] - ctx.sp_b.psd[p][sel, k]) for p in ctx.body]
                         for k in range(3)])
        flat = float(np.std(10 * np.log10(np.maximum(dens, 1e-30)))) if np.all(dens > 0) else 30.0
        ev = Evidence(_sig((float(np.min(hi)) - 2.0) / 1.0) * _sig((3.0 - flat) / 1.0))
        (ev.for_ if np.min(hi) > 2 else ev.against).append(
            f"{top / 2:.0f}-{top:.0f} Hz: measured above simulated by {np.min(hi):+.1f} to {np.max(hi):+.1f} dB on every position and axis")
        (ev.for_ if flat < 3 else ev.against).append(
            f"the added power density is {'the same' if flat < 3 else 'not the same'} on every position and axis "
            f"(spread {flat:.1f} dB): {'white sensor noise' if flat < 3 else 'not one noise floor'}")
        return ev

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        bw = ctx.obj.hi - ctx.obj.lo
        p1 = np.broadcast_to((bw * 1e-6)[None, :, None], ctx.p0.shape)  # density 1e-3 (m/s²)/√Hz
        alpha, _ = fit_additive(ctx.obj.pm, ctx.p0, p1)
        dens = 1e-3 * np.sqrt(alpha)
        if alpha <= 0:
            return FitResult(self.key, {"density_mps2_rthz": 0.0}, ctx.d0, ctx.base)
        sim = ctx.simulate({self.key: {"density_mps2_rthz": dens}})
        return FitResult(self.key, {"density_mps2_rthz": dens}, ctx.obj(sim), sim, 0)


class SensorMisalignment(Candidate):
    key, title, kind = "sensor_misalignment", "sensor: mounting misalignment (gravity leaks into y)", "sensor"

    def evidence(self, ctx: Context) -> Evidence:
        my = np.array([np.mean(ctx.mf.acc[p][:, 1]) - np.mean(ctx.bf.acc[p][:, 1]) for p in ctx.positions])
        delta = float(np.arcsin(np.clip(np.mean(my) / G, -1, 1)))
        coh = []
        for p in ctx.positions:
            _, cm = signal.coherence(ctx.mf.acc[p][:, 1], ctx.mf.acc[p][:, 2], ctx.meas.fs_hz, nperseg=1024)
            _, cs = signal.coherence(ctx.bf.acc[p][:, 1], ctx.bf.acc[p][:, 2], ctx.meas.fs_hz, nperseg=1024)
            coh.append(float(np.mean(cm) - np.mean(cs)))
        ev = Evidence(_sig((abs(np.degrees(delta)) - 0.7) / 0.3) * 0.7 + 0.3 * _sig((float(np.mean(coh)) - 0.05) / 0.03),
                      init={"roll_rad": delta})
        (ev.for_ if abs(np.degrees(delta)) > 0.7 else ev.against).append(
            f"mean lateral reading differs by {np.mean(my):+.3f} m/s² = gravity leak of {np.degrees(delta):+.2f}° roll")
        (ev.for_ if np.mean(coh) > 0.05 else ev.against).append(f"y-z coherence raised by {np.mean(coh):+.2f}")
        return ev

    def fit(self, ctx: Context, ev: Evidence) -> FitResult:
        d0 = ev.init["roll_rad"]
        if abs(np.degrees(d0)) < 0.5:
            return self._fit_spectral(ctx)
        sim = ctx.simulate({self.key: {"roll_rad": d0}})  # the DC of y gives the angle directly
        best = FitResult(self.key, {"roll_rad": d0}, ctx.obj(sim), sim)
        if abs(np.degrees(d0)) > 0.5:  # the gravity leak is the DC of y: count how much of it is explained
            best.reduction = float(max(best.shrink(ctx.d0), DC_CREDIT * dc_explained(ctx, best.sim, 1)))
        return best


    def _fit_spectral(self, ctx: Context) -> FitResult:
        """No DC to read the angle from (e.g. behind a piezo high-pass): the roll leaks sin(roll)·a_z into y,
        so fit |roll| in 0.3-10 degrees on the band levels, both signs (the y-z cross term has the sign)."""
        sims: dict[float, Recording] = {}

        def d(a: float) -> float:
            sims[a] = ctx.simulate({self.key: {"roll_rad": a}})
            return ctx.obj(sims[a])

        best: FitResult | None = None
        for sign in (1.0, -1.0):

            def dd(u: float, sg: float = sign) -> float:
                return d(sg * float(np.radians(u)))

            x, dist = search_log(dd, 0.3, 10.0, 5)
            roll = sign * float(np.radians(x))
            if best is None or dist < best.distance_db:
                best = FitResult(self.key, {"roll_rad": roll}, dist, sims.get(roll) or ctx.simulate({self.key: {"roll_rad": roll}}))
        assert best is not None
        best.n_sims = len(sims)
        return best


LIBRARY: tuple[Candidate, ...] = (LongWavelength(), FlexibleModes(), WheelPolygon(), WheelFlat(), Suspension(),
                                  Payload(), Conicity(), SensorHighpass(), SensorNoise(), SensorMisalignment(),
                                  TrackStiffness())
KEYS = tuple(c.key for c in LIBRARY)
BY_KEY = {c.key: c for c in LIBRARY}
