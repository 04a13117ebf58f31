"""Seat transmissibility from measured spectra, H(f) = G_ab(f) / G_aa(f) (seed 000 eq. 1).

``estimate_transmissibility`` gives H from a floor signal a and a seat/backrest signal b (Welch
cross- and auto-spectra, scipy.signal.csd/welch); ``apply_transmissibility`` filters a floor signal
through H (FFT, linear interpolation of H in frequency) to estimate the seat-pan or backrest signal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal


@dataclass(frozen=True)
class Transmissibility:
    """H(f) on a frequency grid, with the coherence of the estimate."""

    freq_hz: np.ndarray
    h: np.ndarray
    coherence: np.ndarray


def estimate_transmissibility(a: np.ndarray, b: np.ndarray, fs_hz: float, nperseg: int = 1024) -> Transmissibility:
    """H = G_ab / G_aa (seed 000 eq. 1) with Welch averaging."""
    f, gab = scipy.signal.csd(a, b, fs=fs_hz, nperseg=nperseg)
    _, gaa = scipy.signal.welch(a, fs=fs_hz, nperseg=nperseg)
    _, coh = scipy.signal.coherence(a, b, fs=fs_hz, nperseg=nperseg)
    return Transmissibility(f, gab / np.where(gaa > 0, gaa, np.inf), coh)


def apply_transmissibility(a: np.ndarray, fs_hz: float, t: Transmissibility) -> np.ndarray:
    """Seat signal estimate b = IFFT(H(f) A(f)); H taken as 0 beyond the estimated band."""
    n = len(a)
    f = np.fft.rfftfreq(n, 1 / fs_hz)
    h = np.interp(f, t.freq_hz, t.h.real, right=0.0) + 1j * np.interp(f, t.freq_hz, t.h.imag, right=0.0)
    return np.fft.irfft(np.fft.rfft(a) * h, n=n)


# ---- scenario wiring: seat-pan and backrest channels from a floor position ------------------------------

AXES = {"x": 0, "y": 1, "z": 2}

#: seed 000 s.3.3: seat-pan and backrest y/z from the floor y/z (Fig. 6a-d), the fore-and-aft backrest from the
#: *vertical* floor acceleration (Fig. 6e), seat-pan x from floor x (the paper leaves it out: small). The measured
#: transmissibilities of Fig. 6 are not in the text: the default is unity (ASSUMED), as the seed 000 findings use.
DEFAULT_SEAT_CHANNELS: dict[str, dict[str, object]] = {
    "seat_pan_x": {"from": "x"}, "seat_pan_y": {"from": "y"}, "seat_pan_z": {"from": "z"},
    "backrest_x": {"from": "z"}, "backrest_y": {"from": "y"}, "backrest_z": {"from": "z"},
}


@dataclass(frozen=True)
class SeatChannel:
    """One seat/backrest channel: floor axis ``axis`` (0 x, 1 y, 2 z) through a transmissibility: a constant
    ``gain``, a base-excited SDOF (``sdof_f_hz``, ``sdof_zeta``: H = (1 + 2j zeta r)/(1 - r² + 2j zeta r),
    r = f/f_n) or a measured H(f) (``measured``, e.g. from :func:`estimate_transmissibility` or a CSV)."""

    name: str
    axis: int
    gain: float = 1.0
    sdof_f_hz: float | None = None
    sdof_zeta: float | None = None
    measured: Transmissibility | None = None

    def response(self, f_hz: np.ndarray) -> np.ndarray:
        """Complex H at ``f_hz``; 0 at DC (a piezo-electric seat pad measures no DC, seed 000 s.2.1)."""
        f = np.asarray(f_hz, dtype=float)
        if self.measured is not None:
            t = self.measured
            h = np.interp(f, t.freq_hz, t.h.real, right=0.0) + 1j * np.interp(f, t.freq_hz, t.h.imag, right=0.0)
        elif self.sdof_f_hz is not None:
            r = f / self.sdof_f_hz
            z2 = 2j * float(self.sdof_zeta if self.sdof_zeta is not None else 0.0) * r
            h = (1.0 + z2) / (1.0 - r**2 + z2)
        else:
            h = np.full(f.shape, complex(self.gain))
        return np.where(f > 0, h, 0.0)


def read_transmissibility_csv(path: str) -> Transmissibility:
    """CSV with a header line and columns freq_hz, re, im[, coherence] (as written by
    :func:`write_transmissibility_csv`)."""
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] < 3 or len(data) < 2:
        raise ValueError(f"{path}: need >= 2 rows of freq_hz, re, im[, coherence]")
    if np.any(np.diff(data[:, 0]) <= 0) or not np.all(np.isfinite(data)):
        raise ValueError(f"{path}: freq_hz must increase and all values be finite")
    coh = data[:, 3] if data.shape[1] > 3 else np.ones(len(data))
    return Transmissibility(data[:, 0], data[:, 1] + 1j * data[:, 2], coh)


def write_transmissibility_csv(path: str, t: Transmissibility) -> None:
    np.savetxt(path, np.column_stack([t.freq_hz, t.h.real, t.h.imag, t.coherence]), delimiter=",",
               header="freq_hz,re,im,coherence", comments="")


def _real(v: object, where: str, lo: float, hi: float) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or not lo <= v <= hi:
        raise ValueError(f"{where} = {v!r}: must be a finite number in [{lo}, {hi}]")
    return float(v)


def seat_channels_from_dict(data: dict | bool | None, where: str = "sensors.seat") -> tuple[str | None, tuple[SeatChannel, ...]]:
    """``{position: NAME, channels: {name: {from: x|y|z, gain | sdof: {f_hz, zeta} | csv: PATH}}}`` ->
    (floor position name or None = the first, channels). ``true`` or ``{}``: the seed 000 set, unity."""
    if data is True or data is None:
        data = {}
    if not isinstance(data, dict):
        raise ValueError(f"{where}: must be true or a mapping {{position, channels}}")
    bad = sorted(set(data) - {"position", "channels"})
    if bad:
        raise ValueError(f"{where}: unknown key(s) {bad}; allowed: ['channels', 'position']")
    pos = data.get("position")
    if pos is not None and not isinstance(pos, str):
        raise ValueError(f"{where}.position = {pos!r}: must be the name of one of sensors.positions")
    spec = data.get("channels", DEFAULT_SEAT_CHANNELS)
    if not isinstance(spec, dict) or not spec:
        raise ValueError(f"{where}.channels: must be a non-empty mapping name -> {{from, gain|sdof|csv}}")
    out = []
    for name, ch in spec.items():
        w = f"{where}.channels.{name}"
        if not isinstance(ch, dict):
            raise ValueError(f"{w}: must be a mapping {{from: x|y|z, gain | sdof | csv}}")
        bad = sorted(set(ch) - {"from", "gain", "sdof", "csv"})
        if bad:
            raise ValueError(f"{w}: unknown key(s) {bad}; allowed: ['csv', 'from', 'gain', 'sdof']")
        if ch.get("from") not in AXES:
            raise ValueError(f"{w}.from = {ch.get('from')!r}: floor axis x, y or z")
        if sum(k in ch for k in ("gain", "sdof", "csv")) > 1:
            raise ValueError(f"{w}: give one of gain, sdof, csv")

        kw: dict = {}
        if "gain" in ch:
            kw["gain"] = _real(ch["gain"], f"{w}.gain", -10.0, 10.0)
        if "sdof" in ch:
            s = ch["sdof"]
            if not isinstance(s, dict) or sorted(s) != ["f_hz", "zeta"]:
                raise ValueError(f"{w}.sdof: must be a mapping {{f_hz, zeta}}")
            kw["sdof_f_hz"] = _real(s["f_hz"], f"{w}.sdof.f_hz", 0.1, 100.0)
            kw["sdof_zeta"] = _real(s["zeta"], f"{w}.sdof.zeta", 0.0, 5.0)
        if "csv" in ch:
            try:
                kw["measured"] = read_transmissibility_csv(str(ch["csv"]))
            except (OSError, ValueError) as exc:
                raise ValueError(f"{w}.csv: {exc}") from exc
        out.append(SeatChannel(str(name), AXES[ch["from"]], **kw))
    return pos, tuple(out)


def seat_signals(floor_acc_mps2: np.ndarray, fs_hz: float, channels: tuple[SeatChannel, ...]) -> dict[str, np.ndarray]:
    """Seat-pan/backrest estimates b = IFFT(H A) of the floor acceleration (n, 3), mean removed (no DC)."""
    acc = np.asarray(floor_acc_mps2, dtype=float)
    n = len(acc)
    f = np.fft.rfftfreq(n, 1 / fs_hz)
    spec = np.fft.rfft(acc - acc.mean(axis=0), axis=0)
    return {c.name: np.fft.irfft(spec[:, c.axis] * c.response(f), n=n) for c in channels}
