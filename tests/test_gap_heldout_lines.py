"""The held-out check of a wheel defect, on the measure it was credited with (issue 7, session 13).

Oracle: the constructed truth of the reference model. A recording with an order-3 polygon of 0.2 mm on
wheelset 0 (seed 004 eq. 3.16-3.17: one line at 3·v/(2·pi·r)) and missing long waves, against the
user's model with neither; the "fitted" run is the user's model with the true polygon. The polygon is one
line in one of ~25 one-third-octave bands, and the long waves dominate the band distance, so its band
shrink on the held-out part is ~0 even with the true parameters; its wheel-order line shrink there is
large. Judged on the band shrink alone the true polygon would be called overfitted.
"""

from __future__ import annotations

import numpy as np

from comfort_nodes.diagnosis import surrogate as sg
from comfort_nodes.diagnosis.backend import SurrogateBackend
from comfort_nodes.diagnosis.holdout import held_out, split_mask

POLYGON = {"wheelset": 0, "order": 3, "amplitude_m": 2e-4, "phase": 0.0}


def test_a_true_polygon_carries_over_on_the_wheel_order_lines() -> None:
    user = sg.SurrogateScenario(route_length_m=2500.0, frame_sensors=True)
    user.effects.geometry_filter_m = 35.0
    truth = user.copy()
    truth.effects.geometry_filter_m = 0.0
    truth.effects.polygons = [dict(POLYGON)]
    t = np.arange(0, 40.0, 1 / user.fs_hz)
    v = np.full(len(t), 35.0)
    meas = sg.simulate(truth, t, v, 300.0, noise_seed=1)
    backend = SurrogateBackend(user)
    base = backend.simulate({}, t, v, 300.0)
    edits = {"wheel_polygon": {k: POLYGON[k] for k in ("wheelset", "order", "amplitude_m")}}
    sim = backend.simulate(edits, t, v, 300.0)
    hold = ~split_mask(meas)

    fit_shrink = 0.8  # as the line credit gives such a polygon where fitted (the demo: 86 %)
    bands = held_out(backend, edits, meas, base, hold, sim, fit_shrink, [])
    lines = held_out(backend, edits, meas, base, hold, sim, fit_shrink, [], backend.wheel_radius_m)

    assert bands["mean_reduction_band_db"] < 0.3 * fit_shrink  # the long waves dominate the band distance
    assert bands["overfitted"]  # judged on the bands, the true polygon would not carry over
    part = lines["parts"][0]["reduction"]
    assert part["lines"] is not None and part["lines"] > 0.5, part
    assert lines["mean_reduction_credited"] > 0.5
    assert not lines["overfitted"]
    assert lines["mean_reduction_band_db"] == bands["mean_reduction_band_db"]  # the benchmark's figure is unchanged
