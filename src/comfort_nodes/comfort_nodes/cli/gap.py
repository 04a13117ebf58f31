"""comfort-gap: sim-to-real gap diagnosis of a recording against its simulation.

    comfort-gap --measured BAG --scenario SCENARIO.yaml [--check BAG ...] -o OUT
    comfort-gap benchmark [-K N] [--seed S] [-o OUT]

BAG: a rosbag2 directory or .mcap with /imu/<position> (sensor_msgs/Imu) and /train/odom
(nav_msgs/Odometry), or a .npz written by Recording.save_npz. SCENARIO.yaml: a track_sim scenario, or a
reference-model scenario (``model: surrogate``). Writes OUT/report.html and OUT/gap.json (schema
comfort-gap/1, documented in comfort_nodes.diagnosis.report).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _diagnose_main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="comfort-gap", description="Sim-to-real gap diagnosis: where the gap lies, "
                                 "which unmodelled effect causes it, how far it shrinks, checked on held-out data. "
                                 "Subcommand: 'comfort-gap benchmark --help' runs the blind benchmark.")
    ap.add_argument("--measured", required=True, help="measured recording (rosbag2 dir, .mcap or .npz)")
    ap.add_argument("--scenario", required=True, help="simulation scenario YAML the user believes describes the run")
    ap.add_argument("--check", nargs="*", default=[], help="further recordings (other runs/speeds) for the held-out check")
    ap.add_argument("-o", "--out", required=True, help="output directory (report.html, gap.json, figures)")
    ap.add_argument("--fit-fraction", type=float, default=0.5, help="share of the run's chainage used for fitting (0.2-0.8)")
    ap.add_argument("--max-lag-m", type=float, default=100.0, help="largest chainage offset searched by the alignment (m)")
    a = ap.parse_args(argv)
    if not 0.2 <= a.fit_fraction <= 0.8:
        ap.error(f"--fit-fraction {a.fit_fraction}: allowed 0.2-0.8")
    from tqdm import tqdm

    from comfort_nodes.diagnosis.backend import backend_from_yaml
    from comfort_nodes.diagnosis.diagnose import diagnose
    from comfort_nodes.diagnosis.recording import load_recording
    from comfort_nodes.diagnosis.report import write_report

    try:
        meas = load_recording(a.measured)
        checks = [load_recording(c) for c in a.check]
        backend = backend_from_yaml(a.scenario)
    except (OSError, ValueError, RuntimeError, KeyError) as exc:
        print(f"comfort-gap: {exc}", file=sys.stderr)
        return 2
    bar = tqdm(total=16, desc="comfort-gap", unit="step", file=sys.stderr)

    def say(msg: str) -> None:
        bar.set_postfix_str(msg)
        bar.update(1)

    d = diagnose(meas, backend, checks, a.fit_fraction, a.max_lag_m, progress=say)
    bar.close()
    doc = write_report(d, a.out)
    print(doc["verdict"])
    print(f"identified: {', '.join(doc['identified']) or 'none'}; report: {Path(a.out) / 'report.html'}")
    return 0


def _benchmark_main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="comfort-gap benchmark", description="Blind benchmark: K cases whose "
                                 "'measured' data has one or two hidden effects plus model-form noise; scores top-1/top-2 "
                                 "identification, parameter error and held-out shrink, prints the confusion matrix.")
    ap.add_argument("-K", type=int, default=50, help="number of cases (default 50)")
    ap.add_argument("--seed", type=int, default=0, help="random seed of the case generator")
    ap.add_argument("--duration-s", type=float, default=40.0, help="length of each run (s)")
    ap.add_argument("-o", "--out", default=None, help="write benchmark.json here")
    ap.add_argument("--floor-only", action="store_true", help="the recording car has car-body floor IMUs only "
                    "(default: also one IMU on each bogie frame, /imu/bogie_front and /imu/bogie_rear)")
    a = ap.parse_args(argv)
    if a.K < 1:
        ap.error("-K must be >= 1")
    from tqdm import tqdm

    from comfort_nodes.diagnosis.benchmark import confusion_text, run_benchmark

    bar = tqdm(total=a.K, desc="blind cases", unit="case", file=sys.stderr)
    s = run_benchmark(a.K, a.seed, progress=lambda r: bar.update(1), duration_s=a.duration_s,
                      frame_sensors=not a.floor_only)
    bar.close()
    print(f"K = {s['k']}, seed = {a.seed}")
    print(f"top-1 {100 * s['top1']:.0f} % (goal >= 90 %), top-2 {100 * s['top2']:.0f} % (goal >= 97 %); top-2 over the "
          f"{s['k_separable']} cases whose effects are separable from model-form noise {100 * s['top2_separable']:.0f} %")
    print(f"held-out shrink, correctly identified: {100 * s['held_out_attributable_mean']:.0f} % of the effect-attributable "
          f"gap (goal >= 70 %); raw band-level distance {100 * s['held_out_reduction_mean']:.0f} % "
          f"(where fitted {100 * s['fit_reduction_mean']:.0f} %)")
    print("median parameter error: " + ", ".join(f"{k} {100 * v:.0f} %" for k, v in s["param_error_median"].items()))
    print(confusion_text(s))
    if a.out:
        Path(a.out).mkdir(parents=True, exist_ok=True)
        (Path(a.out) / "benchmark.json").write_text(json.dumps(s, indent=1, default=float))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "benchmark":
        return _benchmark_main(argv[1:])
    return _diagnose_main(argv)


if __name__ == "__main__":
    sys.exit(main())
