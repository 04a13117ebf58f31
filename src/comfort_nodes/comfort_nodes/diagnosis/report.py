"""The report: ``OUT/gap.json`` (schema ``comfort-gap/1``, below) and ``OUT/report.html`` (self-contained,
figures embedded as PNG data URIs): the verdict paragraph first, then the evidence figures (spectra
overlays, heat map, chainage map, speed-signature plot), the candidate table with before/after
figures, and the held-out check.

gap.json, schema ``comfort-gap/1``:
- ``schema``, ``created_utc``, ``backend`` (simulator driven), ``measured`` {name, duration_s, fs_hz,
  mean_speed_mps, positions, unsimulated (recorded positions the scenario does not simulate, left out)};
- ``verdict`` (the paragraph), ``identified`` (effect keys named, best first);
- ``alignment`` {offset_m (add to the measured chainage), peak_correlation, sharpness, quality};
- ``gap``: ``measures_before`` {band_db, rms_rel_err, nmv_diff, cc_corr}; ``bands`` {fc_hz,
  wavelength_m, level_db[position][axis][band] (dB, measured - simulated), share[position][axis][band]
  (signed share of the weighted mean-square difference), weighted_rms_*}; ``sections`` {section_m,
  start_m, cc_meas_mps2 / cc_sim_mps2 [position][axis][section]}; ``events`` {n_measured, n_simulated,
  n_matched, unmatched[...]};
- ``ranking``: every candidate's key, most likely first (the named effects, then the second place: the
  family's alternative, the pair tried, or the conditional order given the best; see ``Diagnosis.ranking``);
- ``candidates``: list in that ranking of {rank, key, title, kind, score, signature_score, evidence_for,
  evidence_against, params (SI units), fit_distance_before_db, fit_distance_after_db, fit_reduction,
  measures_after {…, reduction {…}}, held_out {parts [{part, speed_mps, before, after, reduction {…, lines}}],
  mean_reduction_band_db, mean_reduction_credited, overfitted}} (``lines`` and ``mean_reduction_credited``
  only for a wheel defect credited with the wheel-order line distance: the overfit test is on that measure);
- ``combination``: the same fields for the best pair when it is named, or null;
- ``pair_rule``: the evidence for naming the best pair tried (empty when none was tried): {second,
  fit_shrink, held_out [{part, best_db, pair_db, shrink}], held_out_min_shrink, scale_change (|log| of the
  fitted scale, null when the effect is not a rescaling), fit_ok, held_out_ok, beyond_tolerance, named};
- ``speed_signature`` {points [{speed_mps, f_hz, excess_db, wavelength_m}], tracks [{points, class}]};
- ``checks`` [{name, mean_speed_mps, alignment, measures_before}]; ``figures`` {name: file}.
"""

from __future__ import annotations

import base64
import html
import json
import time
from pathlib import Path

import numpy as np

from .diagnose import CandidateResult, Diagnosis
from .localise import chainage_figure, heatmap_figure, spectra, spectra_figure
from .recording import AXES, FRAME_POSITIONS
from .signatures import speed_signature_figure

SCHEMA = "comfort-gap/1"


def _fmt_params(p: dict) -> str:
    out = []
    for k, v in p.items():
        if isinstance(v, dict):
            out.append(f"{k}: {{{_fmt_params(v)}}}")
        elif isinstance(v, float):
            out.append(f"{k}={v:.4g}")
        else:
            out.append(f"{k}={v}")
    return ", ".join(out)


def where_text(d: Diagnosis) -> str:
    """Where the gap lies: the car-body floor position/axis whose weighted RMS differs most, and the bands
    (over all positions, bogie frames too, and axes) with the largest level difference."""
    g = d.bands
    floor = [p for p in g.level_db if p not in FRAME_POSITIONS] or list(g.level_db)  # comfort: the car-body floor
    pos, k = max(((p, k) for p in floor for k in range(3)),
                 key=lambda pk: abs(g.weighted_rms_sim[pk[0]][pk[1]] / max(g.weighted_rms_meas[pk[0]][pk[1]], 1e-12) - 1))
    rm, rs = g.weighted_rms_meas[pos][k], g.weighted_rms_sim[pos][k]
    lev = np.mean([np.abs(g.level_db[p]) for p in g.level_db], axis=0)  # (nb, 3)
    b, a = np.unravel_index(np.argsort(-lev, axis=None)[:3], lev.shape)
    bands = ", ".join(f"{g.fc_hz[i]:.3g} Hz on {AXES[j]} ({np.mean([g.level_db[p][i, j] for p in g.level_db]):+.1f} dB, "
                      f"λ = {g.wavelength_m[i]:.3g} m)" for i, j in zip(b, a, strict=True))
    i = int(np.argmax(np.abs(g.share[pos][:, k])))
    return (f"The weighted RMS differs most on axis {AXES[k]} at {pos}: measured {rm:.3f} m/s², simulated {rs:.3f} m/s² "
            f"({100 * (rs / rm - 1):+.0f} %), and the {g.fc_hz[i]:.3g} Hz band carries {100 * abs(g.share[pos][i, k]):.0f} % "
            f"of that weighted mean-square difference; the bands that differ most (mean over positions) are {bands}.")


