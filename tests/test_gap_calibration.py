"""A within-tolerance retune of the model's own bending mode is calibration, not an effect
(diagnosis.diagnose.calibration_order, docs/notes/gap.md session 9).

Physics: the first free-free bending frequency f = (4.730/L)²·sqrt(EI/mu) depends on a bending stiffness
and a mass per length the model knows to about ±15 % each (and the payload moves it by sqrt(1/M)), so a
fitted shift within the parameter tolerance (±20 %) is ordinary model uncertainty. The bending peak is a
narrow resonance: shifted by a few percent it moves its bands by many dB, so that calibration can remove
more of the band distance than a true effect acting in other bands (a soft track above 14 Hz). The rule
ranks first what the conditional stage (given the retune) fits beyond the tolerance."""

from __future__ import annotations

from comfort_nodes.diagnosis.diagnose import CandidateResult, calibration_order, is_calibration


def _res(key: str, red: float, params: dict, score: float | None = None) -> CandidateResult:
    return CandidateResult(key, key, "vehicle", 0.5, [], [], params, 1.0, 1.0 - red, red,
                           red if score is None else score, None)


def _ru(key: str, score: float, tol: float) -> dict:
    return {"key": key, "signature_score": 0.5, "fitted": True, "reduction": score, "tolerance_factor": tol,
            "family_factor": 1.0, "score": score, "params": {}}


def _case() -> tuple[list[CandidateResult], list[dict]]:
    # 10.5 Hz model mode retuned to 9.0 Hz (-14 %): the soft-track miss of forced draw 5/102 (dev seed)
    res = [_res("flexible_modes", 0.28, {"f_hz": 9.0, "zeta": 0.03}, 0.057),
           _res("suspension", 0.12, {"k_scale": 0.85, "c_scale": 1.14}, 0.027),
           _res("sensor_noise", 0.09, {"density_mps2_rthz": 1.8e-4}, 0.009),
           _res("track_stiffness", 0.013, {"scale": 0.41}, 0.010)]
    ru = [_ru("suspension", 0.035, 0.51), _ru("sensor_noise", 0.020, 0.22), _ru("track_stiffness", 0.017, 1.0),
          {"key": "conicity", "signature_score": 0.02, "fitted": False}]
    return res, ru


def test_retune_within_tolerance_is_calibration_and_a_missing_mode_is_not() -> None:
    assert is_calibration(_res("flexible_modes", 0.3, {"f_hz": 9.0, "zeta": 0.03}), 0.2, 0.0, 10.5)
    # -24 %: beyond the ±20 % tolerance, an effect (a mode that is really off, or a payload's shift)
    assert not is_calibration(_res("flexible_modes", 0.3, {"f_hz": 8.0, "zeta": 0.03}), 0.2, 0.0, 10.5)
    # the model has no mode (rigid car body): the fitted mode is missing, the effect itself
    assert not is_calibration(_res("flexible_modes", 0.3, {"f_hz": 10.4, "zeta": 0.03}), 0.2, 0.0, None)
    assert not is_calibration(_res("suspension", 0.3, {"k_scale": 1.05, "c_scale": 1.0}), 0.2, 0.0, 10.5)


def test_conditional_beyond_tolerance_candidates_go_first_then_the_retune() -> None:
    res, ru = _case()
    ev = calibration_order(res, ru, 0.2, 0.0, 10.5)
    assert ev["ahead"] == ["suspension", "track_stiffness"]  # sensor noise: within its ±30 % floor tolerance
    assert [r.key for r in res] == ["suspension", "track_stiffness", "flexible_modes", "sensor_noise"]
    assert any("calibration" in s for s in res[2].evidence_against)


def test_nothing_moves_without_a_beyond_tolerance_conditional_candidate_or_a_retune_first() -> None:
    res, ru = _case()
    ru = [u for u in ru if u["key"] != "suspension" and u["key"] != "track_stiffness"]
    assert calibration_order(res, ru, 0.2, 0.0, 10.5) == {}
    assert res[0].key == "flexible_modes"
    res, ru = _case()
    res[0].params = {"f_hz": 7.5, "zeta": 0.03}  # -29 %: an effect, kept first
    assert calibration_order(res, ru, 0.2, 0.0, 10.5) == {} and res[0].key == "flexible_modes"
    res, ru = _case()
    res.insert(0, res.pop(3))  # the track first: the rule does not touch a ranking it has no business with
    before = [r.key for r in res]
    assert calibration_order(res, ru, 0.2, 0.0, 10.5) == {} and [r.key for r in res] == before
