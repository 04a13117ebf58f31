"""Bad configuration at every entry point: scenario YAML, route YAML, pipeline config, sensor mapping.

Oracle: the brief's rule "bad input gets a clear error that names the file and the key (and the
allowed range)"; YAML must be loaded safely (a ``!!python/object`` tag refused, nothing executed).
Known defects are ``xfail(strict=False)`` with the reproduction in docs/notes/reliability.md.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import yaml

from conftest import ROOT

SCENARIO = ROOT / "src/track_sim/track_sim/scenarios/default.yaml"
ROUTE = ROOT / "src/track_sim/track_sim/routes/light_rail.yaml"
EVIL = '!!python/object/apply:os.system ["touch {marker}"]'


def _scenario_error(tmp_path: Path, change: Any) -> str:
    from track_sim.scenario import Scenario

    data = yaml.safe_load(SCENARIO.read_text())
    change(data)
    p = tmp_path / "scenario.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError) as exc:
        Scenario.from_yaml(p)
    msg = str(exc.value)
    assert str(p) in msg or p.name in msg, f"the file is not named: {msg}"
    return msg


# (change, words the message must contain: the key and the allowed range or choices)
SCENARIO_CASES = {
    "unknown top key": (lambda d: d.update(speeed_kmh=200), ["speeed_kmh", "allowed"]),
    "negative speed": (lambda d: d.update(speed_kmh=-50), ["speed", "0.5", "150"]),
    "NaN duration": (lambda d: d.update(duration_s=float("nan")), ["duration_s", "2678400"]),
    "negative duration": (lambda d: d.update(duration_s=-5), ["duration_s", "2678400"]),
    "seed of wrong type": (lambda d: d.update(seed="abc"), ["seed", "integer"]),
    "inverted wavelength band": (lambda d: d.update(irregularity={"family": "german_low", "lambda_min_m": 200,
                                                                  "lambda_max_m": 1}), ["lambda_min_m", "lambda_max_m"]),
    "unknown spectrum family": (lambda d: d.update(irregularity={"family": "nope"}), ["family", "german_low"]),
    "unknown irregularity key": (lambda d: d["irregularity"].update(lambda_maxx=3), ["lambda_maxx", "allowed"]),
    "wheel index outside the vehicle": (lambda d: d.update(wheels=[{"wheel": 9, "order": 4, "amplitude_m": 1e-4}]),
                                        ["wheels[0].wheel", "0..7"]),
    "negative polygon amplitude": (lambda d: d.update(wheels=[{"wheel": 1, "order": 4, "amplitude_m": -1e-4}]),
                                   ["amplitude_m", "0.005"]),
    "sensor outside the car body": (lambda d: d["sensors"].update(positions=[{"name": "far", "x_m": 1e6}]),
                                    ["x_m", "car body"]),
    "unknown sensor position": (lambda d: d["sensors"].update(positions=["roof"]), ["roof", "front_bogie"]),
    "IMU rate in wrong units": (lambda d: d["sensors"]["imu"].update(fs_hz="200Hz"), ["fs_hz", "200"]),
    "negative noise density": (lambda d: d["sensors"]["imu"].update(acc_noise_density_mps2_rthz=-1),
                               ["acc_noise_density_mps2_rthz", ">= 0"]),
    "unknown vehicle preset": (lambda d: d["vehicle"].update(preset="nope"), ["vehicle.preset", "seed000_hst"]),
    "unknown override key": (lambda d: d["vehicle"].update(overrides={"car_mass_kg": 1}), ["car_mass_kg"]),
    "unknown effect": (lambda d: d["effects"].update(teleport=True), ["teleport", "allowed"]),
    "recording-car filter out of range": (lambda d: d.update(geometry_filter_m=-3), ["geometry_filter_m", "1000"]),
    "unknown solver": (lambda d: d.update(solver={"kind": "magic"}), ["solver.kind", "frequency"]),
    "non-integer oversample": (lambda d: d.update(solver={"kind": "frequency", "oversample": 2.5}),
                               ["solver.oversample", "64"]),
}

SCENARIO_CASES["speed given as text"] = (lambda d: d.update(speed_kmh="fast"), ["speed_kmh"])
SCENARIO_CASES["speed with a unit suffix"] = (lambda d: d.update(speed_kmh="200 km/h"), ["speed_kmh"])

SCENARIO_CASES["segment length as text"] = (lambda d: d.update(solver={"kind": "frequency", "segment_s": "long"}),
                                            ["solver.segment_s"])


@pytest.mark.parametrize("case", sorted(SCENARIO_CASES))
def test_scenario_yaml_errors_name_key_and_range(tmp_path: Path, case: str) -> None:
    change, words = SCENARIO_CASES[case]
    msg = _scenario_error(tmp_path, change)
    for w in words:
        assert w in msg, f"{case}: {w!r} missing from {msg!r}"


def test_scenario_infinite_chainage_refused(tmp_path: Path) -> None:
    msg = _scenario_error(tmp_path, lambda d: d.update(start_chainage_m=float("inf")))
    assert "start_chainage_m" in msg


ROUTE_CASES = {
    "zero radius": (lambda d: d["alignment"]["horizontal"][2].update(radius_m=0), ["horizontal[2].radius_m", "15"]),
    "negative length": (lambda d: d["alignment"]["horizontal"][0].update(length_m=-10),
                        ["horizontal[0].length_m", ">= 0"]),
    "cant beyond the limit": (lambda d: d["alignment"]["horizontal"][2].update(cant_m=1.5), ["cant_m", "0.2"]),
    "gradient beyond the limit": (lambda d: d["alignment"]["vertical"]["changes"][0].update(gradient=0.9),
                                  ["gradient", "0.1"]),
    "unknown element type": (lambda d: d["alignment"]["horizontal"][0].update(type="loop"), ["type", "curve"]),
    "negative speed limit": (lambda d: d["speed"]["limits"][0].update(speed_kmh=-70), ["speed", "150"]),
    "unknown top key": (lambda d: d.update(colour="red"), ["colour", "allowed"]),
}


@pytest.mark.parametrize("case", sorted(ROUTE_CASES))
def test_route_yaml_errors_name_key_and_range(tmp_path: Path, case: str) -> None:
    from track_sim.track.route import Route

    change, words = ROUTE_CASES[case]
    data = yaml.safe_load(ROUTE.read_text())
    change(data)
    p = tmp_path / "route.yaml"
    p.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError) as exc:
        Route.from_yaml(p)
    msg = str(exc.value)
    assert p.name in msg
    for w in words:
        assert w in msg, f"{case}: {w!r} missing from {msg!r}"


PIPELINE_CASES = {
    "rate below range": ({"fs_hz": -1}, ["fs_hz", "100"]),
    "window as text": ({"window_s": "five"}, ["window_s", "60"]),
    "hop longer than window": ({"hop_s": 7}, ["hop_s", "window_s"]),
    "unknown key": ({"bogus": 1}, ["bogus", "allowed"]),
    "event axis": ({"events": [{"axis": "w"}]}, ["events[0].axis"]),
    "NaN threshold": ({"events": [{"threshold_mps2": float("nan")}]}, ["events[0].threshold_mps2", "1000"]),
    "unknown weighting": ({"weightings": {"P": ["Wq", "Wd", "Wb"]}}, ["weightings.P", "Wq"]),
    "negative saturation": ({"saturation_mps2": -3}, ["saturation_mps2"]),
    "percentile rule": ({"percentile_rule": "avg"}, ["percentile_rule", "linear"]),
    "fractional block": ({"block_windows": 2.5}, ["block_windows", "integer"]),
}


@pytest.mark.parametrize("case", sorted(PIPELINE_CASES))
def test_pipeline_config_errors_name_key_and_range(case: str) -> None:
    from comfort_nodes.pipeline import ConfigError, PipelineConfig

    d, words = PIPELINE_CASES[case]
    with pytest.raises(ConfigError) as exc:
        PipelineConfig.from_dict(copy.deepcopy(d))
    for w in words:
        assert w in str(exc.value), f"{case}: {w!r} missing from {exc.value!r}"


@pytest.mark.parametrize("d,key", [({"event_levels_mps2": [float("nan")]}, "event_levels_mps2"),
                                   ({"event_levels_mps2": ["a"]}, "event_levels_mps2"),
                                   ({"pde": {"window_s": "x"}}, "pde")])
def test_pipeline_config_levels_validated(d: dict[str, Any], key: str) -> None:
    from comfort_nodes.pipeline import ConfigError, PipelineConfig

    with pytest.raises(ConfigError) as exc:
        PipelineConfig.from_dict(d)
    assert key in str(exc.value)


MAPPING_CASES = {
    "sensors not a list": ("sensors: 5", ["sensors", "list"]),
    "unknown kind": ("sensors:\n  - {topic: /imu/a, position: centre, kind: Q}", ["kind", "P"]),
    "unknown units": ("sensors:\n  - {topic: /imu/a, position: centre, units: furlongs}", ["units", "mps2"]),
    "non-orthonormal rotation": ("sensors:\n  - {topic: /imu/a, position: centre, rotation: [[1,0],[0,1]]}",
                                 ["rotation", "orthonormal"]),
}


@pytest.mark.parametrize("case", sorted(MAPPING_CASES))
def test_mapping_errors_name_key(tmp_path: Path, case: str) -> None:
    from comfort_nodes.analysis.mapping import load_mapping

    text, words = MAPPING_CASES[case]
    p = tmp_path / "mapping.yaml"
    p.write_text(text)
    with pytest.raises(ValueError) as exc:
        load_mapping(p)
    assert p.name in str(exc.value)
    for w in words:
        assert w in str(exc.value)


@pytest.mark.parametrize("text", ["colour: red\nsensors: []", "sensors:\n  - {topic: /imu/a, postion: centre}"])
def test_mapping_unknown_keys_refused(tmp_path: Path, text: str) -> None:
    from comfort_nodes.analysis.mapping import load_mapping

    p = tmp_path / "mapping.yaml"
    p.write_text(text)
    with pytest.raises(ValueError):
        load_mapping(p)


def _loaders() -> dict[str, Any]:
    from comfort_nodes.analysis.mapping import load_mapping
    from comfort_nodes.nodes.monitor_node import load_pipeline_config
    from track_sim.scenario import Scenario
    from track_sim.track.route import Route

    return {"scenario": Scenario.from_yaml, "route": Route.from_yaml, "mapping": load_mapping,
            "monitor pipeline_config_file": load_pipeline_config}


@pytest.mark.parametrize("loader", ["scenario", "route", "mapping", "monitor pipeline_config_file"])
def test_yaml_python_tags_refused(tmp_path: Path, loader: str) -> None:
    marker = tmp_path / "EXECUTED"
    p = tmp_path / "evil.yaml"
    p.write_text(EVIL.format(marker=marker) + "\n")
    with pytest.raises(Exception) as exc:  # noqa: PT011 - any refusal, as long as nothing runs
        _loaders()[loader](str(p))
    assert not marker.exists(), f"{loader}: a python tag was executed"
    assert "python/object" in str(exc.value) or "constructor" in str(exc.value), str(exc.value)