def verdict(d: Diagnosis) -> str:
    parts = [where_text(d)]
    if not d.candidates or d.candidates[0].score < 0.02:
        parts.append("No candidate in the library explains the gap: none both reproduces its signature and "
                     "shrinks the spectra when simulated.")
        leads = [r for r in _ranked(d)[:2] if r.score > 0]
        if leads:
            parts.append("Weak leads, most likely first (changes beyond the model's parameter tolerance before "
                         "recalibrations within it): " + ", ".join(f"{r.title} ({_fmt_params(r.params)})" for r in leads) + ".")
        return " ".join(parts)
    best = d.candidates[0]
    measure = "wheel-order line" if "mean_reduction_credited" in (best.held_out or {}) else "band-level"
    parts.append(f"Most likely cause: {best.title} ({_fmt_params(best.params)}); simulated with it, the {measure} "
                 f"distance where fitted falls by {100 * best.fit_reduction:.0f} %" + _held(best) + ".")
    if d.combination is not None:
        c = d.combination
        second = c.key.split("+")[1]
        parts.append(f"A second effect is present: {c.title.split(' + ')[1]} ({_fmt_params(c.params[second])}); both "
                     f"together reduce the distance by {100 * c.fit_reduction:.0f} %" + _held(c) + ".")
    elif d.pair is not None and d.pair_rule:
        pr = d.pair_rule
        why = []
        if not pr.get("held_out_ok"):
            why.append("its shrink does not carry over to every held-out part")
        if not pr.get("beyond_tolerance"):
            why.append(f"its fitted change ({100 * float(np.expm1(pr.get('scale_change') or 0.0)):.0f} %) is within "
                       "the model's parameter uncertainty")
        parts.append(f"Next candidate: {d.pair.title.split(' + ')[1]}; not named as a second effect: "
                     + ("; ".join(why) or "it does not shrink the remaining distance enough") + ".")
    caution = _payload_like(d)
    if caution:
        parts.append(caution)
    retune = _retune_as_payload(d)
    if retune:
        parts.append(retune)
    runner = _ranked(d)[1] if len(d.candidates) > 1 else None
    told = d.pair.key.split("+")[1] if d.pair is not None and d.pair_rule else None
    if d.combination is None and runner is not None and runner.key != told:
        reason = (" (the other reading of the same rigid-mode gap: a car-body mass M acts as a secondary suspension "
                  "with k and c both scaled by 1/M)") if runner.key == d.alternative else ""
        parts.append(f"Ranked second: {runner.title} (score {runner.score:.2f} against {best.score:.2f}){reason}.")
    if d.alignment.quality != "good":
        parts.append(f"Caution: the alignment is {d.alignment.quality} (peak correlation {d.alignment.peak_correlation:.2f}).")
    if d.unsimulated:
        parts.append("Recorded but not in the user's scenario, so left out: " + ", ".join(f"/imu/{p}" for p in d.unsimulated)
                     + " (add them to its sensor positions to use them).")
    return " ".join(parts)


def _payload_like(d: Diagnosis) -> str:
    """A caution when a named suspension change is payload-like (``diagnose.rigid_family``: k and c scaled
    alike are, for the car body's rigid modes, exactly a car-body mass M_eq = 1/sqrt(k·c)): which evidence
    ordered the two, and that it is weak (the bending frequency is known to the model to ±15 %; the blind
    benchmark's largest confusion, payload read as suspension)."""
    if d.combination is not None and d.combination.key.endswith("+suspension"):
        fam = (d.family or {}).get("stage2") or {}
    elif d.candidates and d.candidates[0].key == "suspension":
        fam = (d.family or {}).get("stage1") or {}
    else:
        return ""
    if fam.get("equivalent", 0.0) < 0.5:
        return ""
    bend, pred = fam.get("bend", float("nan")), fam.get("predicted", float("nan"))
    why = (f"the car body's bending peak moved {bend:+.3f} (log) where that payload predicts {pred:+.3f}"
           if np.isfinite(bend) else "no bending mode in the model to tell them apart")
    return (f"The suspension change is payload-like (k and c scaled alike act on the rigid modes as a car body "
            f"x{fam.get('mass_eq', float('nan')):.2f} heavier): {why}, so the suspension is ranked before the "
            f"payload (weight of payload {fam.get('w_payload', 0.0):.2f}), but that evidence is weak: check the load "
            "before retuning the suspension.")


