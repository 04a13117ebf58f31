"""Where the gap lies: per position and axis, per one-third-octave band (dB and share of the
weighted mean-square difference), per wavelength at the run's speed, per track section, per event.

Frequency weighting: EN 12299 uses Wd for x, y and Wb for z (ISO 8041-1 formulae 1-5, parameters from
/work/shared/reference/weightings.md: Wb f1 0.4, f2 100, f3 16, f4 16, Q4 0.55, f5 2.5, Q5 0.9, f6 4,
Q6 0.95, K 1.024; Wd f1 0.4, f2 100, f3 = f4 = 2, Q4 0.63). It is applied in the frequency domain to
whole records (the diagnosis is offline); the live path lives in ``comfort_nodes.weighting``.
One-third-octave bands: base-10 centres fc = 10^(n/10) Hz, edges fc·10^(±1/20) (IEC 61260-1).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import signal

from .recording import AXES, Recording

_WPAR: dict[str, dict[str, Any]] = {
    "Wb": dict(f1=0.4, f2=100.0, f3=16.0, f4=16.0, q4=0.55, f5=2.5, q5=0.9, f6=4.0, q6=0.95, k=1.024),
    "Wd": dict(f1=0.4, f2=100.0, f3=2.0, f4=2.0, q4=0.63, f5=None, q5=None, f6=None, q6=None, k=1.0),
}
AXIS_WEIGHTING = {"x": "Wd", "y": "Wd", "z": "Wb"}


def weighting_response(f_hz: np.ndarray, name: str) -> np.ndarray:
    """Complex analog weighting H(j2πf), ISO 8041-1 formulae 1-5 (Q1 = Q2 = 1/√2)."""
    p = _WPAR[name]
    s = 2j * np.pi * np.asarray(f_hz, float)
    s = np.where(s == 0, 1e-12j, s)
    w1, w2, w3, w4 = (2 * np.pi * p[k] for k in ("f1", "f2", "f3", "f4"))
    q = 1 / np.sqrt(2)
    h = 1 / (1 + w1 / (q * s) + w1**2 / s**2)
    h = h / (1 + s / (q * w2) + s**2 / w2**2)
    h = h * p["k"] * (1 + s / w3) / (1 + s / (p["q4"] * w4) + s**2 / w4**2)
    if p["f5"]:
        w5, w6 = 2 * np.pi * p["f5"], 2 * np.pi * p["f6"]
        h = h * (1 + s / (p["q5"] * w5) + s**2 / w5**2) / (1 + s / (p["q6"] * w6) + s**2 / w6**2) * (w5 / w6) ** 2
    return h


def weight_signal(x: np.ndarray, fs_hz: float, name: str) -> np.ndarray:
    """Weighted time signal (frequency-domain multiplication by the analog response, mean removed)."""
    n = len(x)
    nf = 1 << int(np.ceil(np.log2(2 * n)))
    spec = np.fft.rfft(x - np.mean(x), nf)
    f = np.fft.rfftfreq(nf, 1 / fs_hz)
    return np.fft.irfft(spec * weighting_response(f, name), nf)[:n]


def third_octave_bands(f_lo: float = 0.5, f_hi: float = 80.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres and lower/upper edges of the base-10 one-third-octave bands covering f_lo-f_hi (Hz)."""
    n = np.arange(int(np.round(10 * np.log10(f_lo))), int(np.round(10 * np.log10(f_hi))) + 1)
    fc = 10.0 ** (n / 10)
    return fc, fc * 10 ** (-1 / 20), fc * 10 ** (1 / 20)


@dataclass
class Spectra:
    """Welch PSDs ((m/s²)²/Hz) per position and axis, mean removed."""

    f_hz: np.ndarray
    psd: dict[str, np.ndarray]  # position -> (nf, 3)
    fs_hz: float
    speed_mps: float


