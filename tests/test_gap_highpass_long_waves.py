"""A piezo high-pass hiding missing long waves (issue 7, session 13).

Oracle: the constructed truth of the reference model. The recording's sensors have a 2nd-order
Butterworth high-pass at 1.5 Hz (seed 000 section 2.1: a piezo-electric accelerometer has no DC) and its
track has the wavelengths above 35 m that the user's geometry lacks (seed 000 section 2.2). The high-pass
removes the 0.2-2 Hz band that the long waves add, so fitted alone its corner falls far below the true
one; fitted with the long-wave level free (the DC loss makes the high-pass certain) it comes back within
the 20 % the benchmark counts as a parameter tolerance. That needs the corner above the long waves' own
band edge v/35 m (0.86 Hz at 30 m/s): there the high-pass's transition is the only change to the spectrum
(at 40 m/s, 1.14 Hz, the same run fits 1.10 Hz; a 1.0 Hz corner at 30 m/s is not recovered). On four track
realisations (``track_seed`` 1-4, 60 s at 30 m/s) the joint fit gives 1.33, 1.30, 1.42, 1.41 Hz (biased low
by 5-13 %: the long waves the model adds are another realisation of the spectrum), the corner alone 0.50-0.56 Hz.
"""

from __future__ import annotations

import numpy as np
import pytest

from comfort_nodes.diagnosis import surrogate as sg
from comfort_nodes.diagnosis.backend import SurrogateBackend
from comfort_nodes.diagnosis.candidates import BY_KEY, DC_CREDIT, Context
from comfort_nodes.diagnosis.holdout import split_mask

FC_HZ = 1.5


def _context(long_waves: bool) -> Context:
    user = sg.SurrogateScenario(route_length_m=2500.0, frame_sensors=True)
    user.effects.geometry_filter_m = 35.0
    truth = user.copy()
    truth.effects.piezo_hz = FC_HZ
    if long_waves:
        truth.effects.geometry_filter_m = 0.0
    t = np.arange(0, 60.0, 1 / user.fs_hz)
    v = np.full(len(t), 30.0)
    meas = sg.simulate(truth, t, v, 300.0, noise_seed=1)
    base = sg.simulate(user, t, v, 300.0, noise_seed=2)
    return Context(meas, base, SurrogateBackend(user), 300.0, split_mask(meas))


def test_the_corner_is_fitted_with_the_long_waves_free(monkeypatch: pytest.MonkeyPatch) -> None:
    ctx = _context(long_waves=True)
    hp = BY_KEY["sensor_highpass"]
    ev = hp.evidence(ctx)
    assert ev.init["dc_lost"]
    fit = hp.fit(ctx, ev)
    assert abs(fit.params["fc_hz"] / FC_HZ - 1) < 0.2, fit.params
    assert fit.reduction is not None and fit.reduction > 0.3  # the joint shrink: the long waves were needed
    assert any("long-wave level free" in s for s in ev.for_)
    monkeypatch.setattr(type(hp), "JOINT_GAIN", np.inf)  # the corner alone: the premise of the test
    assert hp.fit(ctx, hp.evidence(ctx)).params["fc_hz"] < 0.7 * FC_HZ


def test_the_lost_dc_is_credited_to_the_high_pass() -> None:
    ctx = _context(long_waves=False)
    hp = BY_KEY["sensor_highpass"]
    ev = hp.evidence(ctx)
    assert ev.score >= 0.6  # nothing else in the library removes gravity from z
    fit = hp.fit(ctx, ev)
    assert abs(fit.params["fc_hz"] / FC_HZ - 1) < 0.2, fit.params
    # the DC is the high-pass's own part of the gap, explained in full: 0.9 of the gap (SensorMisalignment's rule)
    assert fit.reduction == pytest.approx(DC_CREDIT, abs=0.02)