def _retune_as_payload(d: Diagnosis) -> str:
    """Why the payload is ranked second behind a suspension where the fit retuned the model's own bending
    mode down (:attr:`Diagnosis.retune_as_payload`): a car-body mass lowers the first bending frequency
    f = (4.730/L)²·sqrt(EI/mu) as sqrt(1/M), a suspension change does not."""
    u = d.retune_as_payload
    if u is None or d.mode_hz is None:
        return ""
    f = float(u["params"].get("f_hz", d.mode_hz))
    return (f"The model's own first bending mode fits at {f:.2f} Hz instead of {d.mode_hz:.2f} Hz "
            f"({100 * (f / d.mode_hz - 1):+.0f} %): a suspension change leaves the bending mode in place, a car "
            f"body x{(d.mode_hz / f) ** 2:.2f} heavier lowers it so (f ∝ 1/sqrt(M)), so the payload is ranked "
            "second in that retune's place: check the load (and the model's bending frequency, known to about "
            "±15 %).")


def _ranked(d: Diagnosis) -> list[CandidateResult]:
    """The candidates in the diagnosis's ranking (:attr:`Diagnosis.ranking`: the named effects, the family's
    alternative or the pair tried second, then the conditional order), the order the benchmark scores."""
    order = {k: i for i, k in enumerate(d.ranking)}
    return sorted(d.candidates, key=lambda r: order.get(r.key, len(order)))


def _held(r: CandidateResult) -> str:
    h = r.held_out
    if not h:
        return ""
    if "mean_reduction_credited" in h:  # a wheel defect credited with the wheel-order lines (holdout.held_out)
        s = (f" and by {100 * h['mean_reduction_credited']:.0f} % on the data not used for fitting (band levels: "
             f"{100 * h['mean_reduction_band_db']:.0f} %)")
    else:
        s = f" and by {100 * h['mean_reduction_band_db']:.0f} % on the data not used for fitting"
    return s + (" (overfitted: the shrink does not carry over)" if h.get("overfitted") else "")


def _cand_dict(r: CandidateResult, rank: int) -> dict:
    d = r.to_dict()
    d["rank"] = rank
    return json.loads(json.dumps(d, default=_json_default))


def _json_default(o):  # noqa: ANN001, ANN202
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def write_report(d: Diagnosis, out: str | Path) -> dict:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figs = {}
    best = d.combination or (d.candidates[0] if d.candidates else None)
    sims = {"simulated (as given)": spectra(d.baseline)}
    if best is not None and best.sim is not None:
        sims[f"with {best.key}"] = spectra(best.sim)
    figs["spectra"] = spectra_figure(spectra(d.measured), sims, str(out / "spectra.png"))
    figs["heatmap"] = heatmap_figure(d.bands, str(out / "heatmap.png"))
    figs["chainage"] = chainage_figure(d.sections, str(out / "chainage.png"))
    figs["speed_signature"] = speed_signature_figure(d.speed_signature, float(_wheel_r(d)), str(out / "speed_signature.png"))
    text = verdict(d)
    doc = {
        "schema": SCHEMA,
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "backend": d.backend_name,
        "n_simulations": d.n_sims,
        "measured": {"name": d.measured.name, "duration_s": float(d.measured.t_s[-1] - d.measured.t_s[0]),
                     "fs_hz": d.measured.fs_hz, "mean_speed_mps": d.measured.mean_speed_mps,
                     "positions": d.measured.positions, "unsimulated": list(d.unsimulated)},
        "verdict": text,
        "identified": d.identified,
        "alignment": d.alignment.to_dict(),
        "gap": {"measures_before": d.measures_before, "bands": d.bands.to_dict(), "sections": d.sections.to_dict(),
                "events": d.events.to_dict()},
        "ranking": d.ranking,
        "candidates": [_cand_dict(r, i + 1) for i, r in enumerate(_ranked(d))],
        "combination": _cand_dict(d.combination, 0) if d.combination else None,
        "pair_rule": d.pair_rule,
        "speed_signature": d.speed_signature,
        "checks": [{"name": c.rec.name, "mean_speed_mps": c.rec.mean_speed_mps, "alignment": c.alignment.to_dict(),
                    "measures_before": c.before} for c in d.checks],
        "figures": {k: Path(v).name for k, v in figs.items()},
    }
    doc = json.loads(json.dumps(doc, default=_json_default))
    (out / "gap.json").write_text(json.dumps(doc, indent=1))
    (out / "report.html").write_text(_html(doc, figs))
    return doc


def _wheel_r(d: Diagnosis) -> float:
    return float(d.wheel_radius_m)


