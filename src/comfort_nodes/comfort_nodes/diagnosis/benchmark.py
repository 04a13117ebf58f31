"""Blind benchmark of the gap diagnosis.

Each case: a 'measured' run comes from a model with one or two effects switched on that the
diagnosis is not told about (random parameter values), plus model-form noise (every vehicle parameter
perturbed by up to ±15 %, a different sensor noise density, a sinusoidal speed variation, an unknown
chainage offset); the 'user's scenario' is the nominal model. The diagnosis runs blind against the
user's scenario and is scored on top-1 / top-2 identification, parameter error and held-out shrink
(on the held-out half of the run and on a check run at another speed).

Definitions: top-1 hit = the first-ranked candidate is one of the hidden effects; top-2 hit = every
hidden effect is among the first two (a two-effect case needs both); named exactly = the set of effects
the diagnosis names (the best, plus the second when the pair rule accepts it) equals the hidden set.

The model is the reduced-order reference model of :mod:`surrogate` for both truth and user scenario
(the lead's demo and independent-model checks swap in other models through the backend protocol).
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from . import surrogate as sg
from .backend import SurrogateBackend
from .candidates import KEYS
from .diagnose import Diagnosis, diagnose
from .fit import Objective
from .holdout import split_mask
from .shrink import gap_measures

EFFECTS = KEYS
SEPARABLE = 0.10  # an effect that removes < 10 % of the distance left by the other one is buried in model-form noise


@dataclass
class Case:
    index: int
    hidden: dict  # effect key -> true parameters
    truth: sg.SurrogateScenario
    user: sg.SurrogateScenario
    speed_mps: float
    check_speed_mps: float
    offset_m: float
    duration_s: float


@dataclass
class CaseResult:
    case: Case
    ranking: list[str]
    identified: list[str]
    top1: bool
    top2: bool
    param_error: dict
    held_out_reduction: float  # raw: 1 - after/before of the band-level distance, held-out parts
    held_out_attributable: float  # share of the effect-attributable gap (before - oracle floor) closed
    fit_reduction: float
    offset_error_m: float
    seconds: float
    n_sims: int
    signature_ranking: list[str] = field(default_factory=list)  # baseline ranker: signature scores alone
    # two-effect cases: share of the remaining band-level distance that effect k, added with its true
    # parameters to the user's model that already has the other effect, removes (oracle; model-form noise stays)
    separability: dict = field(default_factory=dict)
    pair_tried: list[str] = field(default_factory=list)  # the best pair tried ([] if none passed the fit stage)
    pair_rule: dict = field(default_factory=dict)  # Diagnosis.pair_rule
    param_error_stage1: dict = field(default_factory=dict)  # the same read on the unconditional (first-stage) fits
    # every case: share of the user model's band-level distance (fitting part) the hidden effect(s) with their
    # true parameters remove (single effect: (D_user - D_true) / D_user; two effects: ``separability``);
    # reported per case to tell an effect the data hardly show from a ranking error, never used in scoring
    oracle_share: dict = field(default_factory=dict)
    diagnosis: Diagnosis | None = field(default=None, repr=False)
    # the diagnosis without recordings and simulations (Diagnosis.slim): the ranking rules can be re-read on it
    slim: Diagnosis | None = field(default=None, repr=False)

    @property
    def named_exactly(self) -> bool:
        """The named set equals the hidden set (no effect missed, none spurious)."""
        return set(self.identified) == set(self.case.hidden)

    @property
    def named_exactly_fit_only(self) -> bool:
        """The same under the earlier pair rule (fitting-part shrink > 15 % alone), for comparison."""
        named = self.pair_tried or self.identified[:1]
        return set(named) == set(self.case.hidden)


def _hidden(rng: np.random.Generator, key: str, truth: sg.SurrogateScenario, user: sg.SurrogateScenario) -> dict:
    e = truth.effects
    r0 = truth.vehicle.wheel_radius_m
    if key == "long_wavelength":
        user.effects.geometry_filter_m = 35.0
        return {"cutoff_m": 35.0, "level": 1.0}
    if key == "flexible_modes":
        user.effects.flexible = False
        f, z = float(rng.uniform(8.5, 14.0)), float(rng.uniform(0.012, 0.04))
        e.f_bend_hz, e.zeta_bend = f, z
        return {"f_hz": f, "zeta": z}
    if key == "wheel_polygon":
        w = int(rng.integers(0, 4))
        order = int(rng.integers(1, 9))
        a = float(rng.uniform(0.05e-3, 0.3e-3))
        e.polygons = [{"wheelset": w, "order": order, "amplitude_m": a, "phase": float(rng.uniform(0, 6.28))}]
        return {"wheelset": w, "order": order, "amplitude_m": a}
    if key == "wheel_flat":
        w = int(rng.integers(0, 4))
        d = float(rng.uniform(1.5e-3, 3.0e-3))
        e.flats = [{"wheelset": w, "depth_m": d, "length_m": float(np.sqrt(8 * r0 * d)), "phase": float(rng.uniform(0, 6.28))}]
        return {"wheelset": w, "depth_m": d}
    if key == "suspension":
        k = float(rng.choice([rng.uniform(0.4, 0.6), rng.uniform(1.7, 2.4)]))
        c = float(rng.choice([1.0, rng.uniform(0.35, 0.5), rng.uniform(2.0, 3.0)]))
        e.k2_scale, e.c2_scale = k, c
        return {"k_scale": k, "c_scale": c}
    if key == "payload":
        m = float(rng.uniform(1.3, 1.7))
        e.payload_scale = m
        return {"mass_scale": m}
    if key == "conicity":
        s = float(rng.choice([rng.uniform(0.3, 0.5), rng.uniform(2.0, 3.0)]))
        e.conicity_scale = s
        return {"scale": s}
    if key == "track_stiffness":
        s = float(rng.uniform(0.15, 0.35))  # a stiffer track is not observable at the car body (see notes)
        e.kt_scale = s
        return {"scale": s}
    if key == "sensor_highpass":
        fc = float(rng.uniform(0.5, 2.0))
        e.piezo_hz = fc
        return {"fc_hz": fc}
    if key == "sensor_noise":
        d = float(rng.uniform(0.004, 0.02))
        e.noise_mps2_rthz = d
        return {"density_mps2_rthz": d}
    if key == "sensor_misalignment":
        a = float(np.radians(rng.uniform(2.0, 6.0)) * rng.choice([-1, 1]))
        e.misalign_rad = a
        return {"roll_rad": a}
    raise KeyError(key)


def make_case(index: int, seed: int, n_effects: int | None = None, duration_s: float = 40.0,
              effects: tuple[str, ...] = EFFECTS, frame_sensors: bool = True) -> Case:
    """Case ``index`` of seed ``seed``. The recording car has the five car-body floor IMUs and, with
    ``frame_sensors``, one on each bogie frame (as a test vehicle carries them; the same draws either way)."""
    rng = np.random.default_rng([seed, index])
    user = sg.SurrogateScenario(track_seed=int(rng.integers(1, 10**6)), route_length_m=5200.0,
                                frame_sensors=frame_sensors)
    truth = user.copy()
    for name in sg.PERTURBABLE:
        setattr(truth.vehicle, name, getattr(truth.vehicle, name) * float(rng.uniform(0.85, 1.15)))
    truth.base_noise_mps2_rthz = user.base_noise_mps2_rthz * float(rng.uniform(0.8, 1.25))
    n = n_effects if n_effects is not None else (2 if rng.random() < 0.25 else 1)
    keys = list(rng.choice(effects, size=n, replace=False))
    hidden = {k: _hidden(rng, k, truth, user) for k in keys}
    v = float(rng.uniform(22.0, 40.0))
    vc = v * float(rng.choice([rng.uniform(0.7, 0.8), rng.uniform(1.15, 1.25)]))
    vc = min(vc, 44.0)
    return Case(index, hidden, truth, user, v, vc, float(rng.uniform(-30, 30)), duration_s)


def _run(scn: sg.SurrogateScenario, v0: float, x_true0: float, offset_m: float, duration_s: float, seed: int,
         name: str):
    t = np.arange(0, duration_s, 1 / scn.fs_hz)
    rng = np.random.default_rng(seed)
    v = v0 * (1 + 0.04 * np.sin(2 * np.pi * t / float(rng.uniform(25, 60)) + float(rng.uniform(0, 6.28))))
    rec = sg.simulate(scn, t, v, x_true0, noise_seed=seed, name=name)
    # the recording's odometry: speed with a little noise, chainage offset by an unknown amount
    rec.speed_mps = v + rng.normal(0, 0.02, len(v))
    rec.chainage_m = rec.chainage_m - offset_m
    return rec


def run_case(case: Case, seed: int, keep: bool = False) -> CaseResult:
    t0 = time.perf_counter()
    meas = _run(case.truth, case.speed_mps, 400.0, case.offset_m, case.duration_s, seed * 1000 + case.index, "measured")
    check = _run(case.truth, case.check_speed_mps, 2600.0, case.offset_m, case.duration_s,
                 seed * 1000 + case.index + 500, "check")
    backend = SurrogateBackend(case.user)
    d = diagnose(meas, backend, [check])
    rank = d.ranking
    hidden = set(case.hidden)
    top1 = bool(rank and rank[0] in hidden)
    top2 = hidden <= set(rank[:2])
    perr, perr1 = {}, {}
    fit_red, held = 0.0, float("nan")
    for c in d.candidates:
        if c.key in hidden:
            perr1[c.key] = param_error(c.key, case.hidden[c.key], c.params)
            perr[c.key] = param_error(c.key, case.hidden[c.key], reported_params(d, c.key, len(hidden)))
    best = d.combination if (d.combination and len(hidden) == 2) else (d.candidates[0] if d.candidates else None)
    attributable = float("nan")
    if best is not None and top1 and best.held_out:
        fit_red = best.fit_reduction
        held = best.held_out.get("mean_reduction_band_db", float("nan"))
        attributable = _attributable(case, d, best)
    sep = separability(case, d) if len(hidden) == 2 else {}
    share = sep or oracle_share(case, d)
    return CaseResult(case, rank, d.identified, top1, top2, perr, held, attributable, fit_red,
                      abs(d.alignment.offset_m - case.offset_m), time.perf_counter() - t0, d.n_sims,
                      [c.key for c in sorted(d.candidates, key=lambda c: -c.signature_score)],
                      diagnosis=d if keep else None, separability=sep,
                      pair_tried=d.pair.key.split("+") if d.pair is not None and d.identified else [],
                      pair_rule=d.pair_rule, param_error_stage1=perr1, oracle_share=share, slim=d.slim())


def reported_params(d: Diagnosis, key: str, n_hidden: int) -> dict:
    """The fitted parameters the diagnosis reports for ``key``: the first-ranked effect's own fit; in a
    two-effect case any other effect's *conditional* fit, given the first-ranked one (the greedy stage
    that ranked it second: ``Diagnosis.runner_up``, the pair's second member), when it was refitted there;
    else its unconditional (first-stage) fit. (Session 5 read the unconditional fit for every effect: a
    conicity x2.14 behind sensor noise, named second, was scored on its fit *without* the noise: 87 %.)"""
    first = d.candidates[0].key if d.candidates else None
    if n_hidden == 2 and key != first:
        for u in d.runner_up:
            if u["key"] == key and u.get("fitted") and u.get("params"):
                return u["params"]
    return next((c.params for c in d.candidates if c.key == key), {})


def _effect_off(oracle: sg.SurrogateScenario, key: str, user: sg.SurrogateScenario) -> None:
    """Switch one hidden effect back to what the user's scenario has."""
    e, u = oracle.effects, user.effects
    attrs = {"long_wavelength": ("geometry_filter_m",), "flexible_modes": ("flexible", "f_bend_hz", "zeta_bend"),
             "wheel_polygon": ("polygons",), "wheel_flat": ("flats",), "suspension": ("k2_scale", "c2_scale"),
             "payload": ("payload_scale",), "conicity": ("conicity_scale",), "track_stiffness": ("kt_scale",),
             "sensor_highpass": ("piezo_hz",), "sensor_noise": ("noise_mps2_rthz",),
             "sensor_misalignment": ("misalign_rad",)}[key]
    for a in attrs:
        setattr(e, a, copy.deepcopy(getattr(u, a)))


