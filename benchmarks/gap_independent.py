"""The gap diagnosis checked on recordings made by an independent model (issue 7).

'Measured' runs come from :mod:`independent_model` (FE-beam car body, FRA track, frequency-domain
solution; no code shared with track_sim's vehicle or the diagnosis' reference model) with known effects
and model-form noise (every parameter of the model scaled by U(0.9, 1.1), a different sensor noise
floor, ±3 % speed variation, an unknown odometer offset). The user's simulator is the same model form with
nominal parameters and without the effect, driven through the diagnosis' backend protocol; the diagnosis
runs blind (it is told neither the effect nor the model). Scored: the first-ranked effect is a true one
(top-1), every true effect in the first two (top-2), the effects it names, and the held-out shrink.

    python benchmarks/gap_independent.py [--cases a,b] [--seed S]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import independent_model as im  # noqa: E402

from comfort_nodes.diagnosis.diagnose import diagnose  # noqa: E402

# case name -> (effects hidden in the 'measured' run, what the user's scenario lacks)
CASES = ("long_wavelength", "wheel_polygon", "flexible_modes", "long_wavelength+wheel_polygon",
         "flexible_modes+wheel_polygon", "long_wavelength+sensor_highpass")


@dataclass
class IndependentResult:
    case: str
    hidden: list[str]
    ranking: list[str]
    identified: list[str]
    top1: bool
    top2: bool
    params: dict
    held_out_reduction: float
    seconds_cpu: float


def make_case(name: str, seed: int) -> tuple[im.BeamScenario, im.BeamScenario, list[str]]:
    """(truth, user, hidden effect keys)."""
    rng = np.random.default_rng([seed, sum(map(ord, name))])
    user = im.BeamScenario(track_seed=int(rng.integers(1, 10**6)))
    truth = im.perturbed(user, rng, 0.10)
    hidden = name.split("+")
    for key in hidden:
        if key == "long_wavelength":
            user.geometry_filter_m = 35.0  # the user's geometry came through a 35 m recording-car filter
        elif key == "wheel_polygon":
            ws = 0 if "long_wavelength" in hidden else int(rng.integers(0, 4))
            order = 3 if "long_wavelength" in hidden else int(rng.integers(2, 8))
            truth.polygons = [{"wheelset": ws, "order": order, "amplitude_m": float(rng.uniform(0.12e-3, 0.25e-3)),
                               "phase": float(rng.uniform(0, 6.28))}]
        elif key == "flexible_modes":
            user.flexible = False  # the user's car body is rigid; the truth bends
        elif key == "sensor_highpass":
            # a 1st-order RC piezo (the diagnosis' model of it is a 2nd-order Butterworth: a model-form error);
            # above the long waves' band edge v/35 m (0.7-1.1 Hz here), where the two can be told apart
            truth.piezo_hz = float(rng.uniform(1.2, 2.0))
        else:
            raise KeyError(key)
    return truth, user, hidden


def _run(scn: im.BeamScenario, v0: float, x0: float, offset_m: float, seed: int, name: str, duration_s: float):
    t = np.arange(0, duration_s, 1 / scn.fs_hz)
    rng = np.random.default_rng(seed)
    v = v0 * (1 + 0.03 * np.sin(2 * np.pi * t / float(rng.uniform(25, 50)) + float(rng.uniform(0, 6.28))))
    rec = im.simulate(scn, t, v, x0, noise_seed=seed, name=name)
    rec.speed_mps = v + rng.normal(0, 0.02, len(v))
    rec.chainage_m = rec.chainage_m - offset_m
    return rec


def run_case(name: str, seed: int = 0, duration_s: float = 30.0) -> IndependentResult:
    c0 = time.process_time()
    truth, user, hidden = make_case(name, seed)
    rng = np.random.default_rng([seed, 7, len(name)])
    v = float(rng.uniform(25.0, 38.0))
    offset = float(rng.uniform(-20, 20))
    meas = _run(truth, v, 600.0, offset, seed * 100 + 1, "measured-independent", duration_s)
    check = _run(truth, v * 0.78, 2800.0, offset, seed * 100 + 2, "check-independent", duration_s)
    d = diagnose(meas, im.IndependentBackend(user), [check])
    rank = d.ranking
    best = d.combination if d.combination is not None else (d.candidates[0] if d.candidates else None)
    held = float(best.held_out.get("mean_reduction_band_db", float("nan"))) if best is not None and best.held_out else float("nan")
    params = {c.key: c.params for c in d.candidates if c.key in hidden}
    return IndependentResult(name, hidden, rank, d.identified, bool(rank and rank[0] in hidden),
                             set(hidden) <= set(rank[:2]), params, held, time.process_time() - c0)


def run(cases: tuple[str, ...] = CASES, seed: int = 0, verbose: bool = False) -> list[IndependentResult]:
    out = []
    for name in cases:
        r = run_case(name, seed)
        out.append(r)
        if verbose:
            print(f"{name:34s} ranked {r.ranking[:3]} named {r.identified} top1 {r.top1} top2 {r.top2} "
                  f"held-out {r.held_out_reduction:.2f} params {r.params} ({r.seconds_cpu:.0f} s CPU)", flush=True)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    res = run(tuple(a.cases.split(",")), a.seed, verbose=True)
    print(f"top-1 {np.mean([r.top1 for r in res]):.2f}, top-2 {np.mean([r.top2 for r in res]):.2f}, "
          f"named exactly {np.mean([set(r.identified) == set(r.hidden) for r in res]):.2f} over {len(res)} cases")
    return 0


if __name__ == "__main__":
    sys.exit(main())
