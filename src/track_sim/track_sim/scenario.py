"""Scenario YAML -> simulate() -> SimulationResult (the simulator's public entry point).

A scenario names a vehicle preset (+ payload, overrides), the track irregularity (a
``track_sim.track.IrregularitySpec`` mapping, optional 35 m recording-car filter, seed 000 s.2.2),
a speed, polygonised wheels (seed 004 eq. 3.16), the sensor positions and IMU effects, the solver and
effect switches. ``simulate_chunks`` streams the run in chunks (the live simulator node);
``simulate`` returns it at once. Both are deterministic for a given ``seed`` and give the same samples.

Example::

    name: hst-200
    seed: 1
    duration_s: 60
    vehicle: {preset: seed000_hst, payload: empty, overrides: {}}
    speed_kmh: 200
    irregularity: {family: german_low, lambda_min_m: 1.0, lambda_max_m: 150.0}
    geometry_filter_m: null          # 35.0 = recording-car high-pass (wavelengths > 35 m removed)
    geometry_extension: null         # {cutoff_m: 35, lambda_max_m: 300, identical_rails: true}: seed 000 s.2.3
    wheels: [{wheel: 0, order: 4, amplitude_m: 1.0e-4, phase_rad: 0.0}]
    wheel_defects: {defects: [{wheelset: 0, side: right, flats: [{length_m: 0.05}]}]}   # track_sim.wheels
    sensors: {positions: [front_bogie, front_5m, centre, rear_5m, rear_bogie], imu: {fs_hz: 256}}
    # optional seat-pan/backrest channels (seed 000 eq. 1, s.3.3), simulate() only: {position, channels}
    # e.g. seat: {position: rear_bogie, channels: {seat_pan_z: {from: z, sdof: {f_hz: 4.5, zeta: 0.3}}}}
    solver: {kind: frequency, oversample: 2, segment_s: 300}
    effects: {flexible_modes: true, polygon: true, irregularity: true, lateral: true}
    allow_unstable: false
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .sensors.imu import ALLOWED_RATES_HZ, ImuConfig, ImuModel, TimestampStream
from .sensors.positions import DEFAULT_POSITIONS, SensorPosition, from_spec
from .vehicle.freq_solver import ModalSystem, Outputs, solve_periodic
from .vehicle.lateral import check_stable
from .vehicle.model import VehicleModel, build_model
from .vehicle.params import VehicleParams, with_overrides
from .vehicle.presets import get_preset
from .vehicle.time_solver import solve_linear, solve_nonlinear

SOLVERS = ("frequency", "time", "time_nonlinear")
#: build the run's irregularity as one whole-route array (the former behaviour, memory O(route)) instead of
#: tiles (O(segment)); only for tests that compare the two
_WHOLE_ROUTE = False
GEOMETRY_EXTENSION_DEFAULTS: dict[str, Any] = {"cutoff_m": 35.0, "lambda_max_m": 300.0, "identical_rails": True}
NL_SUBSTEPS = 8   # nonlinear contact steps per solver sample (512 Hz x 8 = 4096 Hz)
EFFECTS = ("flexible_modes", "polygon", "irregularity", "lateral", "vertical", "quasi_static")


@dataclass(frozen=True)
class WheelPolygon:
    """Polygonised wheel: Delta r = A sin(n (beta + beta0)) (seed 004 eq. 3.16), wheel 0..7
    (wheelset 1 left, wheelset 1 right, wheelset 2 left, ...)."""

    wheel: int
    order: int
    amplitude_m: float
    phase_rad: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A simulation run; see the module docstring for the YAML form."""

    name: str = "default"
    seed: int = 0
    duration_s: float = 60.0
    start_chainage_m: float = 0.0
    preset: str = "seed000_hst"
    payload: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    speed_mps: float = 200 / 3.6
    irregularity: dict[str, Any] | None = field(default_factory=lambda: {"family": "german_low"})
    irregularity_scale: float = 1.0
    geometry_filter_m: float | None = None
    # seed 000 s.2.2-2.3 'extended track geometry': the irregularity through the recording car's high-pass at
    # cutoff_m, plus an independent sample of the same spectrum for cutoff_m..lambda_max_m (power-complementary,
    # track.measured.extend_geometry), the same on both rails when identical_rails (no cross level/gauge there)
    geometry_extension: dict[str, Any] | None = None
    wheels: tuple[WheelPolygon, ...] = ()
    positions: tuple[Any, ...] = DEFAULT_POSITIONS
    imu: ImuConfig = ImuConfig()
    solver: str = "frequency"
    oversample: int = 2
    segment_s: float = 300.0
    pad_s: float = 20.0
    effects: dict[str, bool] = field(default_factory=lambda: {k: True for k in EFFECTS})
    allow_unstable: bool = False
    truth: bool = False
    alignment: dict[str, Any] | None = None
    route: str | dict[str, Any] | None = None
    wheel_defects: dict[str, Any] | None = None
    # sensors.seat: seat-pan/backrest channels through a transmissibility (sensors.seat), None = off
    seat: dict[str, Any] | None = None

    # ---- construction ---------------------------------------------------------------------------
    @classmethod
    def from_yaml(cls, path: str | Path) -> Scenario:
        """Load and validate; errors name the file and the key."""
        p = Path(path)
        try:
            data = yaml.safe_load(p.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise ValueError(f"{p}: cannot read scenario: {exc}") from exc
        if not isinstance(data, dict):
            raise ValueError(f"{p}: a scenario must be a YAML mapping")
        if isinstance(data.get("route"), str) and not Path(data["route"]).is_absolute():
            cand = p.parent / data["route"]
            if cand.exists():
                data = {**data, "route": str(cand)}
        try:
            return cls.from_dict(data)
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(f"{p}: {exc}") from exc

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario:
        allowed = {"name", "seed", "duration_s", "length_m", "start_chainage_m", "vehicle", "speed_mps",
                   "speed_kmh", "irregularity", "irregularity_scale", "geometry_filter_m", "wheels", "sensors",
                   "solver", "effects", "allow_unstable", "truth", "alignment", "route", "wheel_defects",
                   "geometry_extension"}
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ValueError(f"unknown key(s) {unknown}; allowed: {sorted(allowed)}")
        kw: dict[str, Any] = {}
        for k in ("name", "seed", "irregularity", "allow_unstable", "truth", "alignment", "route", "wheel_defects"):
            if k in data:
                kw[k] = data[k]
        for k in ("start_chainage_m", "irregularity_scale"):
            if k in data:
                kw[k] = _num(data, k)
        if data.get("geometry_filter_m") is not None:
            kw["geometry_filter_m"] = _num(data, "geometry_filter_m")
        if data.get("geometry_extension") is not None:
            ext = data["geometry_extension"]
            if not isinstance(ext, dict):
                raise ValueError("geometry_extension: must be a mapping {cutoff_m, lambda_max_m, identical_rails}")
            bad = sorted(set(ext) - set(GEOMETRY_EXTENSION_DEFAULTS))
            if bad:
                raise ValueError(f"geometry_extension: unknown key(s) {bad}; allowed: {sorted(GEOMETRY_EXTENSION_DEFAULTS)}")
            kw["geometry_extension"] = {k: (v if k == "identical_rails" else _num(ext, k, "geometry_extension."))
                                        for k, v in ext.items()}
        if "speed_kmh" in data and "speed_mps" in data:
            raise ValueError("give speed_kmh or speed_mps, not both")
        if "speed_kmh" in data:
            kw["speed_mps"] = _num(data, "speed_kmh") / 3.6
        elif "speed_mps" in data:
            kw["speed_mps"] = _num(data, "speed_mps")
        speed = kw.get("speed_mps", cls.speed_mps)
        if "length_m" in data:
            if "duration_s" in data:
                raise ValueError("give duration_s or length_m, not both")
            kw["duration_s"] = _num(data, "length_m") / speed
        elif "duration_s" in data:
            kw["duration_s"] = _num(data, "duration_s")
        if "route" in data and "duration_s" not in data and "length_m" not in data:
            kw["duration_s"] = _load_route(data["route"]).speed.duration_s
        veh = data.get("vehicle", {}) or {}
        if not isinstance(veh, dict):
            raise ValueError("vehicle: must be a mapping {preset, payload, overrides}")
        bad = sorted(set(veh) - {"preset", "payload", "overrides"})
        if bad:
            raise ValueError(f"vehicle: unknown key(s) {bad}; allowed: ['overrides', 'payload', 'preset']")
        for k in ("preset", "payload", "overrides"):
            if k in veh:
                kw[k] = veh[k]
        if "wheels" in data:
            wheels = []
            for i, w in enumerate(data["wheels"] or []):
                if not isinstance(w, dict):
                    raise ValueError(f"wheels[{i}]: must be a mapping {{wheel, order, amplitude_m, phase_rad}}")
                bad = sorted(set(w) - {"wheel", "order", "amplitude_m", "phase_rad"})
                if bad:
                    raise ValueError(f"wheels[{i}]: unknown key(s) {bad}")
                missing = sorted({"wheel", "order", "amplitude_m"} - set(w))
                if missing:
                    raise ValueError(f"wheels[{i}]: missing key(s) {missing}")
                wheels.append(WheelPolygon(_int(w, "wheel", f"wheels[{i}]."), _int(w, "order", f"wheels[{i}]."),
                                           _num(w, "amplitude_m", f"wheels[{i}]."),
                                           _num({"phase_rad": w.get("phase_rad", 0.0)}, "phase_rad",
                                                f"wheels[{i}].")))
            kw["wheels"] = tuple(wheels)
        sensors = data.get("sensors", {}) or {}
        bad = sorted(set(sensors) - {"positions", "imu", "seat"})
        if bad:
            raise ValueError(f"sensors: unknown key(s) {bad}; allowed: ['imu', 'positions', 'seat']")
        if sensors.get("seat") is not None and sensors.get("seat") is not False:
            kw["seat"] = {} if sensors["seat"] is True else sensors["seat"]
        if "positions" in sensors:
            kw["positions"] = tuple(sensors["positions"])
        if "imu" in sensors:
            imu = dict(sensors["imu"] or {})
            names = {f.name for f in dataclasses.fields(ImuConfig)}
            bad = sorted(set(imu) - names)
            if bad:
                raise ValueError(f"sensors.imu: unknown key(s) {bad}; allowed: {sorted(names)}")
            for k, v in imu.items():
                if isinstance(v, list):
                    imu[k] = tuple(v)   # element types checked by ImuConfig.validate
            kw["imu"] = ImuConfig(**imu)
        solver = data.get("solver", {}) or {}
        if isinstance(solver, str):
            solver = {"kind": solver}
        bad = sorted(set(solver) - {"kind", "oversample", "segment_s", "pad_s"})
        if bad:
            raise ValueError(f"solver: unknown key(s) {bad}; allowed: ['kind', 'oversample', 'pad_s', 'segment_s']")
        if "kind" in solver:
            kw["solver"] = solver["kind"]
        if "oversample" in solver:
            kw["oversample"] = _int(solver, "oversample", "solver.")
        for k in ("segment_s", "pad_s"):
            if k in solver:
                kw[k] = _num(solver, k, "solver.")
        if "effects" in data:
            eff = dict(data["effects"] or {})
            bad = sorted(set(eff) - set(EFFECTS))
            if bad:
                raise ValueError(f"effects: unknown key(s) {bad}; allowed: {list(EFFECTS)}")
            full = {k: True for k in EFFECTS}
            for k, v in eff.items():
                if not isinstance(v, bool):
                    raise ValueError(f"effects.{k} = {v!r}: must be true or false")
            full.update(eff)
            kw["effects"] = full
        scen = cls(**kw)
        scen.validate()
        return scen

    def replace(self, **changes: Any) -> Scenario:
        """Copy with fields replaced (validated)."""
        out = dataclasses.replace(self, **changes)
        out.validate()
        return out

    def validate(self) -> None:
        """Raise ValueError naming the key and its allowed range."""
        def need(cond: bool, msg: str) -> None:
            if not cond:
                raise ValueError(msg)
        need(isinstance(self.seed, int) and not isinstance(self.seed, bool) and self.seed >= 0,
             f"seed = {self.seed!r}: must be an integer >= 0")
        need(isinstance(self.name, str) and bool(self.name), f"name = {self.name!r}: must be a non-empty string")
        for key, val in (("start_chainage_m", self.start_chainage_m), ("duration_s", self.duration_s),
                         ("speed_mps", self.speed_mps), ("irregularity_scale", self.irregularity_scale),
                         ("solver.segment_s", self.segment_s), ("solver.pad_s", self.pad_s)):
            need(_is_real(val), f"{key} = {val!r}: must be a finite number")
        need(-1e7 <= self.start_chainage_m <= 1e7,
             f"start_chainage_m = {self.start_chainage_m}: allowed [-1e7, 1e7] m")
        for key, flag in (("allow_unstable", self.allow_unstable), ("truth", self.truth)):
            need(isinstance(flag, bool), f"{key} = {flag!r}: must be true or false")
        need(np.isfinite(self.duration_s) and 0 < self.duration_s <= MAX_DURATION_S,
             f"duration_s = {self.duration_s}: allowed (0, {MAX_DURATION_S:.0f}] s (31 days)")
        need(np.isfinite(self.speed_mps) and 0.5 <= self.speed_mps <= 150,
             f"speed_mps = {self.speed_mps}: allowed [0.5, 150] m/s")
        if self.route is not None:
            need(self.alignment is None, "give route or alignment, not both")
            r = self.load_route()
            need(self.duration_s <= r.speed.duration_s + 1e-6,
                 f"duration_s = {self.duration_s:.1f}: the route {r.name!r} takes {r.speed.duration_s:.1f} s")
        need(self.solver in SOLVERS, f"solver.kind = {self.solver!r}: choose from {SOLVERS}")
        need(isinstance(self.oversample, int) and 1 <= self.oversample <= 64,
             f"solver.oversample = {self.oversample!r}: allowed integer 1..64")
        need(10 <= self.segment_s <= 3600, f"solver.segment_s = {self.segment_s}: allowed [10, 3600] s")
        need(0 <= self.pad_s <= 120, f"solver.pad_s = {self.pad_s}: allowed [0, 120] s")
        need(0 <= self.irregularity_scale <= 100,
             f"irregularity_scale = {self.irregularity_scale}: allowed [0, 100]")
        if self.geometry_filter_m is not None:
            need(_is_real(self.geometry_filter_m) and 3.0 <= float(self.geometry_filter_m) <= 1000.0,
                 f"geometry_filter_m = {self.geometry_filter_m}: allowed [3, 1000] m or null")
        if self.geometry_extension is not None:
            ext = self.extension()
            need(self.geometry_filter_m is None,
                 "geometry_extension and geometry_filter_m: give one (the extension already contains the filter)")
            need(self.irregularity is not None and self.route is None,
                 "geometry_extension: needs an 'irregularity' spectrum (not a route)")
            need(_is_real(ext["cutoff_m"]) and 3.0 <= ext["cutoff_m"] <= 1000.0,
                 f"geometry_extension.cutoff_m = {ext['cutoff_m']}: allowed [3, 1000] m")
            need(_is_real(ext["lambda_max_m"]) and ext["cutoff_m"] < ext["lambda_max_m"] <= 5000.0,
                 f"geometry_extension.lambda_max_m = {ext['lambda_max_m']}: allowed (cutoff_m, 5000] m")
            need(isinstance(ext["identical_rails"], bool), "geometry_extension.identical_rails: true or false")
        self.imu.validate()
        need(len(self.positions) > 0, "sensors.positions: at least one position")
        params = self.vehicle_params()
        names = [from_spec(p, params).name for p in self.positions]
        if self.seat is not None:
            pos, _ = self.seat_channels()
            need(pos is None or pos in names, f"sensors.seat.position = {pos!r}: not one of sensors.positions {names}")
        for i, w in enumerate(self.wheels):
            need(_is_real(w.amplitude_m) and _is_real(w.phase_rad),
                 f"wheels[{i}]: amplitude_m = {w.amplitude_m!r}, phase_rad = {w.phase_rad!r}: must be finite numbers")
            need(0 <= w.wheel <= 7, f"wheels[{i}].wheel = {w.wheel}: allowed 0..7")
            need(1 <= w.order <= 40, f"wheels[{i}].order = {w.order}: allowed 1..40")
            need(0 <= w.amplitude_m <= 5e-3, f"wheels[{i}].amplitude_m = {w.amplitude_m}: allowed [0, 0.005] m")
        if self.alignment is not None:
            al = self.design_alignment()
            assert al is not None
            half = params.geometry.carbody_length_m / 2
            s0, s1 = self.start_chainage_m, self.start_chainage_m + self.speed_mps * self.duration_s
            need(al.start_chainage_m <= s0 and s1 <= al.end_chainage_m,
                 f"alignment: covers {al.start_chainage_m:.0f}..{al.end_chainage_m:.0f} m but the run needs "
                 f"{s0:.0f}..{s1:.0f} m (car half length {half:.1f} m)")
        if self.wheel_defects is not None:
            self.wheels_config(params)
        if self.irregularity is not None:
            from .track import IrregularitySpec
            IrregularitySpec.from_dict(dict(self.irregularity), where="irregularity")
        need(self.max_speed_mps() <= params.max_speed_mps * 1.25 or self.allow_unstable,
             f"speed_mps = {self.max_speed_mps():.1f}: above 1.25 x the preset's maximum speed "
             f"{params.max_speed_mps:.1f} m/s (set allow_unstable: true to force)")

    # ---- derived --------------------------------------------------------------------------------
    def seat_channels(self) -> tuple[str | None, tuple[Any, ...]]:
        """(floor position name or None = the first, ``sensors.seat.SeatChannel`` tuple) of ``seat``."""
        from .sensors.seat import seat_channels_from_dict
        return seat_channels_from_dict(self.seat)

    def extension(self) -> dict[str, Any]:
        """``geometry_extension`` with defaults filled in (seed 000: 35 m, 300 m, identical rails)."""
        return {**GEOMETRY_EXTENSION_DEFAULTS, **(self.geometry_extension or {})}

    def vehicle_params(self) -> VehicleParams:
        params = get_preset(self.preset, self.payload)
        params = with_overrides(params, self.overrides)
        if not self.effects.get("flexible_modes", True) and params.flexible is not None:
            params = dataclasses.replace(params, flexible=dataclasses.replace(params.flexible, modes=()))
        return params

    def wheels_config(self, params: VehicleParams) -> Any:
        """``track_sim.wheels.wheel.WheelsConfig`` of ``wheel_defects`` (H3's schema: ``{radius_m, defects:
        [{wheelset 0..3, side left|right, harmonics, roughness, flats}]}``), radius defaulting to the preset's."""
        if self.wheel_defects is None:
            return None
        from .wheels.wheel import WheelsConfig
        data = dict(self.wheel_defects)
        data.setdefault("radius_m", params.geometry.wheel_radius_m)
        wc = WheelsConfig.from_dict(data, where="wheel_defects")
        for pos in wc.wheels:
            if pos.wheelset_index > 3:
                raise ValueError(f"wheel_defects: wheelset {pos.wheelset_index} outside 0..3")
        return wc

    def load_route(self) -> Any:
        """``track_sim.track.route.Route`` of ``route`` (file path or inline mapping), or None."""
        return None if self.route is None else _load_route(self.route)

    def max_speed_mps(self) -> float:
        if self.route is None:
            return float(self.speed_mps)
        r = self.load_route()
        return float(np.max(r.speed.speed_mps(np.linspace(r.start_m, r.end_m, 2001))))

    def chainage_at_time(self, t_s: np.ndarray) -> np.ndarray:
        """Car-centre chainage (m) at train time t (s); the route's speed profile when given."""
        if self.route is None:
            return self.start_chainage_m + self.speed_mps * np.asarray(t_s, dtype=float)
        return np.asarray(self.load_route().speed.chainage_at_time(t_s))

    def speed_at_chainage(self, s_m: np.ndarray) -> np.ndarray:
        if self.route is None:
            return np.full(np.shape(s_m), float(self.speed_mps))
        return np.asarray(self.load_route().speed.speed_mps(s_m))

    def design_alignment(self) -> Any:
        """``track_sim.track.alignment.Alignment`` of the inline ``alignment`` mapping or the route."""
        if self.route is not None:
            return self.load_route().alignment
        if self.alignment is None:
            return None
        from .track.alignment import Alignment
        return Alignment.from_dict(dict(self.alignment), where="alignment")

    @property
    def fs_solver_hz(self) -> float:
        return self.imu.fs_hz * self.oversample


MAX_DURATION_S = 31 * 86400.0
"""Longest scenario (s of train time). The streaming path (:func:`simulate_chunks`, ``sim_node``) holds
three track tiles and one solver segment whatever the duration (sim_node RSS flat at 214-228 MB over a
24 h run, docs/notes/track.md), so the cap is a sanity bound, not a memory one."""
MAX_BATCH_DURATION_S = 86400.0
"""Longest run :func:`simulate` (whole run in memory) accepts (s)."""

# allowed range of each numeric YAML key, quoted in type errors (the range itself is checked in validate)
_RANGES = {
    "speed_kmh": "[1.8, 540] km/h", "speed_mps": "[0.5, 150] m/s", "duration_s": "(0, 2678400] s (31 days)",
    "length_m": "> 0 m (duration (0, 2678400] s)", "start_chainage_m": "[-1e7, 1e7] m",
    "irregularity_scale": "[0, 100]", "geometry_filter_m": "[3, 1000] m or null",
    "solver.oversample": "integer 1..64", "solver.segment_s": "[10, 3600] s", "solver.pad_s": "[0, 120] s",
    "amplitude_m": "[0, 0.005] m", "phase_rad": "a finite angle in rad", "wheel": "integer 0..7",
    "order": "integer 1..40",
}


def _range_of(where: str, key: str) -> str:
    return _RANGES.get(where + key) or _RANGES.get(key, "a finite number")


def _is_real(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and bool(np.isfinite(v))


def _num(data: dict[str, Any], key: str, where: str = "") -> float:
    """``data[key]`` as a finite float; a text, a unit suffix, a bool, NaN or Inf raise ValueError naming
    the key (with ``where`` prefix, e.g. ``solver.``) and its allowed range."""
    v = data[key]
    if not _is_real(v):
        raise ValueError(f"{where}{key} = {v!r}: must be a finite number, allowed {_range_of(where, key)} "
                         "(plain number in SI units, no unit suffix)")
    return float(v)


def _int(data: dict[str, Any], key: str, where: str = "") -> int:
    """``data[key]`` as an integer (2.0 accepted, 2.5 / "2" refused with the key and range named)."""
    v = data[key]
    if not _is_real(v) or float(v) != int(v):
        raise ValueError(f"{where}{key} = {v!r}: must be an integer, allowed {_range_of(where, key)}")
    return int(v)


_ROUTE_CACHE: dict[str, Any] = {}


def _load_route(spec: str | dict[str, Any]) -> Any:
    from .track.route import Route
    if isinstance(spec, dict):
        return Route.from_dict(spec)
    if spec not in _ROUTE_CACHE:
        _ROUTE_CACHE[spec] = Route.from_yaml(spec)
    return _ROUTE_CACHE[spec]


@dataclass
class ImuSamples:
    """One IMU's samples: acc (n,3) m/s^2 including gravity (REP 145), gyro (n,3) rad/s, body axes."""

    acc_mps2: np.ndarray
    gyro_radps: np.ndarray


@dataclass
class SimulationResult:
    """Output of :func:`simulate` (or one chunk of :func:`simulate_chunks`)."""

    t_ns: np.ndarray
    imu: dict[str, ImuSamples]
    speed_mps: np.ndarray
    chainage_m: np.ndarray
    excitation: dict[str, np.ndarray] | None = None
    scenario: Scenario | None = None
    # sensors.seat channels (m/s^2, no DC, IMU rate), filled by simulate() only (zero-phase FFT filter of the run)
    seat: dict[str, np.ndarray] | None = None

    @staticmethod
    def concatenate(parts: list[SimulationResult]) -> SimulationResult:
        if not parts:
            raise ValueError("no chunks to concatenate")
        imu = {k: ImuSamples(np.concatenate([p.imu[k].acc_mps2 for p in parts]),
                             np.concatenate([p.imu[k].gyro_radps for p in parts])) for k in parts[0].imu}
        exc = None
        if parts[0].excitation is not None:
            exc = {k: np.concatenate([p.excitation[k] for p in parts], axis=-1)  # type: ignore[index]
                   for k in parts[0].excitation}
        return SimulationResult(np.concatenate([p.t_ns for p in parts]), imu,
                                np.concatenate([p.speed_mps for p in parts]),
                                np.concatenate([p.chainage_m for p in parts]), exc, parts[0].scenario)


# ---------------------------------------------------------------------------------------------------
def _outputs(model: VehicleModel, positions: list[SensorPosition]) -> Outputs:
    acc, rot = [], []
    for p in positions:
        if p.body == "car":
            jt, jr = model.carbody_point(p.x_m, p.y_m, p.z_m)
        elif p.body.startswith("bogie"):
            jt, jr = model.bogie_point(int(p.body[-1]), p.y_m, p.z_m)
        else:
            jt, jr = model.wheelset_point(int(p.body[-1]), p.y_m)
        acc.append(jt)
        rot.append(jr)
    # angles only for roll and pitch (gravity projection): rows 3j, 3j+1
    angle_rows = np.array([3 * j + k for j in range(len(positions)) for k in (0, 1)])
    return Outputs(np.vstack(acc), np.vstack(rot), angle_rows)


class _Excitation:
    """Rail inputs under each wheel at the wheel's own chainage (seed 000 'moving irregularity').

    The irregularity is the run's whole-route realisation (from ``s_lo`` over ``length``, on the
    ``dx`` grid), read by tiles (``track.stream``): memory O(solver segment), not O(route).
    ``whole_route=True`` builds the whole array at once (the former behaviour; tests compare the two).
    """

    def __init__(self, scen: Scenario, params: VehicleParams, model: VehicleModel,
                 whole_route: bool = False) -> None:
        self.scen = scen
        self.model = model
        self.r0 = params.geometry.wheel_radius_m
        self.wc = scen.wheels_config(params)
        vmax = scen.max_speed_mps()
        margin = params.geometry.carbody_length_m + vmax * (scen.pad_s + 1.0) + 50.0
        s_first = float(scen.chainage_at_time(np.array(0.0)))
        s_last = float(scen.chainage_at_time(np.array(scen.duration_s)))
        self.s_lo = s_first - margin
        length = s_last - s_first + 2 * margin
        self.irr = None
        self.track = None
        self.x_wheel = (float(np.min(model.wheel_x_m)), float(np.max(model.wheel_x_m)))
        if not whole_route:
            # a solver segment's inputs span (segment + 2 pad + 1 sample) of train time plus the wheelbase
            need_m = (scen.segment_s + 2 * scen.pad_s + 1.0) * vmax + params.geometry.carbody_length_m + 10.0
            self.track = self._tiles(scen, vmax, self.s_lo, length, need_m)
            return
        route = scen.load_route()
        if route is not None and (route.spectrum is not None or route.measured_csv is not None):
            if scen.effects.get("irregularity", True) and scen.irregularity_scale > 0:
                self.irr = route.irregularity(max(self.s_lo, route.start_m), min(self.s_lo + length, route.end_m))
        elif scen.irregularity is not None and scen.effects.get("irregularity", True) and scen.irregularity_scale > 0:
            from .track import IrregularitySpec, generate_irregularity
            spec = IrregularitySpec.from_dict(dict(scen.irregularity), where="irregularity")
            dx = min(0.25, vmax / scen.fs_solver_hz)
            dx = 0.25 if dx >= 0.25 else 0.25 / int(np.ceil(0.25 / dx))
            irr = generate_irregularity(spec, length, dx_m=dx, seed=scen.seed, start_m=np.floor(self.s_lo / dx) * dx)
            if scen.geometry_filter_m:
                from .track.measured import recording_car_filter
                irr = recording_car_filter(irr, float(scen.geometry_filter_m))
            elif scen.geometry_extension is not None:
                from .track.measured import extend_geometry, recording_car_filter
                ext = scen.extension()
                irr = extend_geometry(recording_car_filter(irr, float(ext["cutoff_m"])), spec,
                                      cutoff_wavelength_m=float(ext["cutoff_m"]),
                                      lambda_max_m=float(ext["lambda_max_m"]), seed=scen.seed + 100_003,
                                      identical_rails=bool(ext["identical_rails"]))
            self.irr = irr

    def inputs(self, s_centre: np.ndarray) -> np.ndarray:
        """(16, N): vertical (rail top minus wheel radial deviation) and lateral per wheel."""
        u = np.zeros((16, len(s_centre)))
        k = self.scen.irregularity_scale
        irr = self.irr
        if self.track is not None and len(s_centre):
            irr = self.track.window_m(float(np.min(s_centre)) + self.x_wheel[0],
                                      float(np.max(s_centre)) + self.x_wheel[1])
        for i in range(8):
            s = s_centre + self.model.wheel_x_m[i]
            left = i % 2 == 0
            if irr is not None:
                c = irr.chainage_m
                if self.scen.effects.get("vertical", True):
                    u[i] = k * np.interp(s, c, irr.z_left_m if left else irr.z_right_m)
                if self.scen.effects.get("lateral", True):
                    u[8 + i] = k * np.interp(s, c, irr.y_left_m if left else irr.y_right_m)
            if self.scen.effects.get("polygon", True) and self.wc is not None:
                # H3's out-of-roundness (polygons, roughness, flats by rigid contact), added to the rail
                u[i] += self.wc.get(i // 2, "left" if left else "right").profile_along_track(s, self.r0)
            if self.scen.effects.get("polygon", True):
                for w in self.scen.wheels:
                    if w.wheel == i:
                        beta = s / self.r0
                        # r = R - A sin(n(beta + beta0)): a smaller radius lowers the wheel centre
                        u[i] -= w.amplitude_m * np.sin(w.order * (beta + w.phase_rad))
        return u


    @staticmethod
    def _tiles(scen: Scenario, vmax: float, s_lo: float, length: float, need_m: float) -> Any:
        """``track.stream.TileCache`` of the same whole-route irregularity the ``whole_route`` branch of
        ``__init__`` builds (same grid, span, seed, filters), or None when the run has none."""
        from .track import IrregularitySpec, stream
        from .track.measured import recording_car_sos

        def span_dx(k0: int, k1: int, dx: float) -> float:   # RailIrregularity.dx_m of the whole span
            return float(((k1 - 1) * dx - k0 * dx) / (k1 - k0 - 1))

        stage: Any = None
        if not (scen.effects.get("irregularity", True) and scen.irregularity_scale > 0):
            return None
        route = scen.load_route()
        if route is not None and (route.spectrum is not None or route.measured_csv is not None):
            dx = route.dx_m
            a, b = max(s_lo, route.start_m), min(s_lo + length, route.end_m)
            a = np.ceil(a / dx - 1e-9) * dx                       # as Route.irregularity
            if route.measured_csv is not None:                    # the file is in memory anyway
                irr = route.measured().irregularity.slice(a, b)
                stage = stream.ArrayStage(irr, dx, int(round(irr.chainage_m[0] / dx)))
                sdx = irr.dx_m
            else:
                k0 = int(round(a / dx))
                n = int(np.ceil((b - a) / dx - 1e-9))
                stage = stream.SpectrumStage(route.spectrum, dx, route.seed, k0, k0 + n)
                sdx = span_dx(stage.k0, stage.k1, dx)
            if route.recording_car_cutoff_m is not None:
                stage = stream.ZeroPhaseSosStage(stage, recording_car_sos(sdx, route.recording_car_cutoff_m))
        elif scen.irregularity is not None:
            spec = IrregularitySpec.from_dict(dict(scen.irregularity), where="irregularity")
            dx = min(0.25, vmax / scen.fs_solver_hz)
            dx = 0.25 if dx >= 0.25 else 0.25 / int(np.ceil(0.25 / dx))
            k0 = int(round(np.floor(s_lo / dx) * dx / dx))
            stage = stream.SpectrumStage(spec, dx, scen.seed, k0, k0 + int(np.ceil(length / dx - 1e-9)))
            sdx = span_dx(stage.k0, stage.k1, dx)
            if scen.geometry_filter_m:
                stage = stream.ZeroPhaseSosStage(stage, recording_car_sos(sdx, float(scen.geometry_filter_m)))
            elif scen.geometry_extension is not None:
                ext = scen.extension()
                filt = stream.ZeroPhaseSosStage(stage, recording_car_sos(sdx, float(ext["cutoff_m"])))
                stage = stream.ExtensionStage(filt, spec, cutoff_wavelength_m=float(ext["cutoff_m"]),
                                              lambda_max_m=float(ext["lambda_max_m"]), seed=scen.seed + 100_003,
                                              identical_rails=bool(ext["identical_rails"]))
        if stage is None:
            return None
        # tiles of at least half a segment's need: any segment's window then spans <= 3 tiles
        tile_n = max(stream.DEFAULT_TILE_N, int(np.ceil(need_m / stage.dx_m / 2)) + 4)
        return stream.TileCache(stage, tile_n=tile_n, keep=3)


def quasi_static_body(alignment: Any, s_centre: np.ndarray, speed_mps: float | np.ndarray,
                      accel_mps2: float | np.ndarray = 0.0) -> dict[str, np.ndarray]:
    """Quasi-static car-body motion in the design alignment (seed 002 s.3, seed 000 s.4.4-4.5).

    The car body is taken to follow the track plane: roll = track roll (-cant angle, REP 103),
    pitch = -gradient. Kinematic acceleration in body axes: centripetal v^2 kappa (y, z components
    through the roll), vertical-curve v^2 kappa_v; angular rates: roll v d(roll)/ds, pitch -v kappa_v,
    yaw v kappa. Gravity is added by the IMU model through roll and pitch.
    """
    st = alignment.evaluate(s_centre)
    roll = st.track_roll_rad
    pitch = -np.arctan(st.gradient)
    v2 = np.asarray(speed_mps) ** 2
    a_c = v2 * st.curvature_1pm
    acc = np.stack([np.zeros_like(a_c) + accel_mps2, a_c * np.cos(roll),
                    a_c * np.sin(roll) + v2 * st.vertical_curvature_1pm])
    dcant = st.dcant_ds / (st.rail_centre_distance_m * np.sqrt(1 - (st.cant_m / st.rail_centre_distance_m) ** 2))
    rate = np.stack([-speed_mps * dcant, -speed_mps * st.vertical_curvature_1pm, speed_mps * st.curvature_1pm])
    return {"acc": acc, "rate": rate, "roll": roll, "pitch": pitch}


def simulate_chunks(scenario: Scenario, chunk_s: float = 1.0, progress: bool = False) -> Iterator[SimulationResult]:
    """Stream the run as consecutive chunks of ``chunk_s`` seconds (the last may be shorter).

    The solver works on ``segment_s`` blocks (frequency solver: each padded by ``pad_s`` on both sides so
    that the FFT's wrap-around transient has decayed; time solvers: state carried over), the IMU model is
    streaming, so the samples do not depend on ``chunk_s``.
    """
    scen = scenario
    scen.validate()
    params = scen.vehicle_params()
    model = build_model(params)
    v_min = 1.0   # creep damping ~ 1/v: the linear wheel-rail model is evaluated at >= 1 m/s
    check_stable(model, scen.max_speed_mps(), scen.allow_unstable)
    systems: dict[float, ModalSystem] = {}
    positions = [from_spec(p, params) for p in scen.positions]
    outs = _outputs(model, positions)
    exc = _Excitation(scen, params, model, whole_route=_WHOLE_ROUTE)
    alignment = scen.design_alignment()
    fs = scen.fs_solver_hz
    n_total = int(round(scen.duration_s * fs))
    q = scen.oversample
    n_out_total = -(-n_total // q)
    imus = {p.name: ImuModel(scen.imu, fs, np.random.default_rng([scen.seed, 7, j]))
            for j, p in enumerate(positions)}
    stamp_rng = np.random.default_rng([scen.seed, 11])
    stamps = TimestampStream(0, n_out_total, scen.imu.fs_hz, scen.imu.timestamp_jitter_ns, stamp_rng)
    seg = int(round(scen.segment_s * fs))
    pad = int(round(scen.pad_s * fs))
    x_state = None
    chunk_out = max(int(round(chunk_s * scen.imu.fs_hz)), 1)
    buf: list[SimulationResult] = []
    buffered = 0
    out_done = 0
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=round(scen.duration_s), unit="s sim", desc=scen.name)
    for start in range(0, n_total, seg):
        stop = min(start + seg, n_total)
        if scen.solver == "frequency":
            import scipy.fft
            n_fft = scipy.fft.next_fast_len(stop - start + 2 * pad, real=True)
            idx = np.arange(start - pad, start - pad + n_fft)
        elif scen.solver == "time":
            idx = np.arange(start, stop + 1)    # one extra sample: the state handed to the next segment
        else:
            idx = np.arange(start, stop)
        s_c = scen.chainage_at_time(idx / fs)
        u = exc.inputs(s_c)
        v_all = np.maximum(scen.speed_at_chainage(s_c), v_min)
        v = float(np.mean(v_all))
        key = round(v, 1)
        if scen.solver == "frequency":
            if key not in systems:
                systems[key] = ModalSystem.build(model, v)
            system = systems[key]
            # with oversampling and the anti-alias filter on, content above the IMU Nyquist frequency
            # would be removed anyway: band-limit there (halves the work)
            f_max = 0.5 * scen.imu.fs_hz if (q > 1 and scen.imu.antialias) else None
            resp = solve_periodic(model, system, u, fs, outs, f_max_hz=f_max)
            sl = slice(pad, pad + stop - start)
            acc, rate, ang = resp.acc[:, sl], resp.rate[:, sl], resp.angle[:, sl]
            u_keep = u[:, sl]
        elif scen.solver == "time":
            resp, x_state = solve_linear(model, v_all, u, fs, outs, x0=x_state)
            m_keep = stop - start
            acc, rate, ang = resp.acc[:, :m_keep], resp.rate[:, :m_keep], resp.angle[:, :m_keep]
            u_keep = u[:, :m_keep]
        else:
            # nonlinear contact: step at NL_SUBSTEPS x the solver rate, inputs linearly interpolated,
            # outputs low-passed (polyphase FIR) back to the solver rate; state carried across segments
            import scipy.signal
            sub = NL_SUBSTEPS
            t_fine = np.arange((stop - start) * sub) / sub
            u_next = exc.inputs(scen.chainage_at_time(np.array([stop / fs])))
            u_ext = np.hstack([u, u_next])
            u_fine = np.vstack([np.interp(t_fine, np.arange(u_ext.shape[1]), row) for row in u_ext])
            st: list = []
            resp, _ = solve_nonlinear(model, v, u_fine, fs * sub, outs, x0=x_state, state_out=st)
            x_state = st[0]
            acc, rate, ang = (scipy.signal.resample_poly(arr, 1, sub, axis=1)
                              for arr in (resp.acc, resp.rate, resp.angle))
            u_keep = u
        qs = None
        if alignment is not None and scen.effects.get("quasi_static", True):
            s_keep = scen.chainage_at_time(np.arange(start, stop) / fs)
            route = scen.load_route()
            acc_x = route.speed.accel_mps2(s_keep) if route is not None else 0.0
            qs = quasi_static_body(alignment, s_keep, scen.speed_at_chainage(s_keep), acc_x)
        imu_out: dict[str, ImuSamples] = {}
        for j, p in enumerate(positions):
            a = acc[3 * j: 3 * j + 3].T
            g = rate[3 * j: 3 * j + 3].T
            roll, pitch = ang[2 * j], ang[2 * j + 1]
            if qs is not None:
                a = a + qs["acc"].T
                g = g + qs["rate"].T
                roll = roll + qs["roll"]
                pitch = pitch + qs["pitch"]
            am, gm = imus[p.name].process(a, g, roll, pitch)
            imu_out[p.name] = ImuSamples(am, gm)
        m = len(next(iter(imu_out.values())).acc_mps2)
        k_out = np.arange(out_done, out_done + m)
        truth = None
        if scen.truth:
            truth = {"vertical_m": u_keep[:8, ::q], "lateral_m": u_keep[8:, ::q]}
        s_out = scen.chainage_at_time(k_out / scen.imu.fs_hz)
        res = SimulationResult(stamps.take(out_done, out_done + m), imu_out, scen.speed_at_chainage(s_out), s_out,
                               truth, scen)
        out_done += m
        buf.append(res)
        buffered += m
        if buffered >= chunk_out:
            merged = SimulationResult.concatenate(buf) if len(buf) > 1 else buf[0]
            k = 0
            while buffered - k >= chunk_out:      # views into the merged segment, no copies
                yield _slice(merged, k, k + chunk_out)
                k += chunk_out
            buf = [_slice(merged, k, buffered)] if buffered > k else []
            buffered -= k
    if buffered:
        yield SimulationResult.concatenate(buf)
    if bar is not None:
        bar.close()


def _slice(r: SimulationResult, a: int, b: int) -> SimulationResult:
    exc = None if r.excitation is None else {k: v[..., a:b] for k, v in r.excitation.items()}
    return SimulationResult(r.t_ns[a:b], {k: ImuSamples(s.acc_mps2[a:b], s.gyro_radps[a:b]) for k, s in r.imu.items()},
                            r.speed_mps[a:b], r.chainage_m[a:b], exc, r.scenario)


def simulate(scenario: Scenario, progress: bool = False) -> SimulationResult:
    """Whole run at once (concatenation of :func:`simulate_chunks` with segment-sized chunks), plus the
    ``sensors.seat`` channels when asked (the floor IMU signal of that position through H, seed 000 s.3.3).

    Holds every sample in memory, so it refuses runs longer than :data:`MAX_BATCH_DURATION_S` (one day:
    ~1 GB per IMU position at 200 Hz); longer runs stream through :func:`simulate_chunks` (``sim_node``)."""
    if scenario.duration_s > MAX_BATCH_DURATION_S:
        raise ValueError(f"duration_s = {scenario.duration_s:.0f} s: a whole-run simulation is limited to "
                         f"{MAX_BATCH_DURATION_S:.0f} s (it holds every sample in memory); stream longer runs "
                         "with simulate_chunks or sim_node")
    res = SimulationResult.concatenate(list(simulate_chunks(scenario, chunk_s=scenario.segment_s,
                                                            progress=progress)))
    if scenario.seat is not None:
        from .sensors.seat import seat_signals
        pos, channels = scenario.seat_channels()
        res.seat = seat_signals(res.imu[pos or next(iter(res.imu))].acc_mps2, scenario.imu.fs_hz, channels)
    return res


def load(path: str | Path) -> Scenario:
    """Shorthand for :meth:`Scenario.from_yaml`."""
    return Scenario.from_yaml(path)


__all__ = ["ALLOWED_RATES_HZ", "EFFECTS", "MAX_BATCH_DURATION_S", "MAX_DURATION_S", "SOLVERS", "ImuSamples",
           "Scenario", "SimulationResult", "WheelPolygon",
           "load", "simulate", "simulate_chunks"]
