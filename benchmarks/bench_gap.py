"""Blind benchmark of the sim-to-real gap diagnosis (issue 7).

    python benchmarks/bench_gap.py [--quick] [-K N] [--seed S] [--json OUT.json]

K cases (50; --quick: 6) whose 'measured' run has one or two hidden effects with random parameters plus
model-form noise; the diagnosis runs blind. Prints top-1 / top-2 identification (goals 90 % / 97 %), the
share of cases whose named effects are exactly the hidden ones, the held-out shrink for correctly
identified effects (goal 70 % of the effect-attributable gap), parameter errors and the confusion matrix,
then the same diagnosis on the independent model's cases. Baselines (same process, same cases): top-1
by the signature scores alone, without re-simulation; named exactly under the earlier pair rule
(fitting-part shrink > 15 % alone).

Sharded (the same cases, in parallel processes, merged afterwards):

    python benchmarks/bench_gap.py -K 50 --shard 0/2 --save A.pkl   # cases 0, 2, 4, ...
    python benchmarks/bench_gap.py -K 50 --shard 1/2 --save B.pkl
    python benchmarks/bench_gap.py --independent --save C.pkl
    python benchmarks/bench_gap.py --merge A.pkl B.pkl C.pkl [--json OUT.json]
    python benchmarks/bench_gap.py --merge A.pkl B.pkl --rerank   # the ranking re-read with the current code

A shard's file is rewritten after every case, so shards stopped early merge into the cases done.
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import time
from pathlib import Path

import numpy as np

from comfort_nodes.diagnosis.benchmark import confusion_text, run_cases, summarise

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _progress(k: int, verbose: bool):  # noqa: ANN202
    done = []

    def prog(r) -> None:  # noqa: ANN001
        done.append(r)
        if verbose:
            print(f"case {r.case.index} ({len(done)}/{k}): hidden {sorted(r.case.hidden)} ranked {r.ranking[:2]} "
                  f"named {r.identified} {'OK' if r.top1 else 'MISS'} (pair held-out min shrink "
                  f"{r.pair_rule.get('held_out_min_shrink', float('nan')):.2f}, scale change "
                  f"{r.pair_rule.get('scale_change')}; {r.seconds:.0f} s)", file=sys.stderr, flush=True)

    return prog


def _independent(quick: bool, seed: int, verbose: bool) -> list:
    import gap_independent as gi

    return gi.run(("long_wavelength+wheel_polygon",) if quick else gi.CASES, seed, verbose=verbose)


def rows(s: dict, ind: list, k: int, wall: float) -> list[dict]:
    base = s["top1_signature_only"]
    k1 = s["k_single"]
    out = [
        {"figure": f"gap top-1 identification (K={k})", "goal": ">= 0.90", "value": s["top1"], "unit": "fraction",
         "baseline": base, "ratio": s["top1"] / base if base else None, "pass": s["top1"] >= 0.90},
        {"figure": f"gap top-2 identification (K={k})", "goal": ">= 0.97", "value": s["top2"], "unit": "fraction",
         "baseline": None, "ratio": None, "pass": s["top2"] >= 0.97},
        {"figure": f"gap effects named exactly (K={k})", "goal": "report", "value": s["named_exactly"],
         "unit": "fraction", "baseline": s["named_exactly_fit_only"],
         "ratio": s["named_exactly"] / s["named_exactly_fit_only"] if s["named_exactly_fit_only"] else None,
         "pass": True},
        {"figure": f"gap spurious second effect named, single-effect cases ({k1} of {k})", "goal": "report",
         "value": s["spurious_second"] / k1 if k1 else 0.0, "unit": "fraction", "baseline": None, "ratio": None,
         "pass": True},
        {"figure": f"gap second effect not named, two-effect cases ({k - k1} of {k})", "goal": "report",
         "value": s["missed_second"] / (k - k1) if k > k1 else 0.0, "unit": "fraction", "baseline": None,
         "ratio": None, "pass": True},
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
    if ind:  # the same diagnosis on recordings of an independent model (benchmarks/independent_model.py)
        ind_top2 = float(np.mean([r.top2 for r in ind]))
        ind_named = float(np.mean([set(r.identified) == set(r.hidden) for r in ind]))
        out += [
            {"figure": f"gap independent-model top-2 identification ({len(ind)} cases)", "goal": ">= 0.97",
             "value": ind_top2, "unit": "fraction", "baseline": None, "ratio": None, "pass": ind_top2 >= 0.97},
            {"figure": f"gap independent-model effects named exactly ({len(ind)} cases)", "goal": "report",
             "value": ind_named, "unit": "fraction", "baseline": None, "ratio": None, "pass": True},
        ]
    return out


def _report(s: dict, json_out: str | None, verbose: bool) -> None:
    if json_out:
        Path(json_out).write_text(json.dumps(s, indent=1, default=float))
    if verbose:
        print(confusion_text(s))
        print("median parameter error (reported fit: a two-effect case's second member from its conditional fit): "
              + ", ".join(f"{a} {100 * b:.0f} %" for a, b in s["param_error_median"].items()))
        print("median parameter error, unconditional (first-stage) fits as read before session 6: "
              + ", ".join(f"{a} {100 * b:.0f} %" for a, b in s.get("param_error_median_stage1", {}).items()))
        print(f"all cases (K = {s['k']}): top-1 {s['top1']:.3f}, top-2 {s['top2']:.3f}, named exactly {s['named_exactly']:.3f}; "
              f"cases the oracle calls separable ({s['k_separable']}): top-1 {s.get('top1_separable', float('nan')):.3f}, "
              f"top-2 {s['top2_separable']:.3f}, named exactly {s.get('named_exactly_separable', float('nan')):.3f}")
        for c in s["cases"]:
            if not (c["top1"] and c["top2"]):
                print(f"  miss: hidden {dict(c['hidden'])} ranked {c['ranking'][:3]} named {c['identified']} "
                      f"oracle share {c.get('oracle_share') or c['separability']}")
        print(f"named exactly {s['named_exactly']:.3f} (earlier pair rule {s['named_exactly_fit_only']:.3f}); "
              f"spurious second effect in {s['spurious_second']}/{s['k_single']} single-effect cases; second effect "
              f"not named in {s['missed_second']}/{s['k'] - s['k_single']} two-effect cases; alignment error max "
              f"{s['offset_error_m_max']:.2f} m")


def run(quick: bool, k: int | None = None, seed: int = 0, verbose: bool = False, json_out: str | None = None) -> list[dict]:
    k = k or (6 if quick else 50)
    t0 = time.perf_counter()
    s = summarise(run_cases(range(k), seed, _progress(k, verbose), 30.0 if quick else 40.0))
    wall = time.perf_counter() - t0
    _report(s, json_out, verbose)
    return rows(s, _independent(quick, seed, verbose), k, wall)


def _print(rs: list[dict]) -> None:
    for r in rs:
        ratio = f"{r['ratio']:.2f}" if r["ratio"] is not None else "-"
        base = f"{r['baseline']:.3f}" if isinstance(r["baseline"], float) else "-"
        print(f"{r['figure']:<62} {r['value']:>8.3f} {r['unit']:<9} goal {r['goal']:<8} baseline {base:<6} "
              f"ratio {ratio:<5} {'PASS' if r['pass'] else 'FAIL'}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="K = 6 short cases")
    ap.add_argument("-K", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", default=None, help="write the benchmark summary (per-case results) to this file")
    ap.add_argument("--shard", default=None, help="I/N: run only the cases i with i %% N == I (with --save)")
    ap.add_argument("--independent", action="store_true", help="only the independent-model cases (with --save)")
    ap.add_argument("--save", default=None, help="pickle the shard's results here")
    ap.add_argument("--floor-only", action="store_true",
                    help="the recording car has car-body floor IMUs only (no bogie-frame IMUs); same cases")
    ap.add_argument("--merge", nargs="+", default=None, help="summarise pickled shards")
    ap.add_argument("--rerank", action="store_true",
                    help="with --merge: re-read each case's ranking with the current code from its slim diagnosis "
                         "(CaseResult.slim; ranking rules of Diagnosis.ranking only, no re-simulation)")
    a = ap.parse_args()
    k = a.K or (6 if a.quick else 50)
    if a.merge:
        blind, ind, wall = [], [], 0.0
        for f in a.merge:
            d = pickle.loads(Path(f).read_bytes())
            blind += d.get("blind", [])
            ind += d.get("independent", [])
            wall = max(wall, d["wall_s"])
        blind.sort(key=lambda r: r.case.index)
        if a.rerank:
            for r in blind:
                if getattr(r, "slim", None) is None:
                    raise SystemExit(f"case {r.case.index}: no slim diagnosis in the shard (saved before it was kept)")
                r.ranking = r.slim.ranking
                r.top1 = bool(r.ranking and r.ranking[0] in r.case.hidden)
                r.top2 = set(r.case.hidden) <= set(r.ranking[:2])
        s = summarise(blind)
        _report(s, a.json, True)
        _print(rows(s, ind, len(blind), wall))
        return 0
    if a.shard or a.independent:
        t0 = time.perf_counter()
        out: dict = {}
        if a.independent:
            out["independent"] = _independent(a.quick, a.seed, True)
        else:
            i, n = (int(x) for x in a.shard.split("/"))
            prog = _progress(len(range(i, k, n)), True)
            out["blind"] = []

            def save(r) -> None:  # noqa: ANN001  (after every case: a shard stopped early keeps what it did)
                prog(r)
                out["blind"].append(r)
                out["wall_s"] = time.perf_counter() - t0
                Path(a.save).write_bytes(pickle.dumps(out))

            run_cases(range(i, k, n), a.seed, save, 30.0 if a.quick else 40.0, not a.floor_only)
        out["wall_s"] = time.perf_counter() - t0
        Path(a.save).write_bytes(pickle.dumps(out))
        return 0
    _print(run(a.quick, a.K, a.seed, verbose=True, json_out=a.json))
    return 0


if __name__ == "__main__":
    sys.exit(main())
