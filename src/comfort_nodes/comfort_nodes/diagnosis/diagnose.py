"""The diagnosis end to end: align, localise, test every candidate's signature, fit it by
re-simulation, rank, combine the best two, check on held-out data.

Ranking score = fitted shrink of the band-level distance on the fitting part × (0.3 + 0.7 × signature
score): a candidate must both explain the spectra when simulated and show its own fingerprint.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from .align import Alignment, find_offset
from .backend import Backend
from .candidates import BY_KEY, LIBRARY, Context, bending_shift
from .fit import CoherentLines, LineObjective, search_log
from .holdout import CheckRun, held_out, prepare_check, split_mask
from .localise import BandGap, EventGap, SectionGap, band_gap, event_gap, section_gap, spectra
from .recording import Recording
from .shrink import gap_measures, reduction
from .signatures import speed_signature


@dataclass
class CandidateResult:
    key: str
    title: str
    kind: str
    signature_score: float
    evidence_for: list[str]
    evidence_against: list[str]
    params: dict
    fit_distance_before_db: float
    fit_distance_after_db: float
    fit_reduction: float
    score: float
    sim: Recording | None = None
    measures_after: dict = field(default_factory=dict)
    held_out: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {k: v for k, v in self.__dict__.items() if k != "sim"}


@dataclass
class Diagnosis:
    measured: Recording
    baseline: Recording
    alignment: Alignment
    x0_m: float
    bands: BandGap
    sections: SectionGap
    events: EventGap
    measures_before: dict
    candidates: list[CandidateResult]  # ranked, best first
    combination: CandidateResult | None
    speed_signature: dict
    checks: list[CheckRun]
    backend_name: str
    n_sims: int = 0
    wheel_radius_m: float = 0.46
    runner_up: list[dict] = field(default_factory=list)  # the conditional (given the best) stage, per candidate
    pair: CandidateResult | None = None  # the best pair tried (named or not); ``combination`` when named
    pair_rule: dict = field(default_factory=dict)  # the pair rule's evidence (see :func:`pair_evidence`)
    alternative: str | None = None  # the other rigid-body explanation (see :func:`family_alternative`)
    family: dict = field(default_factory=dict)  # rigid_family evidence: {"stage1": ..., "stage2": ...}
    calibration: dict = field(default_factory=dict)  # a within-tolerance bending retune moved down (see calibration_order)
    floor_density: float = 0.0  # the user's model's sensor-noise floor (noise_floor_density), for the tolerance
    mode_hz: float | None = None  # the user's model's own first bending frequency (model_mode_hz)
    param_tolerance: float = 0.2  # diagnose()'s param_tolerance
    unsimulated: list[str] = field(default_factory=list)  # recorded positions the user's scenario does not simulate

    def slim(self) -> Diagnosis:
        """A copy without the recordings and simulations (the ranking and its evidence only; small enough to
        keep for every benchmark case, so the ranking rules can be re-read without re-simulating)."""
        out = copy.copy(self)
        out.candidates = [replace(c, sim=None) for c in self.candidates]
        out.combination = replace(self.combination, sim=None) if self.combination is not None else None
        out.pair = replace(self.pair, sim=None) if self.pair is not None else None
        out.checks = []
        out.measured = out.baseline = None  # type: ignore[assignment]
        out.bands = out.sections = out.events = None  # type: ignore[assignment]
        return out

    @property
    def ranking(self) -> list[str]:
        """Effect keys, most likely first: the named effects (best, then its partner when the pair
        helps), then the other candidates by score.

        When nothing is named (the best scores below the naming floor 0.02: no candidate explains the gap
        beyond model-form noise), the candidates fitted *beyond* the model's parameter tolerance with a
        positive score come first, then the rest: a rescaling within tolerance (the model's own bending
        mode retuned, a suspension or mass scale) tells the user what to recalibrate, not what the model
        lacks (session 9's rule 1, :func:`calibration_order`, for a diagnosis with no conditional stage;
        spent blind 90909 case 9: an order-8 polygon, 0.4 % of the band distance, ranked behind a -6.7 %
        bending retune, a 5 % payload and a 10 % damping change)."""
        named = self.identified
        if not named:  # nothing named: what the model lacks before what only recalibrates it
            named = [c.key for c in self.candidates if c.score > 0 and tolerance_factor(
                c.key, c.params, self.param_tolerance, self.floor_density, self.mode_hz) >= 0.5]
            return named + [c.key for c in self.candidates if c.key not in named]
        retune = self.retune_as_payload
        if self.combination is None and self.alternative and self.alternative not in named:
            # the other explanation of the same rigid-mode gap, behind an effect seen in what is left of it
            ahead = effect_ahead_of_alternative(self.runner_up, self.alternative,
                                                float(retune["score"]) if retune and self.alternative == "payload" else 0.0)
            named = named + ([ahead] if ahead else []) + [self.alternative]
        elif named and self.pair is not None and self.combination is None and self.pair_rule.get("beyond_tolerance", True):
            # the runner-up, not named; a runner-up whose fit is an ordinary model-tolerance rescaling is no
            # effect, and the conditional ranking below (tolerance-weighted) orders the second place instead
            named = named + [k for k in self.pair.key.split("+") if k not in named]
        rank = named + [c.key for c in self.candidates if c.key not in named]
        if retune and rank[1:2] == ["flexible_modes"] and "payload" in rank:
            rank = [rank[0], "payload", *[k for k in rank[1:] if k != "payload"]]  # the retune is the payload's
        return rank

    @property
    def retune_as_payload(self) -> dict | None:
        """Behind a suspension named first, the model's own bending mode retuned *down* (the pair named,
        ``combination`` suspension+flexible_modes, or the conditional stage's refit when nothing else is
        named, :func:`bending_retune_down`): the payload's fingerprint, so :attr:`ranking` puts the payload
        in the retune's second place. Returns the retune's runner-up entry ({key, params, score}) or None.

        A named pair too (session 14): payload x1.57 and a suspension k x0.56 both hidden (fresh blind 46464
        case 14) were named suspension + the 10.5 Hz mode retuned to 7.75 Hz (M = (10.5/7.75)² = 1.84
        would do that); 14141 case 31, payload x1.63 + k x0.60, c x2.59: retuned to 7.40 Hz."""
        named = self.identified
        if self.mode_hz is None or named[:1] != ["suspension"]:
            return None
        if self.combination is None:
            return bending_retune_down(self.runner_up, self.mode_hz) if named == ["suspension"] else None
        if self.combination.key != "suspension+flexible_modes":
            return None
        p = self.combination.params.get("flexible_modes", {})
        f = float(p.get("f_hz", self.mode_hz))
        return {"key": "flexible_modes", "params": p, "score": self.combination.score} if f < self.mode_hz else None

    @property
    def identified(self) -> list[str]:
        """The effects the diagnosis names: the best, plus the second when the combination helps."""
        if not self.candidates or self.candidates[0].score < 0.02:
            return []
        if self.combination is not None:
            return list(self.combination.key.split("+"))
        return [self.candidates[0].key]


def bending_retune_down(runner_up: list[dict], mode_hz: float | None) -> dict | None:
    """The conditional stage's refit (``Diagnosis.runner_up``) of the bending mode the user's model already
    has (``mode_hz``) to a *lower* frequency, or None.

    Given a secondary-suspension fit as the best effect, this is what a payload leaves in the residual:
    the first bending frequency f = (4.730/L)²·sqrt(EI/mu) falls as sqrt(1/M) with a car-body mass M
    (mu grows), while a suspension change leaves it where it is; and the payload's own conditional fit
    cannot take it, since added mass would move the rigid modes the suspension has already matched
    (blind 11235 case 49, suspension k x2.13, c x0.40 + payload x1.63: given the suspension, the
    payload removes 3 % of the rest, the bending retune 10.5 -> 8.25 Hz 48 %; 24680 case 17, payload
    x1.68 alone ranked suspension first: retune to 8.62 Hz). So in the second place behind the
    suspension the payload stands for that retune (see :attr:`Diagnosis.ranking`), and in
    :func:`effect_ahead_of_alternative` the retune's score is the payload's."""
    if mode_hz is None:
        return None
    u = next((u for u in runner_up if u["key"] == "flexible_modes" and u.get("fitted") and u.get("params")), None)
    return u if u is not None and float(u["params"].get("f_hz", mode_hz)) < mode_hz else None


def effect_ahead_of_alternative(runner_up: list[dict], alternative: str, fingerprint: float = 0.0) -> str | None:
    """The candidate ranked second ahead of the rigid-body family's alternative (:func:`family_alternative`),
    or None.

    The alternative re-explains the gap the best effect explains (a car-body mass M is a suspension with
    k = c = 1/M: one rigid-mode gap, two readings of it), so it is an alternative to the first place, not
    a second effect. When the conditional stage (``Diagnosis.runner_up``: every candidate refitted given
    the best) finds the alternative only a rescaling within the model's tolerance (``tolerance_factor`` <
    0.5: given the best, nothing of it is left) and fits another candidate *beyond* tolerance with a
    higher conditional score (above CALIBRATION_MIN_SCORE, the conditional ranking's own floor), that
    candidate explains part of what the best leaves and is the evidence of a second effect: it goes
    second, the alternative third. Blind 90909 case 12 (spent seed): suspension k x0.52, c x0.48 + a
    2.5 mm flat ranked suspension, payload (conditional 0.024, within tolerance), flat (conditional 0.094,
    13 % of the rest removed). When the alternative is itself beyond tolerance given the best (dev 5/7:
    payload x1.5 and a suspension change both hidden), or no such candidate exists (every saved case with
    the payload hidden and the suspension first), nothing changes. ``fingerprint``: the conditional score
    of what else speaks for the alternative given the best (for a payload behind a suspension, the
    downward retune of the model's bending mode, :func:`bending_retune_down`)."""
    alt = next((u for u in runner_up if u["key"] == alternative and u.get("fitted")), None)
    if alt is None or alt["tolerance_factor"] >= 0.5:
        return None
    floor = max(CALIBRATION_MIN_SCORE, float(alt["score"]), fingerprint)
    rivals = [u for u in runner_up if u.get("fitted") and u["key"] != alternative
              and u["tolerance_factor"] >= 0.5 and u["score"] > floor]
    return str(max(rivals, key=lambda u: u["score"])["key"]) if rivals else None


def _score(red: float, sig: float) -> float:
    return float(max(red, 0.0) * (0.3 + 0.7 * sig))


SCALE_PARAMS = {"suspension": ("k_scale", "c_scale"), "payload": ("mass_scale",), "conicity": ("scale",),
                "track_stiffness": ("scale",)}


PAIR_FIT_SHRINK = 0.15  # the second effect removes > 15 % of the distance left by the first, where fitted
PAIR_HELD_SHRINK = 0.0  # ... and some of it on *every* held-out part (holdout.py: negative anywhere = overfitted)


def noise_floor_density(ctx: Context) -> float:
    """Upper bound of the user's model's sensor noise floor, (m/s²)/√Hz: the square root of the median
    one-sided PSD of the simulated run in the top octave below min(100 Hz, 0.45 fs), over positions and
    axes of the car-body floor sensors (vibration there only raises it; a bogie frame's is far above it)."""
    top = min(100.0, 0.45 * ctx.meas.fs_hz)
    sel = (ctx.f >= top * 0.5) & (ctx.f <= top)
    vals = [float(np.median(ctx.sp_b.psd[p][sel, k])) for p in ctx.body for k in range(3)]
    return float(np.sqrt(max(float(np.median(vals)), 1e-30))) if vals else 0.0


def scale_change(key: str, params: dict, floor_density: float, model_mode_hz: float | None = None) -> float | None:
    """|log| of the largest relative change a fitted effect makes to a quantity the user's model already
    has (a stiffness, damping, mass or conicity scale; for sensor noise the model's noise floor, raised
    to sqrt(floor² + d²); for a bending mode the model already has (``model_mode_hz``, from the backend),
    its frequency); None for effects the model does not have at all (a polygon, a flat, a missing wave band
    or mode, a high-pass, a misalignment)."""
    names = SCALE_PARAMS.get(key)
    if names:
        return max(abs(float(np.log(float(params.get(n, 1.0))))) for n in names)
    if key == "sensor_noise" and floor_density > 0:
        d = float(params.get("density_mps2_rthz", 0.0))
        return float(0.5 * np.log1p((d / floor_density) ** 2))
    if key == "flexible_modes" and model_mode_hz and "f_hz" in params:
        return abs(float(np.log(float(params["f_hz"]) / model_mode_hz)))
    return None


def model_mode_hz(backend: Backend) -> float | None:
    """The first bending frequency of the user's model when it has one (optional backend method
    ``bending_mode_hz``; None when the model is rigid or the backend does not say)."""
    f = getattr(backend, "bending_mode_hz", None)
    return f() if callable(f) else None


def pair_evidence(best: CandidateResult, pair: CandidateResult, residual_shrink: float, floor_density: float,
                  pair_tolerance: float, mode_hz: float | None = None) -> dict:
    """The pair rule (issue 7): name the second effect only when all three hold.

    1. Where fitted, it removes > PAIR_FIT_SHRINK of the distance the first effect leaves.
    2. It carries over: on *every* held-out part (the held-out chainage and each check run at another
       speed) adding it to the first effect shrinks the distance the first one leaves there (by more
       than PAIR_HELD_SHRINK; holdout.py's overfitted criterion, 'negative anywhere', applied to the added
       effect). An unmodelled effect is on the whole route and at every speed. (Measured: this alone does
       not reject model-form absorbers, which are on the whole route too: seed 1 spurious suspension and
       noise-floor pairs kept 21-41 % on held-out parts; rule 3 does.)
    3. It is beyond model-form uncertainty: when it only rescales something the user's model has (secondary
       suspension, car-body mass, conicity, track stiffness, the sensor noise floor, the frequency of a
       bending mode the model already has), the fitted change
       exceeds ``pair_tolerance``. Once the first effect is fitted the residual is mostly model-form
       noise, and one effective scale absorbs the errors of several parameters: a bounce frequency goes
       with k/m, and two parameters each known to ±15 % put k/m anywhere in 0.85/1.15 .. 1.15/0.85 =
       0.74 .. 1.35, hence ±35 %. (The first effect is ranked with the softer ``param_tolerance``
       prior; it is the one the gap is mostly made of.)
    """
    parts = []
    if best.held_out and pair.held_out:
        for pb, pp in zip(best.held_out["parts"], pair.held_out["parts"], strict=True):
            db, dp = float(pb["after"]["band_db"]), float(pp["after"]["band_db"])
            parts.append({"part": pb["part"], "best_db": db, "pair_db": dp,
                          "shrink": (db - dp) / db if db > 0 else 0.0})
    second = pair.key.split("+")[1]
    held_min = min((p["shrink"] for p in parts), default=float("nan"))
    change = scale_change(second, pair.params.get(second, {}), floor_density, mode_hz)
    fit_ok = bool(residual_shrink > PAIR_FIT_SHRINK)
    held_ok = bool(parts) and held_min > PAIR_HELD_SHRINK
    beyond = change is None or change > float(np.log1p(pair_tolerance))
    return {"second": second, "params": pair.params.get(second, {}), "fit_shrink": float(residual_shrink),
            "held_out": parts,
            "held_out_min_shrink": float(held_min), "scale_change": change,
            "fit_ok": fit_ok, "held_out_ok": held_ok, "beyond_tolerance": beyond,
            "named": bool(fit_ok and held_ok and beyond)}


FAMILY = ("payload", "suspension")  # the rigid-body family: one gap, two explanations (see rigid_family)
FAMILY_KC_TOLERANCE = 0.35  # k and c scaled alike within ±35 % (the pair rule's model-form argument)
NO_BENDING_PRIOR = 0.65  # payload-like and no bending peak to decide by: the 1-parameter explanation


REACTION_DB = 0.15  # dB of fit distance: the scale of the bogie-reaction vote (payload's fit against the payload-like suspension's)


def bogie_reaction_db(ctx: Context, payload_distance_db: float, mass_scale: float) -> float:
    """Distance (dB) left by the best payload-like suspension (k and c scaled alike, one parameter as the
    payload has) minus the payload fit's: > 0 speaks for the payload.

    The equivalence of :func:`rigid_family` is exact for a car body on fixed ground only. On bogies it is
    not: with a mass M the secondary suspension pushes on the bogie frames M times harder than with k and
    c scaled by 1/M, so the bogies, and through them the car body, respond differently around the bogie
    modes (reference model, rigid car body, M = 2.3 against k = c x0.43: 1-2.5 dB at 1-8 Hz vertical and
    10-12 Hz lateral, on the floor and the frames). Fitted with one parameter each, the two explanations
    are compared on equal terms (the 2-parameter suspension fit would win by its extra freedom). The vote is
    weak: noise-free, a payload x1.8 run is fitted 0.15 dB better by the payload, a k = c x0.55 run 0.16 dB
    better by the suspension (tests/test_gap_family_reaction.py), against the benchmark's +-15 % model-form
    noise; it only replaces a fixed prior."""
    s0 = 1.0 / max(float(mass_scale), 1e-3)

    def d(x: float) -> float:
        return ctx.obj(ctx.simulate({"suspension": {"k_scale": x, "c_scale": x}}))

    _, ds = search_log(d, 0.7 * s0, 1.4 * s0, 3)
    return float(ds - payload_distance_db)


def rigid_family(ctx: Context, k_scale: float, c_scale: float, bending_informative: bool,
                 reaction_db: float | None = None) -> dict:
    """Payload against secondary suspension, by the physics of the car body's rigid modes.

    For the rigid car body m·z'' + c·(z' - u') + k·(z - u) = 0 a mass m·M is exactly a suspension with
    k and c both scaled by 1/M: every rigid mode (bounce, pitch, sway, yaw: all go with k/m, k·l²/I)
    moves down by sqrt(1/M) and keeps its damping ratio. So the rigid band alone cannot tell them apart
    when the fitted suspension is payload-like (k ≈ c, within FAMILY_KC_TOLERANCE: two parameters each
    known to ±15 %); a suspension with k and c scaled unequally is not (a damping change alone alters
    peak heights and widths, not frequencies). What decides a payload-like gap is the first bending
    mode: its modal mass is the car body's, so a payload M_eq = 1/sqrt(k·c) moves it by the same
    sqrt(1/M_eq) (f = (4.730/L)²·sqrt(EI/mu)), while a suspension change leaves it where it is.
    (The 1-D payload fit itself is not the judge: it moves the bending mode too, so a ±15 % error of the
    model's bending frequency pulls its mass away from the rigid modes' one.)

    With no bending mode to compare with, the bogie reaction (session 12, :func:`bogie_reaction_db`,
    ``reaction_db``) votes instead of NO_BENDING_PRIOR: r = sig(reaction_db / REACTION_DB). (With a
    bending mode in the model the payload fit also moves it, so reaction_db would count the bending's
    evidence a second time; the callers do not measure it then.)

    Returns the weight of payload ``w`` (0..1) and the evidence: ``equivalent`` (k ≈ c), ``mass_eq``,
    ``bend`` (measured log-shift of the bending peak), ``predicted`` (-0.5·log M_eq) and ``b`` (the
    bending's vote; NO_BENDING_PRIOR when the user's model has no bending mode of its own to compare
    with, e.g. when the mode was just fitted), ``r`` (the reaction's vote, nan when not used) and ``vote``.
    """
    k, c = max(float(k_scale), 1e-3), max(float(c_scale), 1e-3)
    equiv = _sig((np.log1p(FAMILY_KC_TOLERANCE) - abs(float(np.log(c / k)))) / 0.06)
    m_eq = float(1.0 / np.sqrt(k * c))
    pred = float(-0.5 * np.log(m_eq))
    bend = float("nan")
    b = NO_BENDING_PRIOR
    voted = False
    if bending_informative:
        bend = bending_shift(ctx)
        if np.isfinite(bend):
            b = _sig((abs(bend) - abs(bend - pred)) / 0.04)
            voted = True
    vote = b
    r = float("nan")
    if not voted and reaction_db is not None and np.isfinite(reaction_db):
        r = _sig(reaction_db / REACTION_DB)
        vote = r
    w = float(equiv * vote)
    return {"w_payload": w, "equivalent": float(equiv), "mass_eq": m_eq, "bend": bend, "predicted": pred,
            "b": float(b), "reaction_db": reaction_db, "r": r, "vote": float(vote),
            "factor_payload": 0.25 + 0.75 * w, "factor_suspension": 0.25 + 0.75 * (1 - w)}


def _sig(x: float) -> float:
    return float(1 / (1 + np.exp(-x)))


def tolerance_factor(key: str, params: dict, tolerance: float, floor_density: float = 0.0,
                     mode_hz: float | None = None) -> float:
    """Down-weight a candidate whose fitted change only rescales something the user's model has, by less
    than the model's parameter tolerance (a ±15 % stiffness or mass error is ordinary model uncertainty,
    not an unmodelled effect). The same quantities as the pair rule's :func:`scale_change`: the
    suspension, mass, conicity and track scales, and (with ``floor_density``) the sensor noise floor
    raised to sqrt(floor² + d²), (with ``mode_hz``) the frequency of a bending mode the model has."""
    if not params:
        return 1.0
    m = scale_change(key, params, floor_density, mode_hz)
    if m is None:
        return 1.0
    if key == "sensor_noise":
        tolerance = max(tolerance, NOISE_FLOOR_TOLERANCE)
    return float(0.15 + 0.85 / (1 + np.exp(-(m - np.log(1 + tolerance)) / 0.04)))


NOISE_FLOOR_TOLERANCE = 0.3  # a sensor's noise density is known to ±30 % (unit to unit, temperature), not ±15 %


def diagnose(meas: Recording, backend: Backend, checks: list[Recording] | None = None, fit_fraction: float = 0.5,
             max_lag_m: float = 100.0, keys: tuple[str, ...] | None = None, min_signature: float = 0.08,
             param_tolerance: float = 0.2, runner_up_signature: float = 0.15, pair_tolerance: float = 0.35,
             progress: Callable[[str], None] | None = None) -> Diagnosis:
    say = progress or (lambda s: None)
    n0 = getattr(backend, "n_sims", 0)
    x0 = float(meas.chainage_m[0])
    say("baseline simulation")
    base = backend.simulate({}, meas.t_s, meas.speed_mps, x0)
    unsimulated = [p for p in meas.positions if p not in base.acc]
    if unsimulated:  # e.g. bogie-frame IMUs recorded, the user's scenario has floor sensors only
        say(f"not in the user's scenario, left out: /imu/{', /imu/'.join(unsimulated)}")
        meas = meas.only(base.acc)
    al = find_offset(meas, base, max_lag_m)
    if abs(al.offset_m) > 0.5:
        x0 += al.offset_m
        base = backend.simulate({}, meas.t_s, meas.speed_mps, x0)
    base = Recording(base.t_s, base.speed_mps, meas.chainage_m.copy(), base.acc, base.name, base.meta)
    fit_mask = split_mask(meas, fit_fraction)
    hold_mask = ~fit_mask
    ctx = Context(meas, base, backend, x0, fit_mask)
    say("localising the gap")
    sp_m, sp_b = spectra(meas), spectra(base)
    bands = band_gap(sp_m, sp_b)
    sections = section_gap(meas, base)
    events = event_gap(meas, base)
    before = gap_measures(meas, base)
    check_runs = [prepare_check(backend, c, max_lag_m) for c in (checks or [])]
    results: list[CandidateResult] = []
    floor = noise_floor_density(ctx)  # the user's model's sensor noise floor (upper bound), for the tolerance
    mode_hz = model_mode_hz(backend)
    lib = [c for c in LIBRARY if keys is None or c.key in keys]
    lib = [c for c in lib if c.kind == "sensor" or backend.supports(c.key)]
    for cand in lib:
        say(f"candidate {cand.key}")
        ev = cand.evidence(ctx)
        if ev.score < min_signature:
            ev.against.append("not fitted: its signature is absent")
            results.append(CandidateResult(cand.key, cand.title, cand.kind, round(ev.score, 4), ev.for_, ev.against,
                                           {}, ctx.d0, ctx.d0, 0.0, 0.0, None))
            continue
        fr = cand.fit(ctx, ev)
        red = fr.shrink(ctx.d0)
        tol = tolerance_factor(cand.key, fr.params, param_tolerance, floor, mode_hz)
        if tol < 0.5:
            ev.against.append(f"fitted change within the model's parameter tolerance (±{100 * param_tolerance:.0f} %)")
        results.append(CandidateResult(cand.key, cand.title, cand.kind, round(ev.score, 4), ev.for_, ev.against,
                                       _clean(fr.params), ctx.d0, fr.distance_db, red, _score(red, ev.score) * tol,
                                       fr.sim))
    credit = line_credit(ctx.lines, ctx.coherent, {r.key: r.fit_reduction for r in results},
                         {r.key: r.sim for r in results if r.sim is not None and r.params})
    line_credited: set[str] = set()
    for r in results:
        if credit[r.key] != r.fit_reduction:
            line_credited.add(r.key)
            r.evidence_for.append(f"wheel-order lines: credited {100 * credit[r.key]:.0f} % of the line mismatch no "
                                  f"other candidate explains (band levels: {100 * r.fit_reduction:.0f} %)")
            r.fit_reduction = credit[r.key]
            r.score = _score(credit[r.key], r.signature_score) * tolerance_factor(r.key, r.params, param_tolerance,
                                                                                   floor, mode_hz)
    family = _apply_family(ctx, {r.key: r for r in results}, mode_hz is not None)
    track1 = _apply_track_family(ctx, {r.key: r for r in results}, floor, mode_hz, param_tolerance)
    results.sort(key=lambda r: -r.score)
    combo = None
    pair_red2 = 0.0
    runner_up: list[dict] = []
    family2: dict = {}
    track2: dict = {}
    if len(results) >= 2 and results[0].score > 0.02 and results[0].sim is not None:
        best = results[0]
        assert best.sim is not None
        say("combination")
        ctx2 = Context(meas, best.sim, backend, x0, fit_mask, {best.key: best.params})
        top: CandidateResult | None = None
        conditional: list[tuple[float, str]] = []
        stage2: list[tuple] = []
        for r in results[1:]:
            cand = BY_KEY[r.key]
            ev = cand.evidence(ctx2)
            if ev.score < runner_up_signature:
                runner_up.append({"key": r.key, "signature_score": round(ev.score, 4), "fitted": False})
                continue
            fr = cand.fit(ctx2, ev)
            red2 = fr.shrink(ctx2.d0)
            stage2.append((r, ev, fr, float(red2)))
        credit2 = line_credit(ctx2.lines, ctx2.coherent, {r.key: red2 for r, _, _, red2 in stage2},
                              {r.key: fr.sim for r, _, fr, _ in stage2 if fr.params})
        stage2 = [(r, ev, fr, credit2[r.key]) for r, ev, fr, _ in stage2]
        fam = {r.key: (fr, red2, ev) for r, ev, fr, red2 in stage2 if r.key in FAMILY}
        fac2 = {"payload": 1.0, "suspension": 1.0}
        fam_red = 0.0
        if "suspension" in fam:  # the same physics given the best effect (bending uninformative when the mode was fitted)
            sp = fam["suspension"][0].params
            informative2 = mode_hz is not None and best.key != "flexible_modes"
            reaction2 = (bogie_reaction_db(ctx2, fam["payload"][0].distance_db,
                                           float(fam["payload"][0].params.get("mass_scale", 1.0)))
                         if not informative2 and "payload" in fam and fam["payload"][0].params else None)
            family2 = rigid_family(ctx2, float(sp.get("k_scale", 1.0)), float(sp.get("c_scale", 1.0)),
                                   informative2, reaction2)
            fac2 = {"payload": family2["factor_payload"], "suspension": family2["factor_suspension"]}
            fam_red = max(v[1] for v in fam.values())
            if len(fam) == 2:
                fp2, fs2 = family_order(fac2["payload"], fac2["suspension"], fam["payload"][1], fam["suspension"][1])
                family2["order_by_fit"] = bool((fp2, fs2) != (fac2["payload"], fac2["suspension"]))
                fac2 = {"payload": fp2, "suspension": fs2}
        fac3, track2 = _track_family_stage2(ctx2, stage2, fam_red if len(fam) == 2 else None, fac2, mode_hz,
                                            param_tolerance, floor)
        for r, ev, fr, red2 in stage2:
            if r.key in FAMILY and len(fam) == 2:
                red2 = fam_red  # one rigid-mode gap: the family's shrink, shared out by the physics (fac2)
            tol = tolerance_factor(r.key, fr.params, param_tolerance, floor, mode_hz)
            f2 = fac2.get(r.key, 1.0) * fac3.get(r.key, 1.0)
            conditional.append((_score(red2, ev.score) * tol * f2, r.key))
            runner_up.append({"key": r.key, "signature_score": round(ev.score, 4), "fitted": True,
                              "reduction": float(red2), "tolerance_factor": tol, "family_factor": f2,
                              "score": _score(red2, ev.score) * tol * f2, "params": _clean(fr.params)})
            if tol < 0.5:
                continue
            if red2 > PAIR_FIT_SHRINK and (top is None or _score(red2, ev.score) * f2 > top.score):
                pair_red2 = float(red2)
                red_tot = (ctx.d0 - fr.distance_db) / ctx.d0
                top = CandidateResult(f"{best.key}+{r.key}", f"{best.title} + {r.title}", "combination",
                                      round(ev.score, 4), ev.for_, ev.against,
                                      {best.key: best.params, r.key: _clean(fr.params)}, ctx.d0, fr.distance_db,
                                      red_tot, _score(red2, ev.score) * f2, fr.sim)
        combo = top
        # greedy forward selection: the runner-up is the best candidate *given* the first one; the others
        # follow by their signature on the residual gap (their own unconditional scores are stale: part of
        # what they explained alone is what the best one explains)
        cond = [k for sc, k in sorted(conditional, reverse=True) if sc > 0.01]
        residual_sig = {u["key"]: u["signature_score"] for u in runner_up}
        order = {k: i for i, k in enumerate([best.key, *cond])}
        results.sort(key=lambda r: (order.get(r.key, len(order)), -residual_sig.get(r.key, 0.0), -r.score))
    say("held-out check")
    for r in [*results[:3], *([combo] if combo else [])]:  # combo: the pair tried, named below or not
        if r.sim is None:
            continue
        edits = r.params if r.kind == "combination" else {r.key: r.params}
        after: dict = dict(gap_measures(meas, r.sim))
        after["reduction"] = reduction(before, after)
        r.measures_after = after
        r.held_out = held_out(backend, edits, meas, base, hold_mask, r.sim, r.fit_reduction, check_runs,
                              backend.wheel_radius_m if r.key in line_credited else None)
    pair, rule = combo, {}
    if pair is not None:
        rule = pair_evidence(results[0], pair, pair_red2, noise_floor_density(ctx), pair_tolerance,
                             model_mode_hz(backend))
        combo = pair if rule["named"] else None
    calib = calibration_order(results, runner_up, param_tolerance, floor, mode_hz)
    if calib:
        combo, pair, rule = None, None, {**rule, "named": False, "calibration": calib}
        say(f"calibration: {calib['key']} retuned within tolerance; {results[0].key} ranked first")
    sig = speed_signature([(meas, base), *[(c.rec, c.base) for c in check_runs]], backend.wheel_radius_m)
    return Diagnosis(meas, base, al, x0, bands, sections, events, before, results, combo, sig, check_runs,
                     getattr(backend, "name", "backend"), getattr(backend, "n_sims", 0) - n0, backend.wheel_radius_m,
                     runner_up, pair, rule, family_alternative(results, family) if combo is None and not calib else None,
                     {"stage1": family, "stage2": family2, "track_stage1": track1, "track_stage2": track2}, calib,
                     floor_density=floor, mode_hz=mode_hz, param_tolerance=param_tolerance, unsimulated=unsimulated)


WHEEL_FIXED = ("wheel_polygon", "wheel_flat")
CALIBRATION_MIN_SCORE = 0.01  # the conditional stage's own floor for a ranked candidate (``cond`` above)


def is_calibration(c: CandidateResult, tolerance: float, floor_density: float, mode_hz: float | None) -> bool:
    """The candidate only retunes the first bending mode the user's model already has (``mode_hz``), by less
    than the model's parameter tolerance: a car-body bending frequency f = (4.730/L)²·sqrt(EI/mu) goes with
    sqrt(EI/mu), two quantities each known to about ±15 % (and with the payload), so a retune within
    ±``tolerance`` is model calibration, not an unmodelled effect (the same bound as
    :func:`tolerance_factor`). Because the bending peak is a narrow resonance (zeta ~0.02), a retune of a
    few percent moves its bands by many dB and removes much of the band distance: such a calibration can
    outscore a true effect whose bands sit elsewhere (a soft track's P2 region above 14 Hz, a payload's
    rigid band), although it is no answer to "what is the model missing"."""
    return (c.key == "flexible_modes" and mode_hz is not None and bool(c.params)
            and tolerance_factor(c.key, c.params, tolerance, floor_density, mode_hz) < 0.5)


def calibration_order(results: list[CandidateResult], runner_up: list[dict], tolerance: float, floor_density: float,
                      mode_hz: float | None) -> dict:
    """Move a within-tolerance bending retune (:func:`is_calibration`) that came first down the ranking, in
    place: the candidates that the conditional stage (given the retune, i.e. on the calibrated model) fitted
    *beyond* the model's tolerance (runner-up ``tolerance_factor`` >= 0.5) with a score above
    CALIBRATION_MIN_SCORE go first, in their conditional order, then the retune, then the rest as they
    were. Nothing moves when no such candidate exists (the gap is then calibration only). The caller then
    names the new first alone and places no rigid-body family alternative from the first stage: that
    stage saw the uncalibrated model, the conditional one already shared the family's score by the same
    physics (:func:`rigid_family` given the retune). Returns the evidence ({} when not applied)."""
    if not results or not is_calibration(results[0], tolerance, floor_density, mode_hz):
        return {}
    fitted = sorted((u for u in runner_up if u.get("fitted")), key=lambda u: -float(u.get("score", 0.0)))
    ahead = [u["key"] for u in fitted if float(u.get("tolerance_factor", 0.0)) >= 0.5
             and float(u.get("score", 0.0)) > CALIBRATION_MIN_SCORE]
    if not ahead:
        return {}
    calib = results[0]
    by = {r.key: r for r in results}
    rest = [r for r in results if r.key not in ahead and r.key != calib.key]
    results[:] = [*[by[k] for k in ahead if k in by], calib, *rest]
    note = (f"calibration: the model's own bending mode retuned to {calib.params.get('f_hz', float('nan')):.2f} Hz "
            f"(within ±{100 * tolerance:.0f} % of {mode_hz:.2f} Hz) is model uncertainty; given it, "
            f"{', '.join(ahead)} fitted beyond tolerance")
    calib.evidence_against.append(note)
    results[0].evidence_for.append(note)
    return {"key": calib.key, "f_hz": float(calib.params.get("f_hz", float("nan"))), "model_mode_hz": mode_hz,
            "ahead": ahead}


def line_credit(lines: LineObjective, coherent: CoherentLines, band: dict[str, float],
                sims: dict[str, Recording]) -> dict[str, float]:
    """Shrink credited to each candidate: its band-level one (``band``), and for a wheel defect, when the
    measured order spectrum has a line the model lacks (``lines.seen``, ``coherent.seen``), the larger of
    that and the share of the wheel-order line distance (:class:`fit.LineObjective`; of the coherent
    residual lines, :class:`fit.CoherentLines`) that it removes *beyond* what the best of the other fitted
    candidates (``sims``) removes of it.

    A polygon or a flat is one line or a comb in one or a few of the ~25 bands: the band distance hardly
    moves with it (seed 8888: oracle shares -1.5 to 2.7 % for five polygons ranked behind rescalings),
    the line table is what sees it. But a vehicle-fixed source can put a line at a wheel order too: a
    bending mode missing from the model, at a frequency that is an integer order at this speed
    (f·2·pi·r/v = N), raises the same entry; the fitted mode then explains that line (at the centre and
    the ends, where its antinodes are) as well as or better than a polygon on one wheelset (strongest
    over its own bogie), and the line is no evidence for the wheel. Rescalings of the transmission move a
    line and its neighbourhood alike and explain ~0 of it."""
    out = dict(band)
    for obj in (lines, coherent):
        if not obj.seen:
            continue
        red = {k: obj.reduction(s) for k, s in sims.items()}
        other = max([0.0, *[v for k, v in red.items() if k not in WHEEL_FIXED]])
        out = {k: max(b, red[k] - other) if k in WHEEL_FIXED and k in red else b for k, b in out.items()}
    return out


def family_order(f_payload: float, f_suspension: float, red_payload: float, red_suspension: float) -> tuple[float, float]:
    """Which member of the rigid-body family gets the family's higher share: the physics factors
    (:func:`rigid_family`: k ≈ c and the bending shift) weighted by what each member's own fit removes of
    the gap, f·max(red, 0). The shares themselves stay the physics' (the family's score relative to the
    other candidates does not change); only their order can swap. When the physics is undecided (a
    suspension fit at the edge of payload-like, w ≈ 0.5: factors within a few percent) the member whose
    fit explains more decides, and a payload's one parameter that removes more than the suspension's two
    is the more parsimonious explanation (dev forced draw 7/110: payload x1.45 fitted alone removes 0.49,
    the suspension k x0.75 / c x0.56 0.32, w 0.48: ranked suspension). When the physics is decided
    (factors 0.25 + 0.75·w apart by up to 4x) the fit must differ by as much to swap them: the 1-D payload
    fit is biased by the ±15 % model error of the bending frequency it also moves, so it is not the judge
    alone."""
    hi, lo = max(f_payload, f_suspension), min(f_payload, f_suspension)
    if f_payload * max(red_payload, 0.0) >= f_suspension * max(red_suspension, 0.0):
        return hi, lo
    return lo, hi


def _apply_family(ctx: Context, by_key: dict[str, CandidateResult], bending_informative: bool) -> dict:
    """Stage-1 arbitration of the rigid-body family (:func:`rigid_family`): scale the ranking scores of
    payload and suspension when both were fitted; returns the evidence (empty when not applied)."""
    p, s = by_key.get("payload"), by_key.get("suspension")
    if p is None or s is None or not p.params or not s.params:
        return {}
    reaction = (None if bending_informative
                else bogie_reaction_db(ctx, p.fit_distance_after_db, float(p.params.get("mass_scale", 1.0))))
    fam = rigid_family(ctx, float(s.params.get("k_scale", 1.0)), float(s.params.get("c_scale", 1.0)),
                       bending_informative, reaction)
    top = max(p.score, s.score)  # one rigid-mode gap, two explanations: the physics shares the family's score
    fp, fs = family_order(fam["factor_payload"], fam["factor_suspension"], p.fit_reduction, s.fit_reduction)
    fam["order_by_fit"] = bool((fp, fs) != (fam["factor_payload"], fam["factor_suspension"]))
    p.score = top * fp
    s.score = top * fs
    note = (f"rigid-body family: suspension fitted k x{s.params.get('k_scale', 1.0):.2f}, c x{s.params.get('c_scale', 1.0):.2f} "
            f"(payload-like {fam['equivalent']:.2f}: M_eq = 1/sqrt(k·c) = {fam['mass_eq']:.2f}); bending peak moved "
            f"{fam['bend']:+.3f} (log), payload predicts {fam['predicted']:+.3f}: weight of payload {fam['w_payload']:.2f}")
    (p.evidence_for if fam["w_payload"] > 0.5 else p.evidence_against).append(note)
    (s.evidence_for if fam["w_payload"] <= 0.5 else s.evidence_against).append(note)
    return fam


TRACK_RIVALS = ("payload", "suspension", "sensor_noise")  # rescalings that cannot move a resonance above the rigid band
P2_SNR = 4.0  # a band is vibration-dominated when the model's power is > 4x (6 dB) its sensor-noise floor's
P2_MIN_GAP_DB = 1.5  # rms gap (dB) over those bands below which there is nothing there to arbitrate


def p2_bands(ctx: Context, floor_density: float, mode_hz: float | None) -> np.ndarray:
    """Mask (npos, nb) of the objective's vertical one-third-octave bands (fitting part) above the rigid
    band and the first bending mode (lower band edge >= max(14 Hz, 1.3 x the model's bending frequency):
    10.5 Hz ±15 % in the reference model) where the user's model's vibration stands > 6 dB above its
    sensor-noise floor (``floor_density``, (m/s²)/√Hz; bands at the floor carry the floor, not the
    vehicle). Between these edges lies the wheelset-on-track (P2) region."""
    f_lo = max(14.0, 1.3 * mode_hz) if mode_hz else 14.0
    floor = floor_density**2 * (ctx.obj.hi - ctx.obj.lo)  # (nb,)
    return (ctx.obj.lo[None, :] >= f_lo) & (ctx.p0[:, :, -1] > P2_SNR * floor[None, :])


def track_family(ctx: Context, sims: dict[str, Recording], floor_density: float, mode_hz: float | None) -> dict:
    """Soft track against payload / suspension / sensor noise, by where the fitted change lies.

    The track spring k_t is under every wheelset: the wheelset's vertical response to the rail,
    H_w(ω) = (k_t + iω·c_t) / (k_t + k_1 - ω²·m_w + iω·c_t) (primary k_1 above, bogie nearly still at
    these frequencies), multiplies the input of every wheelset alike, so a k_t change multiplies the
    car-body spectrum at *every* position by |H_w(s·k_t)/H_w(k_t)|²: a resonance moved with
    f_P2 ≈ sqrt((k_t + k_1)/m_w)/2π (46 Hz in the reference model; 18-25 Hz at x0.16-0.3), an excess
    below the model's P2 and a deficit above it, vertical only, *above* the rigid band. Nothing in the
    rigid-body family does that: above the rigid modes the car body is driven through the secondary
    damper, a = c_2·s·z_bogie / (M·m_c), so a payload M or a suspension scale changes the spectrum there by
    a constant factor (c/M)² (-20·log10 M dB, 20·log10 c dB; reference model: flat within 0.5 dB over
    16-100 Hz at the bogies), and a sensor-noise floor changes only the bands where the model's vibration
    is at the floor. So on the vibration-dominated bands above the rigid band (:func:`p2_bands`) the
    share of the gap G = meas/model (dB) each fitted candidate explains, e = 1 - Σ(G - Δ)² / ΣG² with
    Δ = fitted/model (dB), says which one changes the spectrum where the gap is.

    Weight of the track ``w`` = [the track explains > 50 % there] × [> 25 points more than the best
    rival] × [a gap there: rms > P2_MIN_GAP_DB]; applied (by the caller) only when w > 0.5, i.e. when the
    physics speaks for the track: the track and the best-scored rival share the higher score,
    0.25 + 0.75·w / 0.25 + 0.75·(1 - w), as in :func:`rigid_family`.
    """
    mask = p2_bands(ctx, floor_density, mode_hz)
    out: dict = {"n_bands": int(mask.sum()), "w_track": 0.0, "explained": {}}
    if mask.sum() < 2 or "track_stiffness" not in sims:
        return out
    g = 10 * np.log10(ctx.obj.pm[:, :, -1] / np.maximum(ctx.p0[:, :, -1], 1e-30))[mask]
    g2 = float(np.sum(g**2))
    out["gap_rms_db"] = float(np.sqrt(np.mean(g**2)))
    if g2 <= 0:
        return out
    for key, sim in sims.items():
        dl = 10 * np.log10(np.maximum(ctx.obj.powers(sim)[:, :, -1], 1e-30) / np.maximum(ctx.p0[:, :, -1], 1e-30))[mask]
        out["explained"][key] = float(1 - np.sum((g - dl) ** 2) / g2)
    e_t = out["explained"]["track_stiffness"]
    e_r = max([v for k, v in out["explained"].items() if k != "track_stiffness"], default=0.0)
    w = _sig((e_t - 0.5) / 0.1) * _sig((e_t - e_r - 0.25) / 0.08) * _sig((out["gap_rms_db"] - P2_MIN_GAP_DB) / 0.4)
    out.update({"w_track": float(w), "e_track": e_t, "e_rival": float(e_r),
                "factor_track": 0.25 + 0.75 * w, "factor_rival": 0.25 + 0.75 * (1 - w)})
    return out


def _apply_track_family(ctx: Context, by_key: dict[str, CandidateResult], floor_density: float,
                        mode_hz: float | None, param_tolerance: float) -> dict:
    """Stage-1 arbitration of :func:`track_family`: when the fitted track (beyond the parameter tolerance)
    explains the vibration-dominated P2 bands and a rival does not, the track takes the higher score."""
    t = by_key.get("track_stiffness")
    rivals = [by_key[k] for k in TRACK_RIVALS if k in by_key and by_key[k].sim is not None and by_key[k].params]
    if t is None or t.sim is None or not t.params or not rivals:
        return {}
    if tolerance_factor(t.key, t.params, param_tolerance) < 0.5:
        return {}
    sims = {r.key: r.sim for r in rivals if r.sim is not None}  # all of them (filtered above); for the type
    fam = track_family(ctx, {t.key: t.sim, **sims}, floor_density, mode_hz)
    if fam["w_track"] <= 0.5:
        return fam
    top = max([t.score, *[r.score for r in rivals]])
    t.score = max(t.score, top * fam["factor_track"])
    for r in rivals:
        r.score = min(r.score, top * fam["factor_rival"])
    note = (f"P2 region ({fam['n_bands']} vibration-dominated vertical bands above the rigid band, gap rms "
            f"{fam['gap_rms_db']:.1f} dB): the fitted track explains {100 * fam['e_track']:.0f} %, the best of payload / "
            f"suspension / sensor noise {100 * fam['e_rival']:.0f} % (they change it by a constant factor or not at all): "
            f"weight of the track {fam['w_track']:.2f}")
    t.evidence_for.append(note)
    for r in rivals:
        r.evidence_against.append(note)
    return fam


def _track_family_stage2(ctx2: Context, stage2: list[tuple], fam_red: float | None, fac2: dict,
                         mode_hz: float | None, param_tolerance: float, floor: float) -> tuple[dict, dict]:
    """The same arbitration given the best effect (conditional stage): returns per-key score factors
    (track up to the best rival's conditional score, rivals down) and the evidence."""
    by = {r.key: (ev, fr, red2) for r, ev, fr, red2 in stage2}
    if "track_stiffness" not in by or not any(k in by for k in TRACK_RIVALS):
        return {}, {}
    t_fr = by["track_stiffness"][1]
    if not t_fr.params or tolerance_factor("track_stiffness", t_fr.params, param_tolerance) < 0.5:
        return {}, {}
    rivals = [k for k in TRACK_RIVALS if k in by and by[k][1].params]
    fam = track_family(ctx2, {"track_stiffness": t_fr.sim, **{k: by[k][1].sim for k in rivals}},
                       noise_floor_density(ctx2), mode_hz)
    if fam["w_track"] <= 0.5 or not rivals:
        return {}, fam

    def pre(k: str) -> float:
        ev, fr, red2 = by[k]
        red = fam_red if (fam_red is not None and k in FAMILY) else red2
        return _score(red, ev.score) * tolerance_factor(k, fr.params, param_tolerance, floor, mode_hz) * fac2.get(k, 1.0)

    scores = {k: pre(k) for k in ["track_stiffness", *rivals]}
    top = max(scores.values())
    fac = {}
    st = scores["track_stiffness"]
    if st > 0:
        fac["track_stiffness"] = max(1.0, top * fam["factor_track"] / st)
    for k in rivals:
        if scores[k] > 0:
            fac[k] = min(1.0, top * fam["factor_rival"] / scores[k])
    return fac, fam


ALTERNATIVE_SHARE = 0.6  # the other family member explains >= 60 % of what the best one does, alone


def family_alternative(results: list[CandidateResult], family: dict | None = None) -> str | None:
    """The other member of the rigid-body family when the best is one of them: the most likely other
    explanation of the same gap (a mass M and a suspension k = c = 1/M are one gap), ranked second when
    no second effect is named.

    - Best suspension: payload when the suspension fit is *payload-like* (``family["equivalent"]`` of
      :func:`rigid_family` >= 0.5: k and c scaled alike), since that fit is itself the payload
      explanation of the rigid band (M_eq = 1/sqrt(k·c)); a fit with k and c scaled unequally is no
      payload's, however much of the same gap the payload's own 1-D fit takes, *unless* that one
      parameter takes at least as much as the suspension's two (parsimony: the unequal k/c is then
      within what the model's ±15 % on each and the fit allow; seed 7 case 34, payload x1.44 fitted as
      k x0.78, c x0.54 with the payload's fit taking 0.54 against 0.50). (The 1-D fit is not the judge
      otherwise: it also moves the bending mode, whose frequency the model knows only to ±15 %; the
      same uncertainty is why the bending vote orders the two but does not exclude one.)
    - Best payload: suspension when, fitted alone, it explains most of the same gap (>= ALTERNATIVE_SHARE
      of the payload's reduction; with two parameters it can always reproduce a mass change)."""
    if not results or results[0].key not in FAMILY:
        return None
    other = next((r for r in results if r.key in FAMILY and r.key != results[0].key), None)
    if other is None or not other.params or results[0].fit_reduction <= 0:
        return None
    if results[0].key == "suspension":
        alike = (family or {}).get("equivalent", 0.0) >= 0.5
        return other.key if alike or other.fit_reduction >= results[0].fit_reduction else None
    return other.key if other.fit_reduction >= ALTERNATIVE_SHARE * results[0].fit_reduction else None


def _clean(params: dict) -> dict:
    out: dict = {}
    for k, v in params.items():
        if isinstance(v, dict):
            out[k] = _clean(v)
        elif isinstance(v, (float, np.floating)):
            out[k] = float(v)
        elif isinstance(v, (int, np.integer)):
            out[k] = int(v)
        else:
            out[k] = v
    return out
