"""Behind the named effect, a runner-up that only rescales something the model has, within the pair rule's
±35 %, is calibration: the candidates fitted beyond tolerance on the residual rank ahead of it
(diagnosis.diagnose.calibration_last, docs/notes/gap.md session 10).

Physics: once the first effect is fitted, the residual is mostly model-form noise, and one effective scale
absorbs the errors of several parameters, each known to about ±15 %. The pair rule bounds a runner-up's
rescaling at ±35 %. A rescaling takes a little of that noise at every position and band. A narrow bending
resonance (zeta ~0.02) retuned by a few percent moves its bands by many dB. A second effect, by contrast,
acts in a few bands (a soft track's P2 region, a polygon's line). So the rescaling outscores the effect,
although it names something to recalibrate, not a missing effect. The blind pattern of session 9 (spent
seeds): sensor noise first, the model's bending mode retuned second, the soft track third. Synthetic results,
no simulation."""

from __future__ import annotations

from comfort_nodes.diagnosis.diagnose import (
    CandidateResult,
    Diagnosis,
    calibration_last,
    is_runner_up_calibration,
)


def _res(key: str, score: float) -> CandidateResult:
    return CandidateResult(key, key, "vehicle", 0.5, [], [], {"x": 1.0}, 1.0, 1.0 - score, score, score, None)


def _ru(key: str, score: float, tol: float, params: dict) -> dict:
    return {"key": key, "signature_score": 0.4, "fitted": True, "reduction": score, "tolerance_factor": tol,
            "family_factor": 1.0, "score": score, "params": params}


def _diag(f_retune: float = 8.8, mode_hz: float | None = 10.5, track_score: float = 0.004,
          c_scale: float = 1.25) -> Diagnosis:
    # sensor noise first (named alone); given it, the model's 10.5 Hz mode retuned to 8.8 Hz (-16 %) removes
    # most of what is left, a suspension c x1.25 (within ±35 %) some, a soft track x0.25 (beyond) a little
    res = [_res("sensor_noise", 0.5), _res("flexible_modes", 0.05), _res("suspension", 0.02),
           _res("track_stiffness", track_score), _res("conicity", 0.0)]
    ru = [_ru("flexible_modes", 0.05, 0.55, {"f_hz": f_retune, "zeta": 0.02}),
          _ru("suspension", 0.02, 0.8, {"k_scale": 1.0, "c_scale": c_scale}),
          _ru("track_stiffness", track_score, 1.0, {"scale": 0.25}),
          {"key": "conicity", "signature_score": 0.03, "fitted": False}]
    return Diagnosis(None, None, None, 0.0, None, None, None, {}, res, None, {}, [], "test",  # type: ignore[arg-type]
                     runner_up=ru, mode_hz=mode_hz, floor_density=1e-4)


def test_calibrations_second_go_behind_the_beyond_tolerance_runner_up() -> None:
    d = _diag()
    assert d.identified == ["sensor_noise"]
    assert d.ranking == ["sensor_noise", "track_stiffness", "flexible_modes", "suspension", "conicity"]


def test_what_counts_as_a_runner_up_calibration() -> None:
    u = _ru("flexible_modes", 0.05, 0.55, {"f_hz": 8.8, "zeta": 0.02})
    assert is_runner_up_calibration(u, 1e-4, 10.5, 0.35)
    assert is_runner_up_calibration({**u, "params": {"f_hz": 13.5, "zeta": 0.02}}, 1e-4, 10.5, 0.35)  # +29 %
    assert not is_runner_up_calibration({**u, "params": {"f_hz": 7.0, "zeta": 0.02}}, 1e-4, 10.5, 0.35)  # -33 %: log 0.41
    assert not is_runner_up_calibration(u, 1e-4, None, 0.35)  # rigid model: a fitted mode is missing, an effect
    assert not is_runner_up_calibration({**u, "fitted": False}, 1e-4, 10.5, 0.35)
    assert is_runner_up_calibration(_ru("payload", 0.05, 0.9, {"mass_scale": 1.3}), 1e-4, 10.5, 0.35)
    assert not is_runner_up_calibration(_ru("payload", 0.05, 0.9, {"mass_scale": 1.4}), 1e-4, 10.5, 0.35)
    assert not is_runner_up_calibration(_ru("suspension", 0.05, 1.0, {"k_scale": 0.5, "c_scale": 1.0}), 1e-4, 10.5, 0.35)
    # noise floor 1e-4 raised to sqrt(1 + (d/1e-4)²): d = 1e-4 is +41 % (log 0.35), beyond; d = 0.5e-4 +12 %
    assert not is_runner_up_calibration(_ru("sensor_noise", 0.05, 1.0, {"density_mps2_rthz": 1e-4}), 1e-4, 10.5, 0.35)
    assert is_runner_up_calibration(_ru("sensor_noise", 0.05, 0.2, {"density_mps2_rthz": 0.5e-4}), 1e-4, 10.5, 0.35)
    # no scale of its own: a polygon, a flat, a missing wave band, a high-pass, a misalignment
    assert not is_runner_up_calibration(_ru("wheel_polygon", 0.05, 1.0, {"order": 3}), 1e-4, 10.5, 0.35)


def test_nothing_moves_otherwise() -> None:
    d = _diag(f_retune=6.5, c_scale=1.6)  # both beyond ±35 %: effects, ranked by the conditional stage
    assert d.ranking[:3] == ["sensor_noise", "flexible_modes", "suspension"]
    d = _diag(track_score=0.0)  # no effect candidate with a positive score behind them: calibration only
    assert d.ranking[:3] == ["sensor_noise", "flexible_modes", "suspension"]
    d = _diag(mode_hz=None)  # rigid model: the fitted mode is missing (an effect); the suspension still moves
    assert d.ranking[:4] == ["sensor_noise", "flexible_modes", "track_stiffness", "suspension"]
    assert calibration_last(["a", "b"], [], 0.0, 10.5, 0.35) == ["a", "b"]
    d = _diag()
    d.candidates[0].score = 0.01  # nothing named (best < 0.02): the ranking is stage 1's, untouched
    assert d.ranking[:2] == ["sensor_noise", "flexible_modes"]
