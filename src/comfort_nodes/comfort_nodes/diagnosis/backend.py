"""The simulator the diagnosis drives, behind one small protocol, so the diagnosis never assumes a
particular model is the truth: it only asks "simulate this run again with this effect added".

``edits`` maps a candidate key to its parameters (see candidates.py). Sensor effects (high-pass,
noise, misalignment) are applied by the diagnosis itself to the simulated IMU signals and never reach
the backend.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from typing import Protocol

import numpy as np

from . import surrogate as sg
from .recording import Recording

MODEL_EDITS = ("long_wavelength", "flexible_modes", "wheel_polygon", "wheel_flat", "suspension", "payload",
               "conicity", "track_stiffness")


class Backend(Protocol):
    name: str
    wheel_radius_m: float
    wheelset_bogie: tuple[int, ...]  # bogie (0 front, 1 rear) of each wheelset, front to rear

    def simulate(self, edits: Mapping[str, Mapping], t_s: np.ndarray, speed_mps: np.ndarray, x0_m: float) -> Recording:
        ...

    def supports(self, key: str) -> bool:
        ...


class SurrogateBackend:
    """Drives :mod:`surrogate` (the reduced-order reference model)."""

    name = "surrogate"
    wheelset_bogie: tuple[int, ...] = (0, 0, 1, 1)

    def __init__(self, scenario: sg.SurrogateScenario, noise_seed: int = 12345) -> None:
        self.scenario = scenario
        self.noise_seed = noise_seed
        self.wheel_radius_m = scenario.vehicle.wheel_radius_m
        self.n_sims = 0
        self._cache: dict[str, Recording] = {}

    def supports(self, key: str) -> bool:
        return key in MODEL_EDITS

    def bending_mode_hz(self) -> float | None:
        """The user's model's first bending frequency, None when its car body is rigid."""
        e = self.scenario.effects
        return float(e.f_bend_hz or self.scenario.vehicle.f_bend_hz) if e.flexible else None

    def scenario_with(self, edits: Mapping[str, Mapping]) -> sg.SurrogateScenario:
        scn = self.scenario.copy()
        e = scn.effects
        for key, p in edits.items():
            if key == "long_wavelength":
                e.geometry_filter_m = e.geometry_filter_m  # the user's geometry stays as given
                e.extra_long_wave = {"level": float(p["level"]), "cutoff_m": float(p.get("cutoff_m", 35.0)),
                                     "seed": int(p.get("seed", 4242))}
            elif key == "flexible_modes":
                e.flexible = True
                e.f_bend_hz = float(p["f_hz"])
                e.zeta_bend = float(p["zeta"])
            elif key == "wheel_polygon":
                e.polygons = [*e.polygons, {"wheelset": int(p["wheelset"]), "order": int(p["order"]),
                                            "amplitude_m": float(p["amplitude_m"]), "phase": float(p.get("phase", 0.0))}]
            elif key == "wheel_flat":
                e.flats = [*e.flats, {"wheelset": int(p["wheelset"]), "depth_m": float(p["depth_m"]),
                                      "length_m": float(p["length_m"]), "phase": float(p.get("phase", 0.0))}]
            elif key == "suspension":
                e.k2_scale *= float(p.get("k_scale", 1.0))
                e.c2_scale *= float(p.get("c_scale", 1.0))
            elif key == "payload":
                e.payload_scale *= float(p["mass_scale"])
            elif key == "conicity":
                e.conicity_scale *= float(p["scale"])
            elif key == "track_stiffness":
                e.kt_scale *= float(p["scale"])
            else:
                raise KeyError(f"surrogate backend cannot apply edit {key!r}")
        return scn

    def simulate(self, edits: Mapping[str, Mapping], t_s: np.ndarray, speed_mps: np.ndarray, x0_m: float) -> Recording:
        h = hashlib.sha1(json.dumps({k: dict(v) for k, v in edits.items()}, sort_keys=True, default=float).encode())
        h.update(np.asarray(t_s, float).tobytes()[:4096] + np.asarray(speed_mps, float).tobytes() + str(x0_m).encode())
        key = h.hexdigest()
        if key not in self._cache:
            self.n_sims += 1
            self._cache[key] = sg.simulate(self.scenario_with(edits), t_s, speed_mps, x0_m, self.noise_seed,
                                           name="simulated" + ("+" + "+".join(edits) if edits else ""))
            if len(self._cache) > 64:
                self._cache.pop(next(iter(self._cache)))
        return self._cache[key]


def backend_from_yaml(path: str) -> Backend:
    """Scenario YAML -> backend. ``model: surrogate`` selects the reference model (its fields are
    :class:`surrogate.SurrogateScenario`); anything else goes to track_sim's Scenario."""
    import yaml

    with open(path, encoding="utf-8") as fh:
        doc = yaml.safe_load(fh) or {}
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: scenario must be a YAML mapping")
    if doc.get("model") == "surrogate":
        body = {k: v for k, v in doc.items() if k != "model"}
        try:
            return SurrogateBackend(sg.SurrogateScenario.from_dict(body))
        except TypeError as exc:
            raise ValueError(f"{path}: bad surrogate scenario field: {exc}") from exc
    from .tracksim_backend import TrackSimBackend

    return TrackSimBackend.from_yaml(path)
