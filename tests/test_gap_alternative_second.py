"""The second place of the ranking the benchmark scores (diagnosis.diagnose: Diagnosis.ranking,
effect_ahead_of_alternative, bending_retune_down; docs/notes/gap.md, session 11).

- The rigid-body family's alternative (a mass M is a suspension k = c = 1/M) is another reading of the
  *first* place; when the conditional stage, given the best, finds it only a within-tolerance rescaling and
  fits another candidate beyond tolerance with a higher score, that candidate is the second effect's
  evidence and goes second.
- Behind a suspension fit, the model's own bending mode retuned *down* is a payload's fingerprint (a mass
  moves the bending by sqrt(1/M), a suspension does not).
- With nothing named, what the model lacks ranks before what only recalibrates it.

The runner-up tables are those the diagnosis recorded in the cases named (benchmark generator, spent
seeds; truth known)."""

from __future__ import annotations

from comfort_nodes.diagnosis.diagnose import CandidateResult, Diagnosis, effect_ahead_of_alternative


def _ru(key: str, tol: float, score: float, red: float) -> dict:
    return {"key": key, "signature_score": 0.3, "fitted": True, "reduction": red, "tolerance_factor": tol,
            "family_factor": 1.0, "score": score, "params": {}}


def _diag(cands: list, runner_up: list[dict], alternative: str | None = None,
          pair_key: str | None = None) -> Diagnosis:
    res = [CandidateResult(k, k, "", 0.3, [], [], p, 1.0, 1.0, 0.0, sc, None) for k, sc, p in cands]
    pair = CandidateResult(pair_key, pair_key, "combination", 0.3, [], [], {}, 1.0, 1.0, 0.0, 0.0, None) if pair_key else None
    return Diagnosis(None, None, None, 0.0, None, None, None, {}, res, None, {}, [], "test",  # type: ignore[arg-type]
                     runner_up=runner_up, pair=pair, pair_rule={"beyond_tolerance": False, "named": False} if pair else {},
                     alternative=alternative, mode_hz=10.5, floor_density=1e-3)


def test_flat_left_behind_a_suspension_goes_ahead_of_the_payload_reading() -> None:
    # blind 90909 case 12: suspension k x0.52, c x0.48 + a 2.5 mm flat; given the suspension the payload is
    # a within-tolerance rescale (0.32) and the flat removes 13 % of the rest beyond tolerance
    ru = [_ru("wheel_flat", 1.0, 0.0936, 0.13), _ru("payload", 0.321, 0.0236, 0.145),
          _ru("wheel_polygon", 1.0, 0.0229, 0.041), _ru("sensor_noise", 0.554, 0.0367, 0.134),
          _ru("track_stiffness", 1.0, 0.0192, 0.038)]
    assert effect_ahead_of_alternative(ru, "payload") == "wheel_flat"


def test_alternative_beyond_tolerance_given_the_best_keeps_second_place() -> None:
    # dev seed 5 case 7: payload and suspension both hidden; given the suspension the payload is still
    # fitted beyond tolerance (0.84), so it is evidence in its own right, whatever scores higher
    ru = [_ru("payload", 0.838, 0.0714, 0.125), _ru("flexible_modes", 0.918, 0.1496, 0.343),
          _ru("conicity", 0.571, 0.0082, 0.032), _ru("track_stiffness", 1.0, 0.0048, 0.011)]
    assert effect_ahead_of_alternative(ru, "payload") is None


def test_payload_hidden_alone_keeps_second_place_when_nothing_is_left() -> None:
    # blind 90909 case 6: payload alone ranked suspension first; given it, nothing beyond tolerance scores
    # above the conditional ranking's floor (0.01)
    ru = [_ru("payload", 0.159, 0.0, 0.0), _ru("conicity", 0.249, 0.0006, 0.005),
          _ru("track_stiffness", 1.0, 0.0016, 0.003)]
    assert effect_ahead_of_alternative(ru, "payload") is None
    assert effect_ahead_of_alternative([], "payload") is None  # no conditional stage (nothing named)


def test_nothing_named_ranks_what_the_model_lacks_before_recalibrations() -> None:
    # spent blind 90909 case 9: an order-8 polygon (0.4 % of the band distance) alone; nothing reaches the
    # naming floor 0.02, and the model's own 10.5 Hz bending mode retuned to 9.82 Hz (-6.7 %, within the
    # ±20 % tolerance), a 5 % payload and a 10 % damping change scored above the polygon
    d = _diag([("flexible_modes", 0.0172, {"f_hz": 9.8175, "zeta": 0.0252}), ("payload", 0.0046, {"mass_scale": 1.0505}),
               ("suspension", 0.0033, {"k_scale": 1.0, "c_scale": 0.9027}),
               ("wheel_polygon", 0.0016, {"wheelset": 2, "order": 8, "amplitude_m": 3e-4}),
               ("track_stiffness", 0.0009, {"scale": 1.1794}), ("long_wavelength", 0.0, {})], [])
    assert d.identified == []
    assert d.ranking[:2] == ["wheel_polygon", "flexible_modes"]
    assert len(d.ranking) == 6 and len(set(d.ranking)) == 6