def _img(path: str) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode()
    return f'<img src="data:image/png;base64,{data}" style="max-width:100%">'


def _html(doc: dict, figs: dict) -> str:
    e = html.escape
    rows = []
    for c in [*( [doc["combination"]] if doc["combination"] else []), *doc["candidates"]]:
        ma = c.get("measures_after") or {}
        red = ma.get("reduction", {})
        ho = c.get("held_out") or {}
        rows.append(
            "<tr>" + "".join(f"<td>{x}</td>" for x in (
                c["rank"] or "pair", e(c["key"]), e(c["kind"]), f"{c['score']:.3f}", f"{c['signature_score']:.2f}",
                e(_fmt_params(c["params"])), f"{c['fit_distance_before_db']:.2f} → {c['fit_distance_after_db']:.2f}",
                f"{100 * c['fit_reduction']:.0f} %",
                f"{100 * red['rms_rel_err']:.0f} % / {100 * red['nmv_diff']:.0f} % / {red['cc_corr']:+.2f}" if red else "",
                (f"{100 * ho['mean_reduction_band_db']:.0f} %"
                 + (f" (lines: {100 * ho['mean_reduction_credited']:.0f} %)" if "mean_reduction_credited" in ho else "")
                 + (" <b>overfitted</b>" if ho.get("overfitted") else ""))
                if ho else "",
                "<br>".join("+ " + e(s) for s in c["evidence_for"]) + "<br>" + "<br>".join("− " + e(s) for s in c["evidence_against"]),
            )) + "</tr>")
    held = []
    for c in [*( [doc["combination"]] if doc["combination"] else []), *doc["candidates"][:3]]:
        for p in (c.get("held_out") or {}).get("parts", []):
            held.append(f"<tr><td>{e(c['key'])}</td><td>{e(p['part'])}</td><td>{p['speed_mps']:.1f}</td>"
                        f"<td>{p['before']['band_db']:.2f} → {p['after']['band_db']:.2f}</td>"
                        f"<td>{p['before']['rms_rel_err']:.3f} → {p['after']['rms_rel_err']:.3f}</td>"
                        f"<td>{p['before']['nmv_diff']:.3f} → {p['after']['nmv_diff']:.3f}</td>"
                        f"<td>{p['before']['cc_corr']:.2f} → {p['after']['cc_corr']:.2f}</td></tr>")
    mb = doc["gap"]["measures_before"]
    al = doc["alignment"]
    return f"""<!doctype html><html><head><meta charset="utf-8"><title>comfort-gap report</title>
<style>body{{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}} table{{border-collapse:collapse;font-size:12px}}
td,th{{border:1px solid #ccc;padding:3px 5px;vertical-align:top}} .verdict{{background:#f4f6fa;padding:1em;border-left:4px solid #35a}}</style>
</head><body><h1>Sim-to-real gap: {e(doc['measured']['name'])}</h1>
<p class="verdict">{e(doc['verdict'])}</p>
<p>Backend: {e(doc['backend'])} ({doc['n_simulations']} simulations). Alignment: offset {al['offset_m']:+.2f} m, peak correlation
{al['peak_correlation']:.2f}, sharpness {al['sharpness']:.2f} ({e(al['quality'])}). Gap before: band-level distance
{mb['band_db']:.2f} dB (0.5-80 Hz), weighted-RMS relative error {mb['rms_rel_err']:.3f}, N_MV difference {mb['nmv_diff']:.3f},
C_Cz correlation {mb['cc_corr']:.2f}. Events: {doc['gap']['events']['n_measured']} measured, {doc['gap']['events']['n_simulated']}
simulated, {doc['gap']['events']['n_matched']} matched.</p>
<h2>Evidence</h2><h3>Spectra</h3>{_img(figs['spectra'])}<h3>Band × position × axis</h3>{_img(figs['heatmap'])}
<h3>Chainage map</h3>{_img(figs['chainage'])}<h3>Speed signature</h3>{_img(figs['speed_signature'])}
<h2>Candidates</h2><table><tr><th>rank</th><th>effect</th><th>kind</th><th>score</th><th>signature</th><th>fitted parameters</th>
<th>fit distance (dB)</th><th>shrink (fit)</th><th>shrink rms err / N_MV diff / C_C corr gain</th><th>held-out shrink</th><th>evidence</th></tr>
{''.join(rows)}</table>
<h2>Held-out check</h2><table><tr><th>effect</th><th>part</th><th>speed (m/s)</th><th>band dB</th><th>rms rel. err</th>
<th>N_MV diff</th><th>C_Cz corr</th></tr>{''.join(held)}</table>
<p>Schema {e(doc['schema'])}; machine-readable results in gap.json.</p></body></html>"""