def spectra(rec: Recording, seg_s: float = 8.0) -> Spectra:
    fs = rec.fs_hz
    nper = int(min(seg_s * fs, len(rec.t_s) // 2))
    out = {}
    f = np.zeros(0)
    for pos in rec.positions:
        f, p = signal.welch(rec.acc[pos], fs, nperseg=nper, axis=0, detrend="constant")
        out[pos] = p
    return Spectra(f, out, fs, rec.mean_speed_mps)


def band_powers(sp: Spectra, edges_lo: np.ndarray, edges_hi: np.ndarray, weighted: bool = False) -> dict[str, np.ndarray]:
    """Mean-square per band (position -> (nb, 3)), by exact integration of the interpolated PSD."""
    f = sp.f_hz
    out = {}
    for pos, p in sp.psd.items():
        cols = []
        for k, ax in enumerate(AXES):
            pk = p[:, k] * (np.abs(weighting_response(f, AXIS_WEIGHTING[ax])) ** 2 if weighted else 1.0)
            cum = np.concatenate([[0.0], np.cumsum(0.5 * (pk[1:] + pk[:-1]) * np.diff(f))])
            cols.append(np.interp(edges_hi, f, cum) - np.interp(edges_lo, f, cum))
        out[pos] = np.maximum(np.column_stack(cols), 1e-30)
    return out


@dataclass
class BandGap:
    fc_hz: np.ndarray
    wavelength_m: np.ndarray  # v / fc at the run's mean speed
    level_db: dict[str, np.ndarray]  # position -> (nb, 3): 10 log10(measured / simulated)
    share: dict[str, np.ndarray]  # position -> (nb, 3): band share of the weighted mean-square difference
    weighted_rms_meas: dict[str, np.ndarray]  # position -> (3,)
    weighted_rms_sim: dict[str, np.ndarray]

    def to_dict(self) -> dict:
        return {"fc_hz": self.fc_hz.round(4).tolist(), "wavelength_m": self.wavelength_m.round(3).tolist(),
                "level_db": {p: v.T.round(2).tolist() for p, v in self.level_db.items()},
                "share": {p: v.T.round(4).tolist() for p, v in self.share.items()},
                "weighted_rms_meas_mps2": {p: v.round(5).tolist() for p, v in self.weighted_rms_meas.items()},
                "weighted_rms_sim_mps2": {p: v.round(5).tolist() for p, v in self.weighted_rms_sim.items()}}


def band_gap(meas: Spectra, sim: Spectra, f_lo: float = 0.5, f_hi: float = 80.0) -> BandGap:
    fc, lo, hi = third_octave_bands(f_lo, min(f_hi, 0.45 * meas.fs_hz))
    pm, ps = band_powers(meas, lo, hi), band_powers(sim, lo, hi)
    wm, ws = band_powers(meas, lo, hi, True), band_powers(sim, lo, hi, True)
    level, share, rm, rs = {}, {}, {}, {}
    for pos in pm:
        if pos not in ps:
            continue
        level[pos] = 10 * np.log10(pm[pos] / ps[pos])
        d = wm[pos] - ws[pos]
        share[pos] = d / np.maximum(np.abs(d).sum(axis=0, keepdims=True), 1e-30)
        rm[pos], rs[pos] = np.sqrt(wm[pos].sum(axis=0)), np.sqrt(ws[pos].sum(axis=0))
    return BandGap(fc, meas.speed_mps / fc, level, share, rm, rs)


def band_distance_db(meas: Spectra, sim: Spectra, f_lo: float = 0.5, f_hi: float = 80.0,
                     axes: tuple[int, ...] = (0, 1, 2)) -> float:
    """RMS over bands, positions and axes of the band-level difference (dB), 0.5-80 Hz by default."""
    g = band_gap(meas, sim, f_lo, f_hi)
    vals = np.concatenate([g.level_db[p][:, list(axes)].ravel() for p in g.level_db])
    return float(np.sqrt(np.mean(vals**2)))


# ------------------------------------------------------------------ time-domain measures
def weighted(rec: Recording) -> dict[str, np.ndarray]:
    fs = rec.fs_hz
    return {p: np.column_stack([weight_signal(rec.acc[p][:, k], fs, AXIS_WEIGHTING[ax]) for k, ax in enumerate(AXES)])
            for p in rec.positions}


def cc_series(aw: np.ndarray, fs_hz: float, window_s: float = 5.0, hop_s: float = 1.0) -> np.ndarray:
    """Continuous comfort C_C (EN 12299): RMS of the weighted signal over 5 s windows, 1 s hop; (nw, 3)."""
    w, hop = int(round(window_s * fs_hz)), int(round(hop_s * fs_hz))
    starts = np.arange(0, len(aw) - w + 1, hop)
    c = np.concatenate([np.zeros((1, aw.shape[1])), np.cumsum(aw**2, axis=0)])
    return np.sqrt((c[starts + w] - c[starts]) / w)


def nmv(aw: np.ndarray, fs_hz: float) -> float:
    """N_MV = 6·sqrt(aXP95² + aYP95² + aZP95²) over consecutive (non-overlapping) 5 s RMS values
    (EN 12299 standard method; percentile by linear interpolation, numpy default). Records shorter
    than 5 min use all the windows they have."""
    c = cc_series(aw, fs_hz, 5.0, 5.0)
    return float(6 * np.sqrt(np.sum(np.percentile(c, 95, axis=0) ** 2)))


@dataclass
class SectionGap:
    section_m: float
    start_m: np.ndarray
    rms_meas: dict[str, np.ndarray]  # position -> (ns, 3) weighted RMS per section
    rms_sim: dict[str, np.ndarray]

    def to_dict(self) -> dict:
        return {"section_m": self.section_m, "start_m": self.start_m.round(1).tolist(),
                "cc_meas_mps2": {p: v.T.round(5).tolist() for p, v in self.rms_meas.items()},
                "cc_sim_mps2": {p: v.T.round(5).tolist() for p, v in self.rms_sim.items()}}


def section_gap(meas: Recording, sim: Recording, section_m: float = 100.0,
                wm: dict | None = None, ws: dict | None = None) -> SectionGap:
    """Weighted RMS (the C_C level) per track section of ``section_m`` (measured chainage)."""
    wm = wm or weighted(meas)
    ws = ws or weighted(sim)
    x = meas.chainage_m
    starts = np.arange(np.floor(x.min() / section_m) * section_m, x.max(), section_m)
    idx = np.clip(np.searchsorted(starts, x, side="right") - 1, 0, len(starts) - 1)
    counts = np.bincount(idx, minlength=len(starts))
    keep = counts > 0.5 * section_m / max(meas.mean_speed_mps, 0.1) * meas.fs_hz
    rm, rs = {}, {}
    for p in wm:
        if p not in ws:
            continue
        rm[p] = np.column_stack([np.sqrt(np.bincount(idx, wm[p][:, k] ** 2, len(starts)) / np.maximum(counts, 1)) for k in range(3)])[keep]
        rs[p] = np.column_stack([np.sqrt(np.bincount(idx, ws[p][:, k] ** 2, len(starts)) / np.maximum(counts, 1)) for k in range(3)])[keep]
    return SectionGap(section_m, starts[keep], rm, rs)


@dataclass
class Event:
    position: str
    axis: str
    chainage_m: float
    t_s: float
    peak_mps2: float
    source: str  # measured_only | simulated_only


@dataclass
class EventGap:
    threshold_sigma: float
    events: list[Event] = field(default_factory=list)
    n_measured: int = 0
    n_simulated: int = 0
    n_matched: int = 0

    def to_dict(self) -> dict:
        return {"threshold_sigma": self.threshold_sigma, "n_measured": self.n_measured,
                "n_simulated": self.n_simulated, "n_matched": self.n_matched,
                "unmatched": [e.__dict__ for e in self.events[:200]]}


def _peaks(x: np.ndarray, fs: float, thr: float) -> np.ndarray:
    idx, _ = signal.find_peaks(np.abs(x), height=thr, distance=max(1, int(0.5 * fs)))
    return idx


def event_gap(meas: Recording, sim: Recording, k_sigma: float = 5.0, tol_m: float = 3.0,
              band_hz: tuple[float, float] = (0.5, 80.0)) -> EventGap:
    """Discrete events (seed 003): peaks of band-passed acceleration above k_sigma robust standard
    deviations of the *simulated* signal, matched between measured and simulated by chainage."""
    fs = meas.fs_hz
    sos = signal.butter(2, [band_hz[0], min(band_hz[1], 0.45 * fs)], "bandpass", fs=fs, output="sos")
    out = EventGap(k_sigma)
    for p in meas.positions:
        if p not in sim.acc:
            continue
        for k, ax in enumerate(AXES):
            xm = signal.sosfiltfilt(sos, meas.acc[p][:, k] - meas.acc[p][:, k].mean())
            xs = signal.sosfiltfilt(sos, sim.acc[p][:, k] - sim.acc[p][:, k].mean())
            sig = 1.4826 * np.median(np.abs(xs - np.median(xs))) + 1e-12
            im, is_ = _peaks(xm, fs, k_sigma * sig), _peaks(xs, fs, k_sigma * sig)
            cm, cs = meas.chainage_m[im], sim.chainage_m[is_]
            out.n_measured += len(im)
            out.n_simulated += len(is_)
            for i, c in zip(im, cm, strict=True):
                if len(cs) and np.min(np.abs(cs - c)) <= tol_m:
                    out.n_matched += 1
                else:
                    out.events.append(Event(p, ax, float(c), float(meas.t_s[i]), float(xm[i]), "measured_only"))
            for i, c in zip(is_, cs, strict=True):
                if not (len(cm) and np.min(np.abs(cm - c)) <= tol_m):
                    out.events.append(Event(p, ax, float(c), float(sim.t_s[i]), float(xs[i]), "simulated_only"))
    return out


# ------------------------------------------------------------------ figures
def heatmap_figure(gap: BandGap, path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pos = list(gap.level_db)
    fig, axs = plt.subplots(1, 3, figsize=(13, 3.6), sharey=True)
    vmax = max(3.0, float(np.nanmax(np.abs(np.concatenate([gap.level_db[p].ravel() for p in pos])))))
    im = None
    for k, ax in enumerate(axs):
        m = np.array([gap.level_db[p][:, k] for p in pos])
        im = ax.imshow(m, aspect="auto", cmap="RdBu_r", vmin=-vmax, vmax=vmax, origin="lower")
        ax.set_title(f"axis {AXES[k]} ({AXIS_WEIGHTING[AXES[k]]})")
        ticks = np.arange(0, len(gap.fc_hz), 3)
        ax.set_xticks(ticks, [f"{gap.fc_hz[i]:.3g}" for i in ticks], rotation=45)
        ax.set_xlabel("1/3-octave band centre (Hz)")
    axs[0].set_yticks(range(len(pos)), pos)
    assert im is not None
    fig.colorbar(im, ax=axs, label="measured - simulated (dB)")
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return path


def chainage_figure(sec: SectionGap, path: str) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(2, 1, figsize=(11, 5), sharex=True)
    for k, ax in zip((2, 1), axs, strict=True):
        for p in sec.rms_meas:
            ax.plot(sec.start_m + sec.section_m / 2, sec.rms_meas[p][:, k] - sec.rms_sim[p][:, k], ".-", label=p)
        ax.axhline(0, color="k", lw=0.5)
        ax.set_ylabel(f"ΔC_C{AXES[k]} (m/s²)")
    axs[0].legend(fontsize=7, ncol=5)
    axs[-1].set_xlabel(f"chainage (m), {sec.section_m:.0f} m sections")
    fig.savefig(path, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return path


def spectra_figure(meas: Spectra, sims: dict[str, Spectra], path: str, positions: list[str] | None = None) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    positions = positions or list(meas.psd)
    fig, axs = plt.subplots(2, len(positions), figsize=(3.2 * len(positions), 5.5), sharex=True, squeeze=False)
    sel = (meas.f_hz >= 0.2) & (meas.f_hz <= 0.45 * meas.fs_hz)
    for j, p in enumerate(positions):
        for i, k in enumerate((2, 1)):
            ax = axs[i, j]
            ax.loglog(meas.f_hz[sel], meas.psd[p][sel, k], "k", lw=1.2, label="measured")
            for name, sp in sims.items():
                ax.loglog(sp.f_hz[sel], sp.psd[p][sel, k], lw=0.9, label=name)
            ax.set_title(f"{p} {AXES[k]}", fontsize=9)
            ax.grid(True, which="both", lw=0.3)
    axs[0, 0].legend(fontsize=7)
    axs[1, 0].set_xlabel("Hz")
    axs[0, 0].set_ylabel("PSD (m/s²)²/Hz")
    fig.savefig(path, dpi=80, bbox_inches="tight")
    plt.close(fig)
    return path
