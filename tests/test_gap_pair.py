"""The pair rule of the gap diagnosis (issue 7) on hand-made candidate results (no simulation).

A second effect is named only when its shrink carries over to every held-out part and, when it merely
rescales a parameter the user's model has, the change exceeds the tolerance: the ratio of two parameters
each known to ±15 % spans 0.85/1.15 .. 1.15/0.85 (closed form), i.e. |log| <= log(1.15/0.85) = 0.302.
"""

from __future__ import annotations

import numpy as np
import pytest

from comfort_nodes.diagnosis.diagnose import CandidateResult, pair_evidence, scale_change


def _cand(key: str, params: dict, held_after_db: list[float]) -> CandidateResult:
    parts = [{"part": f"p{i}", "after": {"band_db": a}} for i, a in enumerate(held_after_db)]
    return CandidateResult(key, key, "combination" if "+" in key else "model", 0.5, [], [], params, 3.0, 2.0,
                           0.3, 0.2, None, {}, {"parts": parts, "mean_reduction_band_db": 0.3})


def test_tolerance_is_the_ratio_bound_of_two_fifteen_percent_parameters() -> None:
    assert np.log1p(0.35) == pytest.approx(np.log(1.15 / 0.85), abs=3e-3)  # 0.3001 against 0.3023


def test_scale_change_of_each_kind() -> None:
    assert scale_change("suspension", {"k_scale": 0.5, "c_scale": 1.1}, 0.0) == pytest.approx(np.log(2.0))
    assert scale_change("payload", {"mass_scale": 1.3}, 0.0) == pytest.approx(np.log(1.3))
    # noise floor 3e-4 raised by an added 4e-4 (m/s²)/√Hz: total 5e-4, i.e. ×5/3
    assert scale_change("sensor_noise", {"density_mps2_rthz": 4e-4}, 3e-4) == pytest.approx(np.log(5 / 3))
    assert scale_change("wheel_polygon", {"order": 3, "amplitude_m": 1e-4}, 3e-4) is None


@pytest.mark.parametrize(("second", "params", "pair_after", "named"), [
    ("wheel_polygon", {"order": 4}, [1.5, 1.6], True),  # not a rescaling, carries over
    ("wheel_polygon", {"order": 4}, [1.5, 2.1], False),  # worse on the check run: overfitted
    ("suspension", {"k_scale": 0.8, "c_scale": 1.0}, [1.5, 1.6], False),  # 25 %: model-form uncertainty
    ("suspension", {"k_scale": 0.5, "c_scale": 1.0}, [1.5, 1.6], True),
    ("sensor_noise", {"density_mps2_rthz": 2.2e-4}, [1.5, 1.6], False),  # floor ×1.24
    ("sensor_noise", {"density_mps2_rthz": 4e-3}, [1.5, 1.6], True),
])
def test_pair_rule(second: str, params: dict, pair_after: list[float], named: bool) -> None:
    best = _cand("wheel_flat", {"depth_m": 2e-3}, [2.0, 2.0])
    pair = _cand(f"wheel_flat+{second}", {"wheel_flat": best.params, second: params}, pair_after)
    ev = pair_evidence(best, pair, 0.25, 3e-4, 0.35)
    assert ev["named"] is named, ev
    assert ev["second"] == second
    assert pair_evidence(best, pair, 0.10, 3e-4, 0.35)["named"] is False  # fitting-part shrink <= 15 %


def test_a_bending_mode_the_model_has_is_a_rescaling() -> None:
    """A 'missing mode' fitted where the user's model already bends retunes its frequency."""
    assert scale_change("flexible_modes", {"f_hz": 11.0, "zeta": 0.02}, 3e-4, 10.0) == pytest.approx(np.log(1.1))
    assert scale_change("flexible_modes", {"f_hz": 11.0, "zeta": 0.02}, 3e-4, None) is None  # rigid model
    best = _cand("sensor_misalignment", {"roll_rad": 0.05}, [2.0, 2.0])
    pair = _cand("sensor_misalignment+flexible_modes", {"flexible_modes": {"f_hz": 11.0, "zeta": 0.03}}, [1.5, 1.6])
    assert pair_evidence(best, pair, 0.25, 3e-4, 0.35, 10.0)["named"] is False
    assert pair_evidence(best, pair, 0.25, 3e-4, 0.35, None)["named"] is True
