"""The second place behind a rigid-body family member (diagnosis.diagnose.effect_ahead_of_alternative,
docs/notes/gap.md, session 11): the family's alternative (a mass M is a suspension k = c = 1/M) is another
reading of the *first* place; when the conditional stage, given the best, finds the alternative only a
within-tolerance rescaling and fits another candidate beyond tolerance with a higher score, that candidate
is the second effect's evidence and goes second. The runner-up tables are those the diagnosis recorded in
the cases named (benchmark generator, spent seeds; truth known)."""

from __future__ import annotations

from comfort_nodes.diagnosis.diagnose import effect_ahead_of_alternative


def _ru(key: str, tol: float, score: float, red: float) -> dict:
    return {"key": key, "signature_score": 0.3, "fitted": True, "reduction": red, "tolerance_factor": tol,
            "family_factor": 1.0, "score": score, "params": {}}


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