def separability(case: Case, d: Diagnosis) -> dict:
    """Oracle check of a two-effect case: for each hidden effect k, (D_without_k - D_all) / D_without_k on
    the fitting part, D being the band-level distance of the user's model given the true effects (all, or
    all but k). A small share means effect k is buried in the model-form noise (no ranking can find it)."""
    obj = Objective(d.measured, split_mask(d.measured))
    full = case.user.copy()
    full.effects = copy.deepcopy(case.truth.effects)
    d_all = obj(SurrogateBackend(full).simulate({}, d.measured.t_s, d.measured.speed_mps, d.x0_m))
    out = {}
    for k in case.hidden:
        o = full.copy()
        _effect_off(o, k, case.user)
        d_wo = obj(SurrogateBackend(o).simulate({}, d.measured.t_s, d.measured.speed_mps, d.x0_m))
        out[k] = float((d_wo - d_all) / d_wo) if d_wo > 0 else 0.0
    return out


def oracle_share(case: Case, d: Diagnosis) -> dict:
    """Single-effect case: (D_user - D_true) / D_user on the fitting part, D_true being the distance left
    by the user's model with the hidden effect at its true parameters (model-form noise only remains)."""
    obj = Objective(d.measured, split_mask(d.measured))
    full = case.user.copy()
    full.effects = copy.deepcopy(case.truth.effects)
    d_all = obj(SurrogateBackend(full).simulate({}, d.measured.t_s, d.measured.speed_mps, d.x0_m))
    d_user = obj(d.baseline)
    return {k: float((d_user - d_all) / d_user) if d_user > 0 else 0.0 for k in case.hidden}


