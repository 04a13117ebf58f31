"""Measured track geometry: CSV import/export, resampling, recording-car filter, EN 13848 bands.

CSV format (UTF-8, comma separated, ``#`` comment lines anywhere, one header line with these names
in any order; ``cant_mm`` and ``curvature_1pm`` may be omitted and then read as 0)::

    # track_sim measured track geometry
    # chainage_m    chainage along the track (m), strictly increasing (uneven spacing allowed)
    # z_left_mm     left rail vertical irregularity (mm, up positive)
    # z_right_mm    right rail vertical irregularity (mm, up positive)
    # y_left_mm     left rail lateral irregularity (mm, to the left positive, REP 103)
    # y_right_mm    right rail lateral irregularity (mm, to the left positive)
    # cant_mm       cant (mm), signed like the curvature it compensates
    # curvature_1pm horizontal curvature (1/m, left-hand curve positive)
    chainage_m,z_left_mm,z_right_mm,y_left_mm,y_right_mm,cant_mm,curvature_1pm

Bad input raises :class:`GeometryCsvError` naming the file, the line number (1-based, counting
comment lines) and the column.

Recording-car emulation (seed 000 section 2.2: "as is standard practice, these were high-pass
filtered at a cut-off wavelength of 35 m and sampled at 0.4-m intervals"):
:func:`recording_car_filter` applies a Butterworth high-pass in the spatial domain, either
``zero_phase`` (forward-backward, cascade -3 dB at the cut-off; how recorded geometry is usually
post-processed) or ``causal`` (single pass, -3 dB at the cut-off, with the phase lag of a real-time
on-board filter). EN 13848-1 wavelength bands D1 (3-25 m), D2 (25-70 m), D3 (70-150 m) are
zero-phase Butterworth band-passes with -3 dB at the band edges (:func:`en13848_bands`).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy import fft as sp_fft
from scipy import signal

from .irregularity import RailIrregularity, generate_irregularity
from .spectra import IrregularitySpec

FloatArray = NDArray[np.float64]

REQUIRED = ("chainage_m", "z_left_mm", "z_right_mm", "y_left_mm", "y_right_mm")
OPTIONAL = ("cant_mm", "curvature_1pm")
COLUMNS = REQUIRED + OPTIONAL
EN13848_BANDS_M: dict[str, tuple[float, float]] = {"D1": (3.0, 25.0), "D2": (25.0, 70.0), "D3": (70.0, 150.0)}
HEADER_DOC = """# track_sim measured track geometry
# chainage_m    chainage along the track (m), strictly increasing
# z_left_mm     left rail vertical irregularity (mm, up positive)
# z_right_mm    right rail vertical irregularity (mm, up positive)
# y_left_mm     left rail lateral irregularity (mm, to the left positive, REP 103)
# y_right_mm    right rail lateral irregularity (mm, to the left positive)
# cant_mm       cant (mm), signed like the curvature it compensates
# curvature_1pm horizontal curvature (1/m, left-hand curve positive)
"""


class GeometryCsvError(ValueError):
    """Bad measured-geometry CSV; the message names file, line and column."""


@dataclass
class MeasuredGeometry:
    """Irregularity of both rails plus the cant and curvature recorded with it."""

    irregularity: RailIrregularity
    cant_m: FloatArray
    curvature_1pm: FloatArray

    @property
    def chainage_m(self) -> FloatArray:
        return self.irregularity.chainage_m


def read_geometry_csv(path: str | Path, *, resample_dx_m: float | None = None) -> MeasuredGeometry:
    """Read the CSV documented in this module; optionally resample onto a uniform ``resample_dx_m`` grid."""
    path = Path(path)
    cols: dict[str, list[float]] = {}
    header: list[str] | None = None
    last_x = -math.inf
    last_line = 0
    with path.open(newline="", encoding="utf-8") as fh:
        for lineno, row in enumerate(csv.reader(fh), start=1):
            if not row or row[0].lstrip().startswith("#") or all(not c.strip() for c in row):
                continue
            if header is None:
                header = [c.strip() for c in row]
                missing = [c for c in REQUIRED if c not in header]
                unknown = [c for c in header if c not in COLUMNS]
                if missing or unknown or len(set(header)) != len(header):
                    raise GeometryCsvError(
                        f"{path}:{lineno}: bad header {header}: missing {missing}, unknown {unknown}; "
                        f"expected columns {list(COLUMNS)} (cant_mm, curvature_1pm optional)")
                cols = {c: [] for c in header}
                continue
            if len(row) != len(header):
                raise GeometryCsvError(f"{path}:{lineno}: {len(row)} fields, header has {len(header)}")
            for name, cell in zip(header, row, strict=True):
                try:
                    val = float(cell)
                except ValueError:
                    raise GeometryCsvError(
                        f"{path}:{lineno}: column {name!r}: {cell.strip()!r} is not a number") from None
                if not math.isfinite(val):
                    raise GeometryCsvError(f"{path}:{lineno}: column {name!r}: value {cell.strip()!r} is not finite")
                cols[name].append(val)
            x = cols["chainage_m"][-1]
            if x <= last_x:
                raise GeometryCsvError(f"{path}:{lineno}: column 'chainage_m': {x} is not greater than "
                                       f"{last_x} on line {last_line} (chainage must strictly increase)")
            last_x, last_line = x, lineno
    if header is None or len(cols.get("chainage_m", [])) < 2:
        raise GeometryCsvError(f"{path}: needs a header line and at least two data lines")
    arr = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    n = arr["chainage_m"].size
    irr = RailIrregularity(arr["chainage_m"], arr["z_left_mm"] * 1e-3, arr["z_right_mm"] * 1e-3,
                           arr["y_left_mm"] * 1e-3, arr["y_right_mm"] * 1e-3)
    geom = MeasuredGeometry(irr, arr.get("cant_mm", np.zeros(n)) * 1e-3, arr.get("curvature_1pm", np.zeros(n)))
    return resample(geom, resample_dx_m) if resample_dx_m is not None else geom


def write_geometry_csv(path: str | Path, geometry: MeasuredGeometry | RailIrregularity) -> None:
    """Write the documented CSV (values with 10 significant digits)."""
    if isinstance(geometry, RailIrregularity):
        n = len(geometry)
        geometry = MeasuredGeometry(geometry, np.zeros(n), np.zeros(n))
    irr = geometry.irregularity
    data = np.column_stack([irr.chainage_m, irr.z_left_m * 1e3, irr.z_right_m * 1e3, irr.y_left_m * 1e3,
                            irr.y_right_m * 1e3, geometry.cant_m * 1e3, geometry.curvature_1pm])
    with Path(path).open("w", encoding="utf-8") as fh:
        fh.write(HEADER_DOC)
        fh.write(",".join(COLUMNS) + "\n")
        np.savetxt(fh, data, delimiter=",", fmt="%.10g")


def resample(geometry: MeasuredGeometry, dx_m: float) -> MeasuredGeometry:
    """Linear interpolation onto ``k dx_m`` inside the recorded range (no anti-alias filter: when
    coarsening, low-pass first, e.g. with :func:`en13848_band_filter`)."""
    if not (dx_m > 0 and math.isfinite(dx_m)):
        raise ValueError(f"resample: dx_m must be positive, got {dx_m}")
    x = geometry.chainage_m
    k0, k1 = math.ceil(x[0] / dx_m - 1e-9), math.floor(x[-1] / dx_m + 1e-9)
    xn = np.arange(k0, k1 + 1) * dx_m
    irr = geometry.irregularity.at(np.clip(xn, x[0], x[-1]))
    irr.chainage_m = xn
    return MeasuredGeometry(irr, np.interp(xn, x, geometry.cant_m), np.interp(xn, x, geometry.curvature_1pm))


def _apply(irr: RailIrregularity, sos: NDArray[np.float64], zero_phase: bool) -> RailIrregularity:
    f = signal.sosfiltfilt if zero_phase else signal.sosfilt
    return RailIrregularity(irr.chainage_m.copy(), *(np.asarray(f(sos, getattr(irr, k)), dtype=float)
                                                      for k in ("z_left_m", "z_right_m", "y_left_m", "y_right_m")))


def _per_pass_cutoff(f_c: float, order: int, zero_phase: bool, highpass: bool) -> float:
    """Per-pass cut-off so that the (cascaded) magnitude is -3 dB at f_c."""
    if not zero_phase:
        return f_c
    k = (math.sqrt(2.0) - 1.0) ** (1.0 / (2 * order))
    return f_c * k if highpass else f_c / k


def recording_car_filter(irr: RailIrregularity, cutoff_wavelength_m: float = 35.0, *, order: int = 4,
                         zero_phase: bool = True) -> RailIrregularity:
    """High-pass at ``cutoff_wavelength_m`` (seed 000 section 2.2: 35 m), Butterworth of ``order``.

    ``zero_phase=True``: forward-backward filtering, ``|H|² = [1 + (f_p/f)^(2n)]^-2`` with f_p chosen
    so that |H(1/cutoff)|² = 1/2. ``zero_phase=False``: one causal pass, ``|H|² = 1/(1 + (f_c/f)^(2n))``.
    """
    return _apply(irr, recording_car_sos(irr.dx_m, cutoff_wavelength_m, order=order, zero_phase=zero_phase),
                  zero_phase)


def recording_car_sos(dx_m: float, cutoff_wavelength_m: float = 35.0, *, order: int = 4,
                      zero_phase: bool = True) -> NDArray[np.float64]:
    """Second-order sections of :func:`recording_car_filter`'s Butterworth high-pass on a ``dx_m`` grid
    (also used by ``track.stream`` to filter a route tile by tile)."""
    f_c = 1.0 / cutoff_wavelength_m
    if not (0 < f_c < 0.5 / dx_m):
        raise ValueError(f"recording_car_filter: cutoff {cutoff_wavelength_m} m not above Nyquist {2 * dx_m} m")
    return np.asarray(signal.butter(order, _per_pass_cutoff(f_c, order, zero_phase, True), "highpass",
                                    fs=1.0 / dx_m, output="sos"), dtype=float)


def recording_car_response(f_cyc_per_m: NDArray[np.float64], cutoff_wavelength_m: float = 35.0, *,
                           order: int = 4, zero_phase: bool = True) -> FloatArray:
    """Closed-form power response |H(f)|² of :func:`recording_car_filter` (analog Butterworth)."""
    f = np.asarray(f_cyc_per_m, dtype=float)
    f_c = 1.0 / cutoff_wavelength_m
    with np.errstate(divide="ignore"):
        if zero_phase:
            fp = _per_pass_cutoff(f_c, order, True, True)
            return np.asarray(1.0 / (1.0 + (fp / f) ** (2 * order)) ** 2, dtype=float)
        return np.asarray(1.0 / (1.0 + (f_c / f) ** (2 * order)), dtype=float)


def en13848_band_filter(irr: RailIrregularity, band: str | tuple[float, float], *, order: int = 4
                        ) -> RailIrregularity:
    """Zero-phase Butterworth band-pass between the band's wavelengths (-3 dB at both edges)."""
    lam_short, lam_long = EN13848_BANDS_M[band] if isinstance(band, str) else band
    dx = irr.dx_m
    if lam_short <= 2 * dx:
        raise ValueError(f"band {band}: shortest wavelength {lam_short} m not above Nyquist {2 * dx} m")
    lo = _per_pass_cutoff(1.0 / lam_long, order, True, True)
    hi = _per_pass_cutoff(1.0 / lam_short, order, True, False)
    sos = signal.butter(order, [lo, hi], "bandpass", fs=1.0 / dx, output="sos")
    return _apply(irr, sos, True)


