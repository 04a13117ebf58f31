"""Checked on data whose effect was withheld from the fit.

Parameters are fitted on one part of the measured run (by default the first half of its chainage);
the shrink is then measured on the other part and on every ``--check`` recording (other runs, other
speeds), each re-simulated with the fitted parameters over its own recorded speed profile. A candidate
whose fitted shrink does not carry over is reported as overfitted.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .align import Alignment, find_offset
from .backend import Backend
from .fit import CoherentLines, LineObjective, apply_sensor_edits
from .recording import Recording
from .shrink import gap_measures, reduction

SENSOR_KEYS = ("sensor_highpass", "sensor_noise", "sensor_misalignment")


def split_mask(rec: Recording, fit_fraction: float = 0.5) -> np.ndarray:
    """True on the first ``fit_fraction`` of the chainage covered (the fitting part)."""
    x = rec.chainage_m
    return x <= x[0] + fit_fraction * (x[-1] - x[0])


def simulate_edits(backend: Backend, edits: dict, rec: Recording, x0_m: float) -> Recording:
    model = {k: v for k, v in edits.items() if k not in SENSOR_KEYS}
    sim = backend.simulate(model, rec.t_s, rec.speed_mps, x0_m)
    return apply_sensor_edits(sim, {k: v for k, v in edits.items() if k in SENSOR_KEYS})


@dataclass
class CheckRun:
    """A --check recording with its own aligned baseline simulation."""

    rec: Recording
    x0_m: float
    base: Recording
    alignment: Alignment
    before: dict = field(default_factory=dict)


def prepare_check(backend: Backend, rec: Recording, max_lag_m: float = 100.0) -> CheckRun:
    x0 = float(rec.chainage_m[0])
    base = backend.simulate({}, rec.t_s, rec.speed_mps, x0)
    rec = rec.only(base.acc)  # positions the user's scenario does not simulate are left out (as in diagnose())
    al = find_offset(rec, base, max_lag_m)
    if abs(al.offset_m) > 0.5:
        x0 = x0 + al.offset_m
        base = backend.simulate({}, rec.t_s, rec.speed_mps, x0)
    return CheckRun(rec, x0, base, al, gap_measures(rec, base))


def held_out(backend: Backend, edits: dict, meas: Recording, base: Recording, holdout_mask: np.ndarray,
             sim_full: Recording, fit_reduction: float, checks: list[CheckRun],
             lines_wheel_radius_m: float | None = None) -> dict:
    """Shrink of ``edits`` on the held-out part of the main run and on every check run.

    Overfitted: the fit's shrink does not carry over (held-out mean under 30 % of it, or negative on some
    part), judged on the measure the fit was credited with. For a wheel defect credited with the
    wheel-order line distance (``lines_wheel_radius_m`` given: ``diagnose.line_credit``) that is, on each
    part, the larger of the band-level and the line-distance shrink (:meth:`fit.LineObjective.on`, the
    part's own baseline; a part with no line the model lacks counts its band shrink): a polygon is one
    line in one of ~25 bands, its band shrink is ~0 wherever it is fitted. The line shrink is the larger of
    the power table's and the coherent residual's (:class:`fit.CoherentLines`) where each sees a line."""
    before = gap_measures(meas, base, holdout_mask)
    after = gap_measures(meas, sim_full, holdout_mask)
    parts: list[dict] = [{"part": "main run, held-out chainage", "speed_mps": float(meas.speed_mps[holdout_mask].mean()),
              "before": before, "after": after, "reduction": reduction(before, after)}]
    runs = [(meas, base, sim_full, holdout_mask)]
    for c in checks:
        s = simulate_edits(backend, edits, c.rec, c.x0_m)
        a = gap_measures(c.rec, s)
        parts.append({"part": f"check {c.rec.name}", "speed_mps": c.rec.mean_speed_mps, "before": c.before,
                      "after": a, "reduction": reduction(c.before, a)})
        runs.append((c.rec, c.base, s, np.ones(len(c.rec.t_s), bool)))
    red = [p["reduction"]["band_db"] for p in parts]
    out: dict = {"parts": parts, "mean_reduction_band_db": float(np.mean(red))}
    if lines_wheel_radius_m is not None:
        for p, (m, b, s, mask) in zip(parts, runs, strict=True):
            seen = [o for o in (LineObjective.on(m, b, mask, lines_wheel_radius_m),
                                CoherentLines.on(m, b, mask, lines_wheel_radius_m)) if o.seen]
            p["reduction"]["lines"] = max(o.reduction(s) for o in seen) if seen else None
        red = [r if p["reduction"]["lines"] is None else max(r, p["reduction"]["lines"]) for r, p in zip(red, parts, strict=True)]
        out["mean_reduction_credited"] = float(np.mean(red))
    mean_red = float(np.mean(red))
    out["overfitted"] = bool(fit_reduction > 0.1 and (mean_red < 0.3 * fit_reduction or min(red) < 0.0))
    return out