def _attributable(case: Case, d: Diagnosis, best) -> float:  # noqa: ANN001
    """Mean over held-out parts of (before - after) / (before - floor), the floor being the distance left
    by the user's model with the *true* hidden effects (only model-form noise remains)."""
    oracle = case.user.copy()
    oracle.effects = copy.deepcopy(case.truth.effects)
    ob = SurrogateBackend(oracle)
    hold = ~split_mask(d.measured)
    floors = [gap_measures(d.measured, ob.simulate({}, d.measured.t_s, d.measured.speed_mps, d.x0_m), hold)["band_db"]]
    for c in d.checks:
        floors.append(gap_measures(c.rec, ob.simulate({}, c.rec.t_s, c.rec.speed_mps, c.x0_m))["band_db"])
    vals = []
    for part, floor in zip(best.held_out["parts"], floors, strict=True):
        b, a = part["before"]["band_db"], part["after"]["band_db"]
        vals.append((b - a) / max(b - floor, 0.05))
    return float(np.clip(np.mean(vals), -1.0, 1.5))


def param_error(key: str, true: dict, fitted: dict) -> float:
    """Relative error of the effect's main parameter (order mismatch of a polygon counts as 1)."""
    main = {"long_wavelength": "level", "flexible_modes": "f_hz", "wheel_polygon": "amplitude_m",
            "wheel_flat": "depth_m", "payload": "mass_scale", "conicity": "scale", "track_stiffness": "scale",
            "sensor_highpass": "fc_hz", "sensor_noise": "density_mps2_rthz", "sensor_misalignment": "roll_rad"}
    if key == "wheel_polygon" and int(fitted.get("order", -1)) != int(true["order"]):
        return 1.0
    if key == "suspension":
        errs = [abs(fitted.get(k, 1.0) / true[k] - 1) for k in ("k_scale", "c_scale") if abs(true[k] - 1) > 0.05]
        return float(np.mean(errs)) if errs else 0.0
    k = main[key]
    if k not in fitted or true[k] == 0:
        return float("nan")
    return float(abs(fitted[k] / true[k] - 1))