def en13848_band_response(f_cyc_per_m: NDArray[np.float64], band: str | tuple[float, float], *,
                          order: int = 4) -> FloatArray:
    """Power response |H(f)|² of :func:`en13848_band_filter` from the analog Butterworth prototype."""
    lam_short, lam_long = EN13848_BANDS_M[band] if isinstance(band, str) else band
    lo = _per_pass_cutoff(1.0 / lam_long, order, True, True)
    hi = _per_pass_cutoff(1.0 / lam_short, order, True, False)
    b, a = signal.butter(order, [2 * np.pi * lo, 2 * np.pi * hi], "bandpass", analog=True)
    _, h = signal.freqs(b, a, worN=2 * np.pi * np.asarray(f_cyc_per_m, dtype=float))
    return np.asarray(np.abs(h) ** 4, dtype=float)


def en13848_bands(irr: RailIrregularity, bands: tuple[str, ...] = ("D1", "D2", "D3"), *,
                  trim_m: float | None = None) -> dict[str, dict[str, float]]:
    """Standard deviation (m) per EN 13848 band of each rail signal and each component.

    ``trim_m`` (default: the band's longest wavelength) is cut from both ends to drop filter transients.
    Keys: z_left, z_right, y_left, y_right, vertical, alignment, cross_level, gauge.
    """
    out: dict[str, dict[str, float]] = {}
    for band in bands:
        f = en13848_band_filter(irr, band)
        trim = EN13848_BANDS_M[band][1] if trim_m is None else trim_m
        x = f.chainage_m
        f = f.slice(x[0] + trim, x[-1] - trim)
        if len(f) < 2:
            raise ValueError(f"en13848_bands: record too short for band {band} after trimming {trim} m")
        out[band] = {
            "z_left": float(np.std(f.z_left_m)), "z_right": float(np.std(f.z_right_m)),
            "y_left": float(np.std(f.y_left_m)), "y_right": float(np.std(f.y_right_m)),
            "vertical": float(np.std(f.vertical_m)), "alignment": float(np.std(f.alignment_m)),
            "cross_level": float(np.std(f.cross_level_m)), "gauge": float(np.std(f.gauge_m)),
        }
    return out


