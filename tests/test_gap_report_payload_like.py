"""The verdict's caution on a payload-like suspension change (issue 7, session 13).

For the rigid car body a mass M is exactly a secondary suspension with k and c both scaled by 1/M
(m·z'' + c·(z' - u') + k·(z - u) = 0), so a named suspension change with k and c scaled alike must be
reported with the payload it is equivalent to, M_eq = 1/sqrt(k·c), and the evidence that ordered the two.
"""

from __future__ import annotations

from types import SimpleNamespace

from comfort_nodes.diagnosis.report import _payload_like

FAMILY = {"equivalent": 0.98, "mass_eq": 1.51, "bend": -0.051, "predicted": -0.207, "w_payload": 0.07}


def _diag(best: str, combination: str | None, family: dict) -> SimpleNamespace:
    return SimpleNamespace(candidates=[SimpleNamespace(key=best)],
                           combination=SimpleNamespace(key=combination) if combination else None, family=family)


def test_a_named_payload_like_suspension_is_reported_with_its_payload() -> None:
    second = _payload_like(_diag("sensor_misalignment", "sensor_misalignment+suspension", {"stage2": FAMILY}))
    assert "x1.51 heavier" in second and "-0.051" in second and "-0.207" in second and "check the load" in second
    assert "x1.51" in _payload_like(_diag("suspension", None, {"stage1": FAMILY}))


def test_no_caution_when_k_and_c_are_not_scaled_alike_or_suspension_is_not_named() -> None:
    unequal = {**FAMILY, "equivalent": 0.1}
    assert _payload_like(_diag("suspension", None, {"stage1": unequal})) == ""
    assert _payload_like(_diag("payload", None, {"stage1": FAMILY})) == ""
    assert _payload_like(_diag("conicity", "conicity+payload", {"stage2": FAMILY})) == ""
