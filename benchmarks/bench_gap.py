"""Blind benchmark of the sim-to-real gap diagnosis (issue 7).

    python benchmarks/bench_gap.py [--quick] [-K N] [--seed S]

K cases (50; --quick: 6) whose 'measured' run has one or two hidden effects with random parameters plus
model-form noise; the diagnosis runs blind. Prints top-1 / top-2 identification (goals 90 % / 97 %), the
held-out shrink for correctly identified effects (goal 70 % of the effect-attributable gap), parameter
errors and the confusion matrix. Baseline (same process, same cases): ranking by the signature scores
alone, without re-simulation.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from comfort_nodes.diagnosis.benchmark import confusion_text, run_benchmark


def run(quick: bool, k: int | None = None, seed: int = 0, verbose: bool = False) -> list[dict]:
    k = k or (6 if quick else 50)
    t0 = time.perf_counter()
    done = []

    def prog(r) -> None:  # noqa: ANN001
        done.append(r)
        if verbose:
            print(f"case {len(done)}/{k}: hidden {sorted(r.case.hidden)} ranked {r.ranking[:2]} "
                  f"{'OK' if r.top1 else 'MISS'} ({r.seconds:.0f} s)", file=sys.stderr, flush=True)

    s = run_benchmark(k, seed, progress=prog, duration_s=30.0 if quick else 40.0)
    wall = time.perf_counter() - t0
    if verbose:
        print(confusion_text(s))
        print("median parameter error: " + ", ".join(f"{a} {100 * b:.0f} %" for a, b in s["param_error_median"].items()))
    base = s["top1_signature_only"]
    blind = [
        {"figure": f"gap top-1 identification (K={k})", "goal": ">= 0.90", "value": s["top1"], "unit": "fraction",
         "baseline": base, "ratio": s["top1"] / base if base else None, "pass": s["top1"] >= 0.90},
        {"figure": f"gap top-2 identification (K={k})", "goal": ">= 0.97", "value": s["top2"], "unit": "fraction",
         "baseline": None, "ratio": None, "pass": s["top2"] >= 0.97},
        {"figure": f"gap top-2 identification, cases with separable effects ({s['k_separable']} of {k})",
         "goal": "report", "value": s["top2_separable"], "unit": "fraction", "baseline": None, "ratio": None,
         "pass": True},
        {"figure": "gap held-out shrink, share of effect-attributable gap closed", "goal": ">= 0.70",
         "value": s["held_out_attributable_mean"], "unit": "fraction", "baseline": s["held_out_reduction_mean"],
         "ratio": None, "pass": s["held_out_attributable_mean"] >= 0.70},
        {"figure": "gap diagnosis time per case", "goal": "report", "value": s["seconds_per_case"], "unit": "s",
         "baseline": None, "ratio": None, "pass": True},
        {"figure": "gap benchmark wall time", "goal": "report", "value": wall, "unit": "s", "baseline": None,
         "ratio": None, "pass": True},
    ]
    # the same diagnosis on recordings of an independent model (benchmarks/independent_model.py)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import gap_independent as gi

    ind_cases = ("long_wavelength+wheel_polygon",) if quick else gi.CASES
    ind = gi.run(ind_cases, seed, verbose=verbose)
    ind_top2 = float(np.mean([r.top2 for r in ind]))
    ind_named = float(np.mean([set(r.identified) == set(r.hidden) for r in ind]))
    return blind + [
        {"figure": f"gap independent-model top-2 identification ({len(ind)} cases)", "goal": ">= 0.97",
         "value": ind_top2, "unit": "fraction", "baseline": None, "ratio": None, "pass": ind_top2 >= 0.97},
        {"figure": f"gap independent-model effects named exactly ({len(ind)} cases)", "goal": "report",
         "value": ind_named, "unit": "fraction", "baseline": None, "ratio": None, "pass": True},
    ]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="K = 6 short cases")
    ap.add_argument("-K", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    rows = run(a.quick, a.K, a.seed, verbose=True)
    for r in rows:
        ratio = f"{r['ratio']:.2f}" if r["ratio"] is not None else "-"
        base = f"{r['baseline']:.3f}" if isinstance(r["baseline"], float) else "-"
        print(f"{r['figure']:<62} {r['value']:>8.3f} {r['unit']:<9} goal {r['goal']:<8} baseline {base:<6} "
              f"ratio {ratio:<5} {'PASS' if r['pass'] else 'FAIL'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