def extend_geometry(filtered: RailIrregularity, spec: IrregularitySpec, *, cutoff_wavelength_m: float = 35.0,
                    lambda_max_m: float = 300.0, seed: int = 0, identical_rails: bool = False) -> RailIrregularity:
    """Add the long wavelengths a recording car removed: seed 000 section 2.3's 'extended track geometry'.

    ``filtered`` is geometry high-passed by :func:`recording_car_filter` (zero phase, ``cutoff_wavelength_m``).
    A sample of ``spec`` with wavelengths up to ``lambda_max_m`` is passed through the power-complementary
    low-pass ``L = sqrt(1 - H²)`` (H the recording car's zero-phase response, applied by FFT) and added,
    so the result's PSD is ``H² G_measured + (1 - H²) G_spec``: the measured spectrum below the cut-off,
    the spectrum's above it, no dip or bump across it. ``identical_rails=True`` gives both rails the same
    long-wavelength part (no cross level or gauge beyond the cut-off), as seed 000 did, which it names
    as the cause of its under-predicted roll below 2 Hz.
    """
    dx = filtered.dx_m
    x = filtered.chainage_m
    pad = 2.0 * lambda_max_m
    band = replace(spec, lambda_min_m=cutoff_wavelength_m / 2.0, lambda_max_m=lambda_max_m)
    start = np.floor((x[0] - pad) / dx) * dx
    gen = generate_irregularity(band, (x[-1] - x[0]) + 2 * pad + dx, dx_m=dx, seed=seed, start_m=start)
    n = sp_fft.next_fast_len(len(gen), real=True)  # zero-padded; the 2 lambda_max margins absorb the wrap
    f = np.asarray(np.fft.rfftfreq(n, dx), dtype=np.float64)
    h = np.sqrt(recording_car_response(f, cutoff_wavelength_m))  # zero-phase amplitude = |H_single|²
    low = np.sqrt(np.clip(1.0 - h**2, 0.0, 1.0))
    i0 = int(round((x[0] - start) / dx))

    def lp(v: FloatArray) -> FloatArray:
        return np.asarray(sp_fft.irfft(sp_fft.rfft(v, n) * low, n)[i0:i0 + len(x)], dtype=float)

    v, a = lp(gen.vertical_m), lp(gen.alignment_m)
    c = np.zeros(len(x)) if identical_rails else lp(gen.cross_level_m)
    g = np.zeros(len(x)) if identical_rails else lp(gen.gauge_m)
    return RailIrregularity(x.copy(), filtered.z_left_m + v + c / 2, filtered.z_right_m + v - c / 2,
                            filtered.y_left_m + a + g / 2, filtered.y_right_m + a - g / 2)
