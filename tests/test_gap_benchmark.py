"""The blind benchmark with a small K in CI, and the comfort-gap CLI end to end.

The 'measured' runs come from the reduced-order reference model with hidden effects and model-form
noise (±15 % on every vehicle parameter, sensor noise, speed variation, odometer offset); the oracle is
the hidden truth the case generator drew, which the diagnosis never sees.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from comfort_nodes.cli.gap import main
from comfort_nodes.diagnosis import benchmark as bm
from comfort_nodes.diagnosis import surrogate as sg


def test_blind_benchmark_small_k() -> None:
    s = bm.run_benchmark(k=4, seed=11, duration_s=30.0)
    assert s["k"] == 4
    n_hidden = sum(len(c["hidden"]) for c in s["cases"])
    assert np.array(s["confusion"]["matrix"]).sum() <= n_hidden
    assert s["offset_error_m_max"] < 2.0  # the unknown odometer offset (up to ±30 m) is found
    assert s["top2"] >= 0.75, s["cases"]  # full-K figures are in docs/notes/gap.md


@pytest.mark.parametrize("hidden_polygon", [True])
def test_cli_diagnoses_a_polygon(tmp_path, hidden_polygon: bool) -> None:
    user = sg.SurrogateScenario(track_seed=77, route_length_m=3000.0)
    truth = user.copy()
    truth.vehicle.k2 *= 1.08  # a little model-form difference
    truth.effects.polygons = [{"wheelset": 2, "order": 4, "amplitude_m": 2e-4, "phase": 0.3}]
    t = np.arange(0, 30, 1 / 256)
    meas = sg.simulate(truth, t, np.full_like(t, 28.0), 600.0, noise_seed=5, name="measured")
    meas.save_npz(tmp_path / "meas.npz")
    doc = {"model": "surrogate", **user.to_dict()}
    (tmp_path / "scn.yaml").write_text(yaml.safe_dump(json.loads(json.dumps(doc))))
    out = tmp_path / "out"
    assert main(["--measured", str(tmp_path / "meas.npz"), "--scenario", str(tmp_path / "scn.yaml"), "-o", str(out)]) == 0
    gap = json.loads((out / "gap.json").read_text())
    assert gap["schema"] == "comfort-gap/1"
    assert gap["identified"][0] == "wheel_polygon"
    best = gap["candidates"][0]
    # the table is in the ranking the benchmark scores (Diagnosis.ranking), rank 1, 2, ...
    assert [c["key"] for c in gap["candidates"]] == gap["ranking"]
    assert [c["rank"] for c in gap["candidates"]] == list(range(1, len(gap["ranking"]) + 1))
    assert best["params"]["order"] == 4 and best["params"]["wheelset"] in (2, 3)
    assert best["params"]["amplitude_m"] == pytest.approx(2e-4, rel=0.3)
    html = (out / "report.html").read_text()
    assert html.index("verdict") < html.index("<h2>Evidence") and "data:image/png;base64" in html


def test_cli_errors_name_the_file(tmp_path, capsys) -> None:
    assert main(["--measured", str(tmp_path / "nope.npz"), "--scenario", "x.yaml", "-o", str(tmp_path)]) == 2
    assert "nope.npz" in capsys.readouterr().err
