"""The rigid-body family's alternative (diagnosis.diagnose.family_alternative, docs/notes/gap.md,
session 7): which other explanation of a rigid-mode gap is ranked second when no second effect is
named. The physics it rests on: a car-body mass M is exactly a secondary suspension with k and c both
scaled by 1/M (m·z'' + c·(z' - u') + k·(z - u) = 0 divided by M), so only a suspension fitted with k and c
scaled alike (k ≈ c) is a payload's explanation of the same gap; one with k and c scaled unequally is not."""

from __future__ import annotations

import numpy as np

from comfort_nodes.diagnosis.diagnose import CandidateResult, family_alternative, rigid_family


def _res(key: str, red: float, params: dict) -> CandidateResult:
    return CandidateResult(key, key, "vehicle", 0.5, [], [], params, 1.0, 1.0 - red, red, red, None)


def _family(k: float, c: float) -> dict:
    # bending uninformative (the 0.65 prior): only the k ≈ c part of the evidence matters here
    return rigid_family(None, k, c, bending_informative=False)  # type: ignore[arg-type]


def test_payload_like_suspension_ranks_payload_second_even_when_payloads_own_fit_is_weaker() -> None:
    # k x0.68, c x0.75: M_eq = 1/sqrt(k c) = 1.40, a payload's gap; the payload's 1-D fit took only 0.32
    # of 0.57 (it also moved a bending mode the model knows to ±15 %), below the 60 % share
    fam = _family(0.68, 0.75)
    assert fam["equivalent"] > 0.9 and abs(fam["mass_eq"] - 1 / np.sqrt(0.68 * 0.75)) < 1e-12
    res = [_res("suspension", 0.57, {"k_scale": 0.68, "c_scale": 0.75}), _res("track_stiffness", 0.01, {"scale": 6.0}),
           _res("payload", 0.32, {"mass_scale": 1.21})]
    assert family_alternative(res, fam) == "payload"


def test_unequal_suspension_change_is_no_payload_however_much_the_payload_fit_takes() -> None:
    # k x0.61 with c unchanged: not a mass change (a mass scales k/m and c/m alike); the payload's
    # fit taking 0.23 of 0.32 (> 60 %) must not push the real second effect to third
    fam = _family(0.61, 1.02)
    assert fam["equivalent"] < 0.05
    res = [_res("suspension", 0.315, {"k_scale": 0.61, "c_scale": 1.02}),
           _res("wheel_polygon", 0.06, {"wheelset": 0, "order": 2, "amplitude_m": 1.8e-4}),
           _res("payload", 0.231, {"mass_scale": 1.30})]
    assert family_alternative(res, fam) is None


def test_payload_fitting_as_well_alone_is_the_alternative_to_an_unequal_suspension_fit() -> None:
    # seed 7 case 34 (dev): payload x1.44 fitted as a suspension k x0.78, c x0.54 (not payload-like: c/k =
    # 0.69), while the payload's one parameter took 0.536 of the gap against the suspension's two 0.503
    fam = _family(0.78, 0.54)
    assert fam["equivalent"] < 0.5
    res = [_res("suspension", 0.503, {"k_scale": 0.78, "c_scale": 0.54}),
           _res("flexible_modes", 0.336, {"f_hz": 9.6, "zeta": 0.022}), _res("payload", 0.536, {"mass_scale": 1.27})]
    assert family_alternative(res, fam) == "payload"


def test_payload_first_keeps_the_share_rule() -> None:
    res = [_res("payload", 0.4, {"mass_scale": 1.4}), _res("suspension", 0.3, {"k_scale": 0.7, "c_scale": 0.7})]
    assert family_alternative(res, _family(0.7, 0.7)) == "suspension"  # 0.3 >= 0.6 x 0.4
    res[1] = _res("suspension", 0.2, {"k_scale": 0.7, "c_scale": 0.7})
    assert family_alternative(res, _family(0.7, 0.7)) is None  # 0.2 < 0.24
    assert family_alternative([_res("wheel_flat", 0.5, {"depth_m": 2e-3})]) is None


def test_within_tolerance_runner_up_is_not_ranked_second() -> None:
    """Diagnosis.ranking: the pair tried but not named takes the second place only when its second is
    beyond model tolerance; a within-tolerance rescaling (suspension k x1.0, c x1.25 after a conicity fit,
    dev seed 7 case 10) leaves the second place to the tolerance-weighted conditional order."""
    from comfort_nodes.diagnosis.diagnose import Diagnosis

    d = object.__new__(Diagnosis)
    d.candidates = [_res("conicity", 0.5, {"scale": 0.3}), _res("track_stiffness", 0.1, {"scale": 0.2}),
                    _res("suspension", 0.2, {"k_scale": 1.0, "c_scale": 1.25})]
    d.combination, d.alternative = None, None
    d.pair = _res("conicity+suspension", 0.6, {})
    d.pair_rule = {"beyond_tolerance": False, "named": False}
    assert d.ranking[:2] == ["conicity", "track_stiffness"]
    d.pair_rule = {"beyond_tolerance": True, "named": False}  # e.g. rejected on a held-out part only
    assert d.ranking[:2] == ["conicity", "suspension"]
