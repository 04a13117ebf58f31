"""Signature features of the gap: what kind of source a difference comes from.

- track-fixed: constant wavelength across speeds (f ∝ v), appears in the chainage-domain spectrum;
- vehicle-fixed: constant frequency across speeds (modes);
- wheel-fixed: lines at N·v/(2·pi·r) (seed 004: polygon of order N, wavelength 2·pi·r/N), i.e. at integer
  orders of the wheel-revolution (order) spectrum, strongest over that wheel's bogie; a flat gives a
  comb of many orders and impulsive peaks once per revolution;
- sensor: the same on every position and axis (DC loss of a piezo high-pass, white floor, gravity leak).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage, signal

from .localise import Spectra, spectra
from .recording import Recording


def smoothed_ratio_db(meas: Spectra, sim: Spectra, bins: int = 3) -> dict[str, np.ndarray]:
    """10·log10(P_meas / P_sim) per frequency bin, both PSDs smoothed over ``bins`` bins."""
    out = {}
    for p in meas.psd:
        if p in sim.psd:
            pm = ndimage.uniform_filter1d(meas.psd[p], bins, axis=0)
            ps = ndimage.uniform_filter1d(sim.psd[p], bins, axis=0)
            out[p] = 10 * np.log10(np.maximum(pm, 1e-30) / np.maximum(ps, 1e-30))
    return out


@dataclass
class OrderSpectrum:
    order: np.ndarray  # cycles per wheel revolution
    psd: dict[str, np.ndarray]  # position -> (no, 3)


ORDER_UPSAMPLE = 8  # band-limited upsampling before the linear interpolation onto the chainage grid


def order_spectrum(rec: Recording, wheel_radius_m: float, rev_per_seg: int = 48) -> OrderSpectrum:
    """Spectrum over wheel revolutions: signals resampled to uniform chainage (order tracking), so a
    wheel-fixed line stays at its integer order whatever the speed variation.

    The resampling is linear interpolation of the signal upsampled ORDER_UPSAMPLE times by a polyphase
    FIR (``scipy.signal.resample_poly``). Linear interpolation at the recorded rate alone is a filter
    whose gain depends on where a grid point falls between two samples (1 on a sample, cos(pi·f/fs) half
    way); as the speed varies that position sweeps, so a line near fs/3 (a polygon's 94 Hz at 256 Hz) was
    amplitude-modulated into a plateau +-0.7 orders wide only 24 dB under it: a strong line's prominence
    over its neighbourhood saturated there (a polygon on a bogie frame fitted at 1/50 of its amplitude).
    Upsampled 8 x the gain varies by < 0.3 % up to 0.45·fs."""
    circ = 2 * np.pi * wheel_radius_m
    grid, ds = chainage_grid(rec, rec.chainage_m)
    per_rev = circ / ds
    nper = int(min(rev_per_seg * per_rev, len(grid) // 2))
    out = {}
    o = np.zeros(0)
    for p in rec.positions:
        a = on_chainage(rec, p, rec.chainage_m, grid)
        o, pp = signal.welch(a, per_rev, nperseg=nper, axis=0, detrend="constant")
        out[p] = pp
    return OrderSpectrum(o, out)


def chainage_grid(rec: Recording, chainage_m: np.ndarray) -> tuple[np.ndarray, float]:
    """Uniform grid (m) over ``chainage_m`` at ``rec``'s mean distance per sample, and its step (m)."""
    ds = rec.mean_speed_mps / rec.fs_hz
    return np.arange(chainage_m[0], chainage_m[-1], ds), ds


def on_chainage(rec: Recording, pos: str, chainage_m: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Acceleration (n_grid, 3) at ``pos`` resampled onto ``grid``, sample k of ``rec`` standing at
    ``chainage_m[k]``: upsampled ORDER_UPSAMPLE x (see :func:`order_spectrum`), then linear interpolation."""
    x = chainage_m
    x_up = np.interp(np.arange(len(x) * ORDER_UPSAMPLE) / ORDER_UPSAMPLE, np.arange(len(x)), x)
    up = signal.resample_poly(rec.acc[pos] - rec.acc[pos].mean(axis=0), ORDER_UPSAMPLE, 1, axis=0)
    return np.column_stack([np.interp(grid, x_up, up[:, k]) for k in range(3)])


@dataclass
class LineSpectrum:
    """Complex vertical spectrum over wheel revolutions, one Hann window over the whole part."""
    order: np.ndarray  # cycles per wheel revolution
    z: dict[str, np.ndarray]  # position -> complex spectrum (n_order,)


def line_spectrum(rec: Recording, chainage_m: np.ndarray, wheel_radius_m: float) -> LineSpectrum:
    """Order-tracked complex spectrum of the vertical axis, sample k of ``rec`` read at ``chainage_m[k]``
    (the measured run's chainage for a simulation of it too: the same grid, so the two spectra are
    comparable bin by bin, phase included)."""
    grid, ds = chainage_grid(rec, chainage_m)
    w = signal.windows.hann(len(grid))
    order = np.fft.rfftfreq(len(grid), ds) * 2 * np.pi * wheel_radius_m
    return LineSpectrum(order, {p: np.fft.rfft(on_chainage(rec, p, chainage_m, grid)[:, 2] * w)
                                for p in rec.positions})


COHERENT_RING = 0.15  # orders either side of a line on which the complex transfer measured/simulated is read
COHERENT_DEPTH = 1e-6  # deepest cancellation of the measured content counted (60 dB)
COHERENT_LINE_BINS = 2.5  # a line's half-width in bins of the one-window spectrum (the Hann main lobe: 2)


def _coherent_parts(zm: LineSpectrum, zs: LineSpectrum, order: int, pos: str
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, complex]:
    """(line bins, neighbourhood bins, residual M - H·S, H) at integer ``order`` and ``pos``."""
    do = zm.order[1]
    d = np.abs(zm.order - order)
    line = d <= COHERENT_LINE_BINS * do
    ring = (d > (COHERENT_LINE_BINS + 1) * do) & (d <= COHERENT_RING)
    bg = (d > (COHERENT_LINE_BINS + 1) * do) & (d <= 1.0)
    m, s = zm.z[pos], zs.z[pos]
    sxy = complex(np.sum(m[ring] * np.conj(s[ring])))
    sxx, syy = max(float(np.sum(np.abs(s[ring]) ** 2)), 1e-300), max(float(np.sum(np.abs(m[ring]) ** 2)), 1e-300)
    gamma0 = 1.0 / np.sqrt(max(int(np.sum(ring)) / 2, 1))  # |coherence| of unrelated runs over ~n/2 independent bins
    g = float(np.clip((abs(sxy) / np.sqrt(sxx * syy) - gamma0) / (1.0 - gamma0), 0.0, 1.0))
    h = g * sxy / max(abs(sxy), 1e-300) * np.sqrt(syy / sxx) + (1.0 - g)
    return line, bg, m - h * s, h


def coherent_line_powers(zm: LineSpectrum, zs: LineSpectrum, positions: list[str], max_order: int
                         ) -> tuple[np.ndarray, np.ndarray]:
    """(line, neighbourhood) powers [N-1, j]: mean power of the measured-minus-simulated residual M - H·S
    in the line bins of integer order N at positions[j], and its median in the surrounding ±1 order (the
    latter at least COHERENT_DEPTH x the measured one's: a cancellation deeper than 60 dB is arithmetic, not
    physics); 10·log10(line / neighbourhood) is the table of lines the model lacks. In the residual, H is
    the complex transfer measured / simulated read on the ±COHERENT_RING orders around the line (the model-form error of the vehicle: a
    smooth gain and phase): H = g·Hv + (1 - g), Hv = (S_ms/|S_ms|)·sqrt(S_mm/S_ss) (the Hv estimator,
    unbiased when both runs carry alike sensor noise) and g the coherence magnitude |S_ms|/sqrt(S_mm·S_ss)
    on the ring above its floor for unrelated runs (1/sqrt(n/2) for n ring bins, Hann-correlated in pairs),
    rescaled to 0..1. Where the two runs share their content (g -> 1) that is Hv; where sensor noise
    dominates the ring (g -> 0) the model's transmission is taken as it is (H -> 1): the H1 estimator
    S_ms/S_ss alone is biased towards 0 there by the noise in S (a 0.2 mm order-4 polygon at 39 Hz on a
    bogie frame was fitted 3.3 x too large), and Hv's phase is random.

    The model runs on the user's geometry, so the track's content at a wheel order is the same realisation
    in both runs and cancels in the residual, while a wheel-fixed line the model lacks (coherent over the
    whole part) stays: an order-1 polygon (a line at 2·pi·r, where the track's own content on a bogie frame
    is as strong as a 0.2 mm polygon's) stands +24 to +46 dB out of its residual neighbourhood for 0.06-0.22
    mm (blind cases of session 14), where the power spectra of 48-revolution segments show +2 to +8 dB.
    One window and no averaging: noise entries reach +7.5 dB (:data:`fit.COHERENT_MIN_DB`)."""
    line_p, bg_p = np.full((max_order, len(positions)), 1e-300), np.full((max_order, len(positions)), 1e-300)
    for i in range(max_order):
        for j, p in enumerate(positions):
            line, bg, r, _ = _coherent_parts(zm, zs, i + 1, p)
            if np.any(line) and np.any(bg):
                line_p[i, j] = max(float(np.mean(np.abs(r[line]) ** 2)), 1e-300)
                bg_p[i, j] = max(float(np.median(np.abs(r[bg]) ** 2)),
                                 COHERENT_DEPTH * float(np.median(np.abs(zm.z[p][bg]) ** 2)), 1e-300)
    return line_p, bg_p


def coherent_line_fit(zm: LineSpectrum, zs: LineSpectrum, units: list[LineSpectrum], order: int,
                      positions: list[str]) -> np.ndarray:
    """Real coefficients c of the line sources ``units`` (each simulated alone, added to the model of ``zs``)
    that best explain the residual M - H·S in the line bins of ``order`` over ``positions``: least squares of
    Σ_k c_k·H·(U_k - S) against it (the line through the same transmission error as the content around it).
    With two units of a line source in quadrature (phases 0 and pi/2) the source's amplitude is |c| and its
    phase atan2(c_1, c_0) (cos(x + phi) = cos phi·cos x + sin phi·cos(x + pi/2))."""
    rows, rhs = [], []
    for p in positions:
        line, _, r, h = _coherent_parts(zm, zs, order, p)
        rows.append(np.column_stack([h * (u.z[p][line] - zs.z[p][line]) for u in units]))
        rhs.append(r[line])
    a, b = np.vstack(rows), np.concatenate(rhs)
    c, *_ = np.linalg.lstsq(np.vstack([a.real, a.imag]), np.concatenate([b.real, b.imag]), rcond=None)
    return c


def line_excess_db(om: OrderSpectrum, os_: OrderSpectrum, order: float, pos: str, axis: int = 2,
                   half_width: float = 0.12) -> float:
    """Excess (dB) of measured over simulated power within ±half_width orders of ``order``."""
    sel = np.abs(om.order - order) <= half_width
    if not np.any(sel):
        return 0.0
    pm = float(np.sum(om.psd[pos][sel, axis]))
    ps = float(np.sum(os_.psd[pos][sel, axis]))
    return 10 * np.log10(max(pm, 1e-30) / max(ps, 1e-30))


def line_prominence_db(om: OrderSpectrum, order: float, pos: str, axis: int = 2, half_width: float = 0.12) -> float:
    """Power in ±half_width orders against the median density of the surrounding ±1 order."""
    d = np.abs(om.order - order)
    line, bg = d <= half_width, (d > 2 * half_width) & (d <= 1.0)
    if not np.any(line) or not np.any(bg):
        return 0.0
    return 10 * np.log10(max(float(np.mean(om.psd[pos][line, axis])), 1e-30)
                         / max(float(np.median(om.psd[pos][bg, axis])), 1e-30))


def order_lines(os_: OrderSpectrum, positions: list[str], max_order: int, half_width: float = 0.06,
                axis: int = 2) -> np.ndarray:
    """line[N-1, j] = mean order-PSD within ±half_width orders of integer order N = 1..max_order at
    positions[j] (the numerator of :func:`line_prominence_db`)."""
    line = np.zeros((max_order, len(positions)))
    for i in range(max_order):
        sel = np.abs(os_.order - (i + 1)) <= half_width
        for j, p in enumerate(positions):
            line[i, j] = float(np.mean(os_.psd[p][sel, axis])) if np.any(sel) else 0.0
    return np.maximum(line, 1e-30)


def wheel_orders(om: OrderSpectrum, os_: OrderSpectrum, positions: list[str], max_order: int) -> np.ndarray:
    """excess[N-1, j] = line excess (dB) of order N at positions[j], vertical axis."""
    return np.array([[line_excess_db(om, os_, n, p) for p in positions] for n in range(1, max_order + 1)])


def wheel_order_prominence(om: OrderSpectrum, os_: OrderSpectrum, positions: list[str], max_order: int,
                           half_width: float = 0.12) -> np.ndarray:
    """prom[N-1, j] = prominence (dB) of integer order N over its surrounding ±1 order in the measured
    order spectrum minus the same in the simulated one, at positions[j], vertical axis.

    A line against its own neighbourhood: a broadband change of the transmission (a secondary suspension
    or payload change reshapes 0.5-15 Hz smoothly) scales the line and its background alike and leaves
    this at ~0 dB, whereas a wheel-fixed source (impacts once per revolution: a comb at every order; a
    polygon: one order) raises it."""
    return np.array([[line_prominence_db(om, n, p, half_width=half_width) - line_prominence_db(os_, n, p, half_width=half_width)
                      for p in positions]
                     for n in range(1, max_order + 1)])


def peak_in_band(f: np.ndarray, ratio_db: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """(frequency, dB) of the largest ratio within lo-hi Hz."""
    sel = (f >= lo) & (f <= hi)
    if not np.any(sel):
        return float("nan"), 0.0
    i = int(np.argmax(ratio_db[sel]))
    return float(f[sel][i]), float(ratio_db[sel][i])


def half_power_damping(f: np.ndarray, psd: np.ndarray, f0: float) -> float:
    """Damping ratio from the half-power bandwidth of a resonance peak near f0: zeta ≈ (f2 - f1) / (2·fr),
    crossings interpolated linearly (exact for light damping of an SDOF |H|²)."""
    sel = np.nonzero((f > 0.5 * f0) & (f < 1.5 * f0))[0]
    if len(sel) < 5:
        return 0.02
    near = sel[np.abs(f[sel] - f0) <= max(3 * (f[1] - f[0]), 0.02 * f0)]
    k = int(near[np.argmax(psd[near])]) if len(near) else int(sel[np.argmax(psd[sel])])
    half = psd[k] / 2
    a = k
    while a > sel[0] and psd[a] > half:
        a -= 1
    b = k
    while b < sel[-1] and psd[b] > half:
        b += 1
    fa = f[a] + (half - psd[a]) / (psd[a + 1] - psd[a]) * (f[a + 1] - f[a]) if psd[a + 1] != psd[a] else f[a]
    fb = f[b - 1] + (psd[b - 1] - half) / (psd[b - 1] - psd[b]) * (f[b] - f[b - 1]) if psd[b - 1] != psd[b] else f[b]
    return float(np.clip((fb - fa) / (2 * f[k]), 0.005, 0.15))


def excess_peaks(meas: Spectra, sim: Spectra, f_lo: float = 0.4, f_hi: float = 100.0, min_db: float = 3.0,
                 max_peaks: int = 6) -> list[dict]:
    """Frequencies where measured exceeds simulated (position-averaged smoothed dB ratio), biggest first."""
    r = smoothed_ratio_db(meas, sim, 5)
    f = meas.f_hz
    avg = np.mean([r[p][:, 1:].max(axis=1) for p in r], axis=0)
    sel = (f >= f_lo) & (f <= min(f_hi, 0.45 * meas.fs_hz))
    idx, props = signal.find_peaks(np.where(sel, avg, -99), height=min_db, prominence=2.0)
    first, last = np.nonzero(sel)[0][[0, -1]]
    keep = (idx > first + 2) & (idx < last - 2)  # a maximum at the edge of the range is not a peak
    idx, heights = idx[keep], props["peak_heights"][keep]
    order = np.argsort(heights)[::-1][:max_peaks]
    out = [{"f_hz": float(f[idx[i]]), "excess_db": float(heights[i]),
            "wavelength_m": float(meas.speed_mps / f[idx[i]]), "kind": "peak"} for i in order]
    low = np.nonzero(sel & (f < 3.0))[0]
    if len(low) > 3 and np.mean(avg[low[:3]]) > min_db:  # excess rising towards the lowest frequencies
        k = int(low[0])
        while k + 1 <= low[-1] and avg[k + 1] > min_db:  # end of the excess block from the lowest band up
            k += 1
        out.append({"f_hz": float(f[k]), "excess_db": float(np.mean(avg[low[:3]])),
                    "wavelength_m": float(meas.speed_mps / f[k]), "kind": "low-frequency crossover"})
    return out


def classify_peak_track(points: list[tuple[float, float]], wheel_radius_m: float, tol: float = 0.06) -> str:
    """Classify (speed, frequency) points of one peak: slope of log f against log v ~0 vehicle-fixed,
    ~1 track-fixed, or wheel-fixed when additionally 2·pi·r·f/v is an integer order."""
    if len(points) < 2:
        return "undetermined"
    v, f = np.array(points).T
    if np.ptp(np.log(v)) < 0.05:
        return "undetermined"
    slope = np.polyfit(np.log(v), np.log(f), 1)[0]
    if abs(slope) < 0.3:
        return "vehicle-fixed"
    if abs(slope - 1) < 0.3:
        orders = 2 * np.pi * wheel_radius_m * f / v
        if np.all(np.abs(orders - np.round(orders)) < max(tol * orders.mean(), 0.12)) and orders.mean() >= 0.8:
            return "wheel-fixed"
        return "track-fixed"
    return "undetermined"


def speed_signature(runs: list[tuple[Recording, Recording]], wheel_radius_m: float) -> dict:
    """Peaks of the measured-over-simulated excess for each run (measured, simulated) and their
    tracks across speeds. Runs at one speed are split into speed thirds when the speed varies by >10 %."""
    pts = []
    for meas, sim in runs:
        pieces = [(meas, sim)]
        v = meas.speed_mps
        if np.ptp(v) > 0.1 * np.mean(v):
            edges = np.quantile(v, [0, 1 / 3, 2 / 3, 1])
            pieces = []
            for a, b in zip(edges[:-1], edges[1:], strict=True):
                m = (v >= a) & (v <= b)
                if m.sum() > 20 * meas.fs_hz:
                    pieces.append((meas.select(m), sim.select(m)))
        for pm, ps in pieces:
            for pk in excess_peaks(spectra(pm), spectra(ps)):
                pts.append({"speed_mps": pm.mean_speed_mps, **pk})
    tracks: list[dict] = []
    for p in sorted(pts, key=lambda d: -d["excess_db"]):
        for tr in tracks:
            q = tr["points"][0]
            if abs(p["speed_mps"] / q["speed_mps"] - 1) < 0.03:
                continue
            if p.get("kind") != q.get("kind"):
                continue
            tol = 0.15 if p.get("kind") == "low-frequency crossover" else 0.06  # a crossover is a soft edge
            if abs(p["f_hz"] / q["f_hz"] - 1) < tol or abs(p["wavelength_m"] / q["wavelength_m"] - 1) < tol:
                tr["points"].append(p)
                break
        else:
            tracks.append({"points": [p]})
    for tr in tracks:
        tr["class"] = classify_peak_track([(q["speed_mps"], q["f_hz"]) for q in tr["points"]], wheel_radius_m)
    return {"points": pts, "tracks": tracks}


def speed_signature_figure(sig: dict, wheel_radius_m: float, path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    colours = {"vehicle-fixed": "tab:blue", "track-fixed": "tab:green", "wheel-fixed": "tab:red", "undetermined": "0.5"}
    vs = [p["speed_mps"] for p in sig["points"]] or [10.0, 40.0]
    vv = np.linspace(0.8 * min(vs), 1.2 * max(vs), 20)
    for n in range(1, 9):
        ax.plot(vv, n * vv / (2 * np.pi * wheel_radius_m), ":", color="tab:red", lw=0.6)
    for tr in sig["tracks"]:
        v = [q["speed_mps"] for q in tr["points"]]
        f = [q["f_hz"] for q in tr["points"]]
        ax.plot(v, f, "o-", color=colours[tr["class"]], ms=5, label=tr["class"])
    h, lab = ax.get_legend_handles_labels()
    uniq = dict(zip(lab, h, strict=True))
    ax.legend(uniq.values(), uniq.keys(), fontsize=8)
    ax.set_yscale("log")
    ax.set_xlabel("speed (m/s)")
    ax.set_ylabel("gap peak frequency (Hz)")
    ax.set_title("speed signature (dotted: N·v/(2πr), N = 1-8)", fontsize=9)
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return path
