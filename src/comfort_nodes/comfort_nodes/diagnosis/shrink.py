"""How far the gap shrinks: several measures of the distance between a measured and a simulated run,
before and after a candidate is added.

- band_db: RMS over one-third-octave bands 0.5-80 Hz, positions and the three axes of the level
  difference (dB);
- rms_rel_err: mean over the car-body floor positions (not the bogie frames) and axes of |a_w,sim / a_w,meas - 1| (EN 12299 weighting: Wd x, y; Wb z);
- nmv_diff: mean over positions of |N_MV,sim - N_MV,meas| (EN 12299 standard method);
- cc_corr: mean over positions of the correlation of the C_Cz series (5 s RMS, 1 s hop).
"""

from __future__ import annotations

import numpy as np

from .localise import band_distance_db, cc_series, nmv, spectra, weighted
from .recording import FRAME_POSITIONS, Recording

MEASURES = ("band_db", "rms_rel_err", "nmv_diff", "cc_corr")


def gap_measures(meas: Recording, sim: Recording, mask: np.ndarray | None = None) -> dict[str, float]:
    if mask is not None:
        meas, sim = meas.select(mask), sim.select(mask)
    wm, ws = weighted(meas), weighted(sim)
    fs = meas.fs_hz
    pos = [p for p in meas.positions if p in sim.acc]
    pos = [p for p in pos if p not in FRAME_POSITIONS] or pos  # comfort is read on the car-body floor
    rel, dn, cor = [], [], []
    for p in pos:
        rm, rs = np.sqrt(np.mean(wm[p] ** 2, axis=0)), np.sqrt(np.mean(ws[p] ** 2, axis=0))
        rel.extend(np.abs(rs / np.maximum(rm, 1e-12) - 1))
        dn.append(abs(nmv(ws[p], fs) - nmv(wm[p], fs)))
        cm, cs = cc_series(wm[p], fs)[:, 2], cc_series(ws[p], fs)[:, 2]
        cor.append(float(np.corrcoef(cm, cs)[0, 1]) if len(cm) > 2 and cm.std() > 0 and cs.std() > 0 else 0.0)
    return {"band_db": band_distance_db(spectra(meas), spectra(sim)), "rms_rel_err": float(np.mean(rel)),
            "nmv_diff": float(np.mean(dn)), "cc_corr": float(np.mean(cor))}


def reduction(before: dict[str, float], after: dict[str, float]) -> dict[str, float]:
    """Fractional reduction of each distance (1 = gap closed; negative = worse); for cc_corr the
    gain in correlation."""
    out = {}
    for k in ("band_db", "rms_rel_err", "nmv_diff"):
        out[k] = float(1 - after[k] / before[k]) if before[k] > 1e-12 else 0.0
    out["cc_corr"] = float(after["cc_corr"] - before["cc_corr"])
    return out
