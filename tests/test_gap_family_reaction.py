"""The bogie reaction: payload against a payload-like secondary suspension (issue 7, session 12).

Oracle: the constructed truth of the reference model. On fixed ground a car-body mass M is exactly a
suspension with k and c scaled by 1/M; on bogies it is not, the secondary pushes on the frames M times
harder. So with no model-form noise, the run of a payload M is fitted better by the payload than by any
suspension with k = c, and the run of such a suspension the other way round.
"""

from __future__ import annotations

import numpy as np
import pytest

from comfort_nodes.diagnosis import surrogate as sg
from comfort_nodes.diagnosis.backend import SurrogateBackend
from comfort_nodes.diagnosis.candidates import BY_KEY, Context
from comfort_nodes.diagnosis.diagnose import NO_BENDING_PRIOR, REACTION_DB, bogie_reaction_db, rigid_family
from comfort_nodes.diagnosis.holdout import split_mask


def _context(effects: dict) -> Context:
    user = sg.SurrogateScenario(route_length_m=2000.0, frame_sensors=True)
    user.effects.flexible = False  # rigid car body: the bending mode's own payload shift is not what is tested
    truth = user.copy()
    for k, v in effects.items():
        setattr(truth.effects, k, v)
    t = np.arange(0, 30.0, 1 / user.fs_hz)
    v = np.full(len(t), 32.0)
    meas = sg.simulate(truth, t, v, 300.0, noise_seed=1)
    base = sg.simulate(user, t, v, 300.0, noise_seed=2)
    return Context(meas, base, SurrogateBackend(user), 300.0, split_mask(meas))


@pytest.mark.parametrize(("effects", "payload_wins"), [({"payload_scale": 1.8}, True),
                                                       ({"k2_scale": 0.55, "c2_scale": 0.55}, False)])
def test_the_bogie_reaction_tells_payload_from_suspension(effects: dict, payload_wins: bool) -> None:
    ctx = _context(effects)
    fit = BY_KEY["payload"].fit(ctx, BY_KEY["payload"].evidence(ctx))
    r = bogie_reaction_db(ctx, fit.distance_db, fit.params["mass_scale"])
    assert (r > 0.1) if payload_wins else (r < -0.1), r


def test_the_reaction_vote_replaces_the_prior_without_a_bending_mode() -> None:
    ctx = _context({})
    fam = rigid_family(ctx, 0.6, 0.6, bending_informative=False, reaction_db=2 * REACTION_DB)
    assert fam["b"] == NO_BENDING_PRIOR
    assert fam["vote"] == pytest.approx(1 / (1 + np.exp(-2.0)))
    assert fam["w_payload"] == pytest.approx(fam["equivalent"] * fam["vote"])
    assert rigid_family(ctx, 0.6, 0.6, False)["vote"] == NO_BENDING_PRIOR  # no reaction measured: the prior
