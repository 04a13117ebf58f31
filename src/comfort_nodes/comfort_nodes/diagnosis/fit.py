"""Fitting helpers: the spectral objective, additive (power) fits, bounded 1-D searches, and the
sensor transformations applied to simulated IMU signals.

Objective: RMS over one-third-octave bands (0.3 Hz to min(100 Hz, 0.45·fs)), positions and the y, z
axes of the band-level difference in dB between measured and simulated. Levels in dB make a band's
weight independent of its power, so a gap at 40 Hz counts as much as one at 1 Hz.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import optimize, signal

from .localise import Spectra, band_powers, spectra, third_octave_bands
from .recording import Recording, bogie_positions
from .signatures import (
    LineSpectrum,
    OrderSpectrum,
    coherent_line_fit,
    coherent_line_powers,
    line_spectrum,
    order_lines,
    order_spectrum,
    wheel_order_prominence,
    wheel_orders,
)

G = 9.80665


class Objective:
    """Band-level distance of a simulated run against the measured one on a sample mask."""

    def __init__(self, meas: Recording, mask: np.ndarray, f_lo: float = 0.3, f_hi: float = 100.0,
                 axes: tuple[int, ...] = (1, 2)) -> None:
        self.mask = mask
        self.axes = list(axes)
        self.meas = meas.select(mask)
        fc, self.lo, self.hi = third_octave_bands(f_lo, min(f_hi, 0.45 * meas.fs_hz))
        self.fc = fc
        self.sp_meas = spectra(self.meas)
        self.pm = self._stack(band_powers(self.sp_meas, self.lo, self.hi))
        self.positions = list(self.sp_meas.psd)

    def _stack(self, bp: dict[str, np.ndarray]) -> np.ndarray:
        return np.stack([bp[p][:, self.axes] for p in bp])  # (npos, nb, nax)

    def powers(self, sim: Recording) -> np.ndarray:
        return self._stack(band_powers(spectra(sim.select(self.mask)), self.lo, self.hi))

    def distance_from_powers(self, ps: np.ndarray) -> float:
        return float(np.sqrt(np.mean((10 * np.log10(self.pm / np.maximum(ps, 1e-30))) ** 2)))

    def __call__(self, sim: Recording) -> float:
        return self.distance_from_powers(self.powers(sim))

    def sim_spectra(self, sim: Recording) -> Spectra:
        return spectra(sim.select(self.mask))


def max_wheel_order(fs_hz: float, speed_mps: float, wheel_radius_m: float) -> int:
    """Highest wheel order whose line falls in the analysed bands: up to the upper edge of the 100 Hz
    one-third-octave band (112 Hz, the fit objective's top band) or 0.45·fs (f = N·v/(2·pi·r), seed 004
    eq. 3.16-3.17)."""
    f_top = min(100.0 * 2 ** (1 / 6), 0.45 * fs_hz)
    return int(min(20, f_top * 2 * np.pi * wheel_radius_m / max(speed_mps, 0.1)))


LINE_MIN_DB = 6.0  # a measured line must stand out 6 dB more than in the model (the polygon signature's threshold)
LINE_HALF_WIDTH = 0.06  # orders: the Hann main lobe (±2 bins of 1/48 order) of the 48-revolution order segments


class LineObjective:
    """Wheel-order line distance of a simulated run against the measured one on a sample mask (issue 7,
    session 8): what a wheel-fixed source is seen by. A polygon of order N is one line at
    f = N·v/(2·pi·r) (seed 004 eq. 3.16-3.17), in one of the ~25 one-third-octave bands of
    :class:`Objective`, so the band distance hardly moves when it is added; a flat is a comb of lines.

    Table m[N-1, j] = prominence (dB) of integer order N over its own ±1-order neighbourhood in the
    measured order spectrum minus the same in the simulated one (:func:`signatures.wheel_order_prominence`,
    line ±LINE_HALF_WIDTH orders), orders 1..max_order, every position, vertical axis; a rescaling of the
    transmission (suspension, payload, track, sensor floor) moves a line and its background alike and
    leaves m at ~0. Distance = RMS over the *whole* table (as the band distance is over all bands), so an
    effect is credited with the share of the line mismatch it removes, and a chance bin a few dB high
    among the 40-100 entries is a small share of it; of the mismatch: m where the measured line stands
    out more than the model's (m0 > 0 at the baseline), and where it does not (m0 <= 0) only a further
    deficit, min(m - m0, 0): a line the model has and the measurement lacks (its own resonance placed on
    a wheel order, seed 7 case 21, dev: bending mode at order 1, m0 -5 to -14 dB) is no line an added
    source could explain, while a source putting a line where the measurement has none is penalised.

    ``seen``: some order and position whose line both stands out of its neighbourhood (m) and carries
    more power than the model's (:func:`signatures.wheel_orders`, ±0.12 orders) by more than LINE_MIN_DB;
    when none does, there is no line to explain and the objective does not count. Both, because a
    wheel-fixed source *adds* power at its line (uncorrelated powers add) and its neighbourhood stays,
    whereas a broadband transmission change raises every order's power alike (no prominence) and a
    resonance of the vehicle that the model places a little off a wheel order moves power onto the line
    rather than adding it (seed 5 case 28, dev: the truth's bending mode at 9.6 Hz = order 1.00 at
    27.7 m/s, the model's at 10.5 Hz: prominence +9 to +11 dB, power excess +4 to +5 dB)."""

    def __init__(self, om: OrderSpectrum, ob: OrderSpectrum, mask: np.ndarray, positions: list[str],
                 max_order: int, wheel_radius_m: float) -> None:
        self.om, self.ob, self.mask = om, ob, mask
        self.positions, self.max_order, self.r = list(positions), int(max_order), float(wheel_radius_m)
        self.m0 = self.mismatch(ob) if self.max_order >= 1 else np.zeros((0, len(self.positions)))
        self.d0 = self.distance(self.m0)
        excess = wheel_orders(om, ob, self.positions, self.max_order) if self.m0.size else self.m0
        self.seen = bool(self.m0.size) and float(np.max(np.minimum(self.m0, excess))) > LINE_MIN_DB

    def mismatch(self, os_: OrderSpectrum) -> np.ndarray:
        return wheel_order_prominence(self.om, os_, self.positions, self.max_order, LINE_HALF_WIDTH)

    def orders(self, sim: Recording) -> OrderSpectrum:
        return order_spectrum(sim.select(self.mask), self.r)

    def distance(self, m: np.ndarray) -> float:
        """RMS (dB) of the mismatch table ``m`` as counted against the baseline's m0 (see the class)."""
        if not m.size:
            return 0.0
        r = np.where(self.m0 > 0, m, np.minimum(m - self.m0, 0.0))
        return float(np.sqrt(np.mean(r**2)))

    def __call__(self, sim: Recording) -> float:
        return self.distance(self.mismatch(self.orders(sim)))

    def reduction(self, sim: Recording) -> float:
        """1 - distance(sim) / distance(baseline)."""
        return float(1 - self(sim) / self.d0) if self.d0 > 0 else 0.0

    @classmethod
    def on(cls, meas: Recording, base: Recording, mask: np.ndarray, wheel_radius_m: float) -> LineObjective:
        """The objective of ``base`` against ``meas`` on the samples of ``mask``, every position, orders up to
        :func:`max_wheel_order` at the part's mean speed."""
        mp, bp = meas.select(mask), base.select(mask)
        return cls(order_spectrum(mp, wheel_radius_m), order_spectrum(bp, wheel_radius_m), mask,
                   [p for p in mp.acc if p in bp.acc], max_wheel_order(meas.fs_hz, mp.mean_speed_mps, wheel_radius_m),
                   wheel_radius_m)

    def fit_additive(self, unit: Recording) -> float:
        """alpha >= 0 of an effect whose line power adds as alpha·(unit - baseline) (uncorrelated powers add),
        minimising the RMS of the (signed) mismatch left over the table, the neighbourhoods taken as the
        baseline's (the effect adds lines, not the floor between them): the target line power is the
        baseline's raised by m0, so that 10·log10(target / (line_b + alpha·Δ)) is the mismatch left
        (:func:`fit_additive`; entries the effect does not touch are constants)."""
        lb = order_lines(self.ob, self.positions, self.max_order, LINE_HALF_WIDTH)
        lu = order_lines(self.orders(unit), self.positions, self.max_order, LINE_HALF_WIDTH)
        alpha, _ = fit_additive(lb * 10 ** (self.m0 / 10), lb, np.maximum(lu - lb, 0.0))
        return alpha


COHERENT_MIN_DB = 15.0  # a line of the coherent residual (signatures.coherent_line_powers) the model lacks
COHERENT_MAX_ORDERS = 4  # lines at more wheel orders than this are a comb (the polygon's signature: ncomb < 4.5)


class CoherentLines:
    """Wheel-order lines of the measured run that the model lacks, read on the residual measured - H·simulated
    of one-window complex order spectra (:func:`signatures.coherent_line_powers`), fitting part, vertical
    axis, over the bogies (:func:`recording.bogie_positions`): what an order-1 polygon is seen by (its line
    at 2·pi·r is buried in the track's own content in power spectra, which the residual cancels).

    ``seen``: entries above COHERENT_MIN_DB (noise entries of the one-window residual reach +7.5 dB; a
    0.06 mm order-1 polygon over its own bogie +24 dB) at one to COHERENT_MAX_ORDERS wheel orders. More is a
    comb: impacts (a flat), or a flat fitted at another wheel angle than the measured one (its lines then
    stay in the residual at every order although their power is right); the power table
    (:class:`LineObjective`) reads those, and a polygon's one line taken out of such a comb would be
    credited with a flat's share. Over the bogies only: the car body carries a wheel's line through the
    secondary suspension and its bending mode, whose model-form error turns the line's phase (fresh 78787/19:
    an order-1 line at 10.6 Hz, the model's bending at 10.5 Hz ±15 %; fitted on the frame, the polygon
    raised the floor's residual lines by 6-9 dB). ``reduction(sim)``: the share of those entries' dB
    (above 0) that a simulation removes; a source explains them only when it is added with the measured
    line's amplitude *and* phase (:func:`signatures.coherent_line_fit`), a rescaling of the transmission not
    at all (H absorbs it). The neighbourhoods stay the baseline's: a simulation that cancels the track's
    content less well raises the residual's floor, which is no explanation of the line."""

    def __init__(self, meas_part: Recording, base_part: Recording, mask: np.ndarray, positions: list[str],
                 max_order: int, wheel_radius_m: float) -> None:
        self.x, self.mask, self.r = meas_part.chainage_m, mask, float(wheel_radius_m)
        self.positions, self.max_order = list(positions), int(max_order)
        self.zm = line_spectrum(meas_part, self.x, self.r)
        self.zb = line_spectrum(base_part, self.x, self.r)
        line, self.bg0 = coherent_line_powers(self.zm, self.zb, self.positions, self.max_order)
        self.m0 = 10 * np.log10(line / self.bg0)
        self.entries = self.m0 > COHERENT_MIN_DB
        self.seen = 1 <= int(np.sum(np.any(self.entries, axis=1))) <= COHERENT_MAX_ORDERS

    def spectrum(self, sim: Recording) -> LineSpectrum:
        return line_spectrum(sim.select(self.mask), self.x, self.r)

    def reduction(self, sim: Recording) -> float:
        if not self.seen:
            return 0.0
        line, _ = coherent_line_powers(self.zm, self.spectrum(sim), self.positions, self.max_order)
        m = 10 * np.log10(line / self.bg0)
        return float(1 - np.sum(np.maximum(m[self.entries], 0.0)) / np.sum(self.m0[self.entries]))

    def fit_quadrature(self, order: int, unit0: Recording, unit90: Recording) -> tuple[float, float]:
        """(scale, phase_rad) of a line source of ``order`` whose unit runs at phases 0 and pi/2 are given:
        the source added with amplitude scale x the unit's and that phase explains the measured line."""
        c = coherent_line_fit(self.zm, self.zb, [self.spectrum(unit0), self.spectrum(unit90)], order,
                              self.positions)
        return float(np.hypot(c[0], c[1])), float(np.arctan2(c[1], c[0]) % (2 * np.pi))

    @classmethod
    def on(cls, meas: Recording, base: Recording, mask: np.ndarray, wheel_radius_m: float) -> CoherentLines:
        """The coherent lines of ``base`` against ``meas`` on the samples of ``mask`` (as :meth:`LineObjective.on`)."""
        mp, bp = meas.select(mask), base.select(mask)
        return cls(mp, bp, mask, bogie_positions(p for p in mp.acc if p in bp.acc),
                   max_wheel_order(meas.fs_hz, mp.mean_speed_mps, wheel_radius_m), wheel_radius_m)


def fit_additive(pm: np.ndarray, p0: np.ndarray, p1: np.ndarray, alpha_max: float = 1e6) -> tuple[float, float]:
    """alpha >= 0 minimising the dB distance between pm and p0 + alpha·p1 (powers add for
    uncorrelated contributions). Returns (alpha, distance)."""
    lpm = 10 * np.log10(pm)

    def d(la: float) -> float:
        return float(np.sqrt(np.mean((lpm - 10 * np.log10(np.maximum(p0 + np.exp(la) * p1, 1e-30))) ** 2)))

    grid = np.linspace(-12, np.log(alpha_max), 41)
    vals = [d(g) for g in grid]
    g0 = grid[int(np.argmin(vals))]
    res = optimize.minimize_scalar(d, bounds=(g0 - 0.6, g0 + 0.6), method="bounded", options={"xatol": 1e-3})
    alpha = float(np.exp(res.x))
    d0 = float(np.sqrt(np.mean((lpm - 10 * np.log10(p0)) ** 2)))
    if d0 <= res.fun:
        return 0.0, d0
    return alpha, float(res.fun)


def search_log(fun: Callable[[float], float], lo: float, hi: float, maxiter: int = 8) -> tuple[float, float]:
    """Bounded scalar minimisation over log(x) in [lo, hi] after a 5-point grid; returns (x, f)."""
    grid = np.exp(np.linspace(np.log(lo), np.log(hi), 5))
    grid = np.sort(np.append(grid, 1.0)) if lo < 1.0 < hi else grid
    vals = [fun(float(g)) for g in grid]
    i = int(np.argmin(vals))
    a = np.log(grid[max(i - 1, 0)])
    b = np.log(grid[min(i + 1, len(grid) - 1)])
    res = optimize.minimize_scalar(lambda u: fun(float(np.exp(u))), bounds=(a, b), method="bounded",
                                   options={"maxiter": maxiter, "xatol": 0.02})
    if res.fun < vals[i]:
        return float(np.exp(res.x)), float(res.fun)
    return float(grid[i]), float(vals[i])


# ------------------------------------------------------------------ sensor effects on simulated IMU data
def apply_highpass(rec: Recording, fc_hz: float, order: int = 2) -> Recording:
    """Piezo-electric accelerometer: no DC, Butterworth high-pass at fc (seed 000 section 2.1), running
    before the recording starts: its state is the steady state of each channel's mean (gravity), as a sensor
    that has been powered for a while is; started from rest, the 9.8 m/s² step on z would ring for
    ~1/(2·pi·fc) s at the start of the run, which no recording of a running sensor has."""
    sos = signal.butter(order, fc_hz, "highpass", fs=rec.fs_hz, output="sos")
    zi = signal.sosfilt_zi(sos)[:, :, None]
    return rec.with_acc({p: signal.sosfilt(sos, a, axis=0, zi=zi * a.mean(axis=0)[None, None, :])[0]
                         for p, a in rec.acc.items()}, rec.name + "+highpass")


def apply_noise(rec: Recording, density_mps2_rthz: float, seed: int = 777) -> Recording:
    """White noise of the given density ((m/s²)/√Hz) on every axis."""
    rng = np.random.default_rng(seed)
    s = density_mps2_rthz * np.sqrt(rec.fs_hz / 2)
    return rec.with_acc({p: a + rng.normal(0, s, a.shape) for p, a in rec.acc.items()}, rec.name + "+noise")


def apply_misalignment(rec: Recording, roll_rad: float) -> Recording:
    """Sensor rolled about x by ``roll_rad``: y reads cos·a_y + sin·a_z (gravity leaks into y)."""
    c, s = np.cos(roll_rad), np.sin(roll_rad)
    out = {}
    for p, a in rec.acc.items():
        b = a.copy()
        b[:, 1] = c * a[:, 1] + s * a[:, 2]
        b[:, 2] = -s * a[:, 1] + c * a[:, 2]
        out[p] = b
    return rec.with_acc(out, rec.name + "+misalignment")


def apply_sensor_edits(rec: Recording, edits: dict) -> Recording:
    if "sensor_misalignment" in edits:
        rec = apply_misalignment(rec, float(edits["sensor_misalignment"]["roll_rad"]))
    if "sensor_highpass" in edits:
        hp = edits["sensor_highpass"]
        rec = apply_highpass(rec, float(hp["fc_hz"]), int(hp.get("order", 2)))
    if "sensor_noise" in edits:
        rec = apply_noise(rec, float(edits["sensor_noise"]["density_mps2_rthz"]))
    return rec