def test_bending_retune_down_behind_a_suspension_is_the_payloads_second_place() -> None:
    # blind 11235 case 49 (suspension k x2.13, c x0.40 + payload x1.63): given the suspension the payload's own
    # fit removes 3 % of the rest, the model's 10.5 Hz bending mode retuned down to 8.25 Hz 48 %: a mass moves
    # the bending by sqrt(1/M) (1.63 -> 8.2 Hz), a suspension change does not; ranked suspension, flexible
    ru = [_ru("flexible_modes", 0.841, 0.1908, 0.478), _ru("payload", 0.172, 0.0023, 0.029),
          _ru("track_stiffness", 1.0, 0.0017, 0.003)]
    ru[0]["params"] = {"f_hz": 8.25, "zeta": 0.0106}
    d = _diag([("suspension", 0.1818, {"k_scale": 1.28, "c_scale": 0.35}), ("flexible_modes", 0.076, {"f_hz": 8.08}),
               ("track_stiffness", 0.0082, {"scale": 6.0}), ("payload", 0.0455, {"mass_scale": 1.09})], ru, None,
              "suspension+flexible_modes")
    assert d.ranking[:3] == ["suspension", "payload", "flexible_modes"]
    ru[0]["params"] = {"f_hz": 12.4, "zeta": 0.0106}  # retuned *up*: no mass does that; the order stays
    assert d.ranking[:2] == ["suspension", "flexible_modes"]


def test_bending_retune_counts_for_the_payload_against_a_rival() -> None:
    # blind 24680 case 17, payload x1.68 alone ranked suspension first (k x0.54, c x0.44), payload the family's
    # alternative: given the suspension the payload itself is within tolerance (0.0004), but the retune of the
    # bending mode to 8.62 Hz (0.088) is its fingerprint and outscores the order-1 line a polygon takes (0.056)
    ru = [_ru("payload", 0.163, 0.0004, 0.006), _ru("flexible_modes", 0.651, 0.0883, 0.286),
          _ru("wheel_polygon", 1.0, 0.0557, 0.104), _ru("track_stiffness", 1.0, 0.0022, 0.004)]
    ru[1]["params"] = {"f_hz": 8.625, "zeta": 0.027}
    assert effect_ahead_of_alternative(ru, "payload") == "flexible_modes"  # the retune alone, not as the payload's
    assert effect_ahead_of_alternative(ru, "payload", fingerprint=0.0883) is None
    d = _diag([("suspension", 0.4957, {"k_scale": 0.54, "c_scale": 0.44}), ("flexible_modes", 0.0251, {"f_hz": 8.5}),
               ("wheel_polygon", 0.0002, {"order": 1}), ("payload", 0.315, {"mass_scale": 1.64})], ru, "payload",
              "suspension+flexible_modes")
    assert d.ranking[:2] == ["suspension", "payload"]


def test_named_pair_suspension_and_bending_retune_down_reads_as_payload() -> None:
    # fresh blind 46464 case 14 (session 14; payload x1.57 and suspension k x0.56 both hidden): the pair named
    # suspension (k x0.57) + the model's own 10.5 Hz bending mode retuned to 7.75 Hz; a suspension change
    # leaves the bending in place, a car-body mass M lowers it by sqrt(1/M): (10.5/7.75)² = 1.84
    from comfort_nodes.diagnosis.report import _retune_as_payload

    ru = [_ru("payload", 0.988, 0.0913, 0.12), _ru("flexible_modes", 0.961, 0.1576, 0.35),
          _ru("track_stiffness", 0.322, 0.0002, 0.0)]
    ru[1]["params"] = {"f_hz": 7.75, "zeta": 0.025}
    d = _diag([("suspension", 0.30, {"k_scale": 0.57, "c_scale": 1.0}), ("flexible_modes", 0.05, {"f_hz": 7.75}),
               ("payload", 0.04, {"mass_scale": 1.42}), ("track_stiffness", 0.001, {"scale": 1.1})], ru)
    flex = {"f_hz": 7.75, "zeta": 0.025}
    d.combination = CandidateResult("suspension+flexible_modes", "s + f", "combination", 0.3, [], [],
                                    {"suspension": {"k_scale": 0.57, "c_scale": 1.0}, "flexible_modes": flex},
                                    1.0, 0.6, 0.4, 0.16, None)
    assert d.identified == ["suspension", "flexible_modes"]
    assert d.ranking[:3] == ["suspension", "payload", "flexible_modes"]
    text = _retune_as_payload(d)
    assert "7.75 Hz instead of 10.50 Hz" in text and "x1.84 heavier" in text
    flex["f_hz"] = 12.4  # retuned *up*: no mass does that; the pair's order stays
    assert d.ranking[:2] == ["suspension", "flexible_modes"] and _retune_as_payload(d) == ""
    flex["f_hz"] = 7.75
    d.mode_hz = None  # the model has no bending mode: a fitted mode is a missing one, not a retune
    assert d.ranking[:2] == ["suspension", "flexible_modes"]
