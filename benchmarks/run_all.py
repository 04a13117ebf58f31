"""Run every benchmark of the project in one go and write one table.

Each ``benchmarks/bench_*.py`` exposes ``run(quick: bool) -> list[dict]`` whose rows carry
``figure, goal, value, unit, baseline, ratio, pass``. This script collects them (each module
in its own subprocess, so one crash or memory peak does not spoil the others), prints the table
and writes ``benchmarks/results/latest.md`` and ``latest.json``.

Usage: ``python benchmarks/run_all.py [--quick] [--only NAME ...]``
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results"

_CHILD = """
import importlib.util, json, sys
spec = importlib.util.spec_from_file_location("bench", sys.argv[1])
mod = importlib.util.module_from_spec(spec); sys.modules["bench"] = mod; spec.loader.exec_module(mod)
# dataclasses need the module in sys.modules while it is executed; out of it again so that cloudpickle sends
# the module's functions to Dask workers by value (workers cannot import "bench")
del sys.modules["bench"]
rows = mod.run(quick=sys.argv[2] == "1")
print("@@ROWS@@" + json.dumps(rows, default=str))
"""


def _run_one(path: Path, quick: bool, timeout_s: float) -> list[dict]:
    import zlib

    from track_sim.rosenv import child_env, default_domain_id

    # a stable domain per module (str hash is salted per process), apart from the tests' domains
    env = child_env(default_domain_id(zlib.crc32(path.name.encode())))
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _CHILD, str(path), "1" if quick else "0"],
            capture_output=True, text=True, timeout=timeout_s, env=env,
        )
    except subprocess.TimeoutExpired:
        return [{"figure": path.stem, "goal": "", "value": "timeout", "pass": False}]
    for line in proc.stdout.splitlines():
        if line.startswith("@@ROWS@@"):
            return [dict(row, module=path.stem) for row in json.loads(line[len("@@ROWS@@"):])]
    tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
    return [{"figure": path.stem, "goal": "", "value": f"error: {tail[0][:120]}", "pass": False,
             "module": path.stem}]


def _fmt(value: object) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return "" if value is None else str(value)


def table(rows: list[dict]) -> str:
    """Markdown table: figure, goal, measured value, ratio against the in-run baseline, verdict."""
    lines = ["| module | figure | goal | measured | unit | baseline | ratio | verdict |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        verdict = "pass" if r.get("pass") is True else ("n/a" if r.get("pass") is None else "falls short")
        lines.append("| " + " | ".join(_fmt(r.get(k)) for k in
                     ("module", "figure", "goal", "value", "unit", "baseline", "ratio")) + f" | {verdict} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short versions of every benchmark")
    parser.add_argument("--only", nargs="*", default=None, help="module names (e.g. bench_chain)")
    parser.add_argument("--timeout", type=float, default=1800.0, help="seconds per benchmark module")
    args = parser.parse_args(argv)
    paths = sorted(HERE.glob("bench_*.py"))
    if args.only:
        paths = [p for p in paths if p.stem in args.only]
    rows: list[dict] = []
    try:
        from tqdm import tqdm
        iterator = tqdm(paths, desc="benchmarks", unit="module")
    except ImportError:  # pragma: no cover
        iterator = paths
    for path in iterator:
        rows.extend(_run_one(path, args.quick, args.timeout))
    RESULTS.mkdir(exist_ok=True)
    header = (f"Benchmarks run {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on "
              f"{platform.machine()} Python {platform.python_version()}"
              f"{' (quick)' if args.quick else ''}\n\n")
    text = header + table(rows) + "\n"
    (RESULTS / "latest.md").write_text(text)
    (RESULTS / "latest.json").write_text(json.dumps(rows, indent=1, default=str))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