def run_benchmark(k: int = 50, seed: int = 0, progress: Callable[[CaseResult], None] | None = None,
                  duration_s: float = 40.0, frame_sensors: bool = True) -> dict:
    return summarise(run_cases(range(k), seed, progress, duration_s, frame_sensors))


def run_cases(indices: Iterable[int], seed: int = 0, progress: Callable[[CaseResult], None] | None = None,
              duration_s: float = 40.0, frame_sensors: bool = True) -> list[CaseResult]:
    """The cases ``indices`` of the benchmark (a shard of it; :func:`summarise` merges shards)."""
    results = []
    for i in indices:
        case = make_case(i, seed, duration_s=duration_s, frame_sensors=frame_sensors)
        r = run_case(case, seed)
        results.append(r)
        if progress:
            progress(r)
    return results


def summarise(results: list[CaseResult]) -> dict:
    keys = list(EFFECTS)
    conf = np.zeros((len(keys), len(keys)), dtype=int)
    for r in results:
        for h in r.case.hidden:
            pred = r.ranking[0] if r.ranking else None
            if len(r.case.hidden) == 2 and pred in r.case.hidden and pred != h:
                pred = r.ranking[1] if len(r.ranking) > 1 else None
            if pred in keys:
                conf[keys.index(h), keys.index(pred)] += 1
    held = [r.held_out_reduction for r in results if r.top1 and np.isfinite(r.held_out_reduction)]
    attr = [r.held_out_attributable for r in results if r.top1 and np.isfinite(r.held_out_attributable)]
    perr: dict[str, list[float]] = {}
    perr1: dict[str, list[float]] = {}
    for r in results:
        for key, e in r.param_error.items():
            perr.setdefault(key, []).append(e)
        for key, e in getattr(r, "param_error_stage1", r.param_error).items():  # older pickles: no stage-1 copy
            perr1.setdefault(key, []).append(e)
    sig1 = [bool(r.signature_ranking and r.signature_ranking[0] in r.case.hidden) for r in results]
    separable = [r for r in results if all(v >= SEPARABLE for v in r.separability.values())]
    return {
        "k": len(results),
        "top1_signature_only": float(np.mean(sig1)) if results else 0.0,
        "top1": float(np.mean([r.top1 for r in results])) if results else 0.0,
        "top2": float(np.mean([r.top2 for r in results])) if results else 0.0,
        "top2_separable": float(np.mean([r.top2 for r in separable])) if separable else float("nan"),
        "k_separable": len(separable),
        "named_exactly": float(np.mean([r.named_exactly for r in results])) if results else 0.0,
        "named_exactly_fit_only": float(np.mean([r.named_exactly_fit_only for r in results])) if results else 0.0,
        "spurious_second": sum(len(r.case.hidden) == 1 and len(r.identified) == 2 for r in results),
        "missed_second": sum(len(r.case.hidden) == 2 and len(r.identified) < 2 for r in results),
        "k_single": sum(len(r.case.hidden) == 1 for r in results),
        "held_out_reduction_mean": float(np.mean(held)) if held else float("nan"),
        "held_out_attributable_mean": float(np.mean(attr)) if attr else float("nan"),
        "fit_reduction_mean": float(np.mean([r.fit_reduction for r in results if r.top1])) if held else float("nan"),
        "param_error_median": _medians(perr),
        "param_error_median_stage1": _medians(perr1),
        "top1_separable": float(np.mean([r.top1 for r in separable])) if separable else float("nan"),
        "named_exactly_separable": float(np.mean([r.named_exactly for r in separable])) if separable else float("nan"),
        "offset_error_m_max": float(max((r.offset_error_m for r in results), default=0.0)),
        "seconds_per_case": float(np.mean([r.seconds for r in results])) if results else 0.0,
        "confusion": {"labels": keys, "matrix": conf.tolist()},
        "cases": [{"hidden": r.case.hidden, "ranking": r.ranking[:4], "identified": r.identified, "top1": r.top1,
                   "top2": r.top2, "held_out_reduction": r.held_out_reduction,
                   "held_out_attributable": r.held_out_attributable, "param_error": r.param_error,
                   "speed_mps": r.case.speed_mps, "check_speed_mps": r.case.check_speed_mps,
                   "separability": r.separability, "oracle_share": getattr(r, "oracle_share", {}),
                   "pair_tried": r.pair_tried, "pair_rule": r.pair_rule}
                  for r in results],
    }


def _medians(errs: dict[str, list[float]]) -> dict[str, float]:
    return {k: float(np.median([x for x in v if np.isfinite(x)])) for k, v in errs.items()
            if any(np.isfinite(x) for x in v)}


def confusion_text(summary: dict) -> str:
    labels = summary["confusion"]["labels"]
    short = [lab[:6] for lab in labels]
    m = np.array(summary["confusion"]["matrix"])
    lines = ["true \\ predicted".ljust(20) + " ".join(s.rjust(6) for s in short)]
    for i, lab in enumerate(labels):
        lines.append(lab.ljust(20) + " ".join(str(v).rjust(6) for v in m[i]))
    return "\n".join(lines)
