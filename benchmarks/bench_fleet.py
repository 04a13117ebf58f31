"""Fleet analysis speed-up on Dask: serial vs a 2-worker LocalCluster (``fleet.local_cluster``:
processes, one thread each, 127.0.0.1, no dashboard) on the same set of bags.

Workload (generated once, cached in ``$TMPDIR/bench_fleet_cache/``): recorder-layout bags written
with the project's ``BagWriter`` by ``bench_bigbag.write_big_bag`` (3 IMUs x 200 Hz + odometry,
zstd chunks every 0.5 s), of mixed lengths as a fleet day has them: quick 8 bags of 10-30 min
(2.7 h of log), full 16 bags of 10-30 min (5.3 h).

What is timed, honestly:
- serial: ``run_bags(workers=1)`` in this process (imports and filter designs warmed by one bag
  first), each bag analysed and its tables + summary.json written (no figures), as the CLI does;
- parallel: ``run_bags(workers=2, scheduler=...)`` on a cluster that is already started and whose
  workers were warmed the same way (one bag as a task on each worker, so in the executor thread that
  runs the bags later, with its own malloc arena); the same work, and the outputs are written by the workers
  (only the BagResult is shipped back, for the fleet summary). Time from submit to the last result.
- the same including the LocalCluster start-up (what a one-off command line run pays: the figure
  with "including" in its name);
- CPU-seconds: this process during the serial run, each worker process during the parallel run
  (psutil); "projected" = serial CPU / the busiest worker's CPU, i.e. the speed-up on an idle
  2-core machine if the only losses were per-worker overheads and imbalance (not scheduler latency);
- results identical to the serial run (windows, blocks, events, core summary, spectra);
- the machine's parallel capacity for this work, without Dask: the same bags analysed by one plain
  process alone, then by two such processes at once (each the same work, released together once
  each has warmed up): capacity = 2 x T_alone / T_together. 2.0 on two free cores; less when the two vCPUs
  share a physical core or memory bandwidth, or when other work holds a core. Dask's speed-up can
  not exceed it, so the row "Dask / capacity" separates the scheduler's losses from the machine's.

The machine has 2 cores shared with other work, so the wall figure depends on the load at run
time: the rows carry the 1-minute load average before and after.

Usage: python benchmarks/bench_fleet.py [--quick] [--ab]
  --ab also times the previous cluster setup (plain LocalCluster, input order) in the same run.
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from bench_bigbag import write_big_bag  # noqa: E402

from comfort_nodes.analysis.fleet import local_cluster, run_bags  # noqa: E402
from comfort_nodes.analysis.mapping import Mapping  # noqa: E402

GOAL = 1.7
MINUTES_QUICK = (30, 10, 25, 15, 30, 20, 10, 20)  # 160 min
MINUTES_FULL = MINUTES_QUICK + (20, 30, 15, 25, 10, 30, 20, 15)  # 325 min


def fleet_bags(minutes: tuple[int, ...], cache: Path | None = None) -> list[Path]:
    """The benchmark's bags (``runNN_<min>min``), written once into the cache folder."""
    cache = cache or Path(tempfile.gettempdir()) / "bench_fleet_cache" / "v1"
    cache.mkdir(parents=True, exist_ok=True)
    bags = []
    for i, m in enumerate(minutes):
        p = cache / f"run{i:02d}_{m}min"
        if not (p / "metadata.yaml").exists():
            tmp = cache / f".tmp_{p.name}_{os.getpid()}"
            shutil.rmtree(tmp, ignore_errors=True)
            write_big_bag(tmp, log_s=60.0 * m, seed=i)
            shutil.rmtree(p, ignore_errors=True)
            tmp.rename(p)
        bags.append(p)
    return bags


def _warm(bag: str) -> int:
    from comfort_nodes.analysis.offline import analyze_bag

    return len(analyze_bag(bag).windows)


def _cpu() -> float:
    import psutil

    t = psutil.Process().cpu_times()
    return t.user + t.system


def _plain_cluster(workers: int) -> Any:
    from distributed import LocalCluster

    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                        dashboard_address=None, worker_dashboard_address=None, silence_logs=50)


def _parallel(bags: list[Path], m: Mapping, out: Path, make: Any, plain_order: bool = False,
              reps: int = 1) -> dict[str, Any]:
    """Start a 2-worker cluster with ``make``, warm it, then ``reps`` times: the bags serially in this
    process, then on the cluster (alternated, so a drift of the machine's speed hits both alike).
    Times, this process's CPU for the serial runs and each worker's CPU for the parallel ones."""
    from distributed import Client

    t = time.perf_counter()
    cluster = make(2)
    t_start = time.perf_counter() - t
    rec: dict[str, list] = {"t_serial": [], "cpu_serial": [], "t": [], "worker_cpu": []}
    try:
        addr = cluster.scheduler_address
        with Client(addr) as c:
            info = c.scheduler_info()["workers"]
            assert len(info) == 2 and all(w["nthreads"] == 1 for w in info.values())
            pids = c.run(os.getpid)
            assert os.getpid() not in pids.values()  # worker processes, not threads of this one
            # warm each worker in the thread its tasks run in (the executor thread, not the event loop that
            # client.run uses): a thread's first bag also grows its own glibc malloc arena, ~0.4 s of page
            # faults on a 30 min bag that the serial process had paid in its warm-up
            warm = [c.submit(_warm, str(bags[0]), workers=[w], allow_other_workers=False, pure=False,
                             key=f"warm-{w}") for w in info]
            c.gather(warm)
            del warm
            for _ in range(reps):
                shutil.rmtree(out, ignore_errors=True)
                c0, t = _cpu(), time.perf_counter()
                serial = run_bags(bags, m, out / "serial", workers=1, figures=False)
                rec["t_serial"].append(time.perf_counter() - t)
                rec["cpu_serial"].append(_cpu() - c0)
                cpu0 = c.run(_cpu)
                t = time.perf_counter()
                if plain_order:  # the previous run_bags: input order, no priorities
                    from comfort_nodes.analysis import fleet

                    saved = fleet.submit_order
                    fleet.submit_order = lambda b: list(range(len(b)))
                    try:
                        res = run_bags(bags, m, out / "par", workers=2, scheduler=addr, figures=False)
                    finally:
                        fleet.submit_order = saved
                else:
                    res = run_bags(bags, m, out / "par", workers=2, scheduler=addr, figures=False)
                rec["t"].append(time.perf_counter() - t)
                cpu1 = c.run(_cpu)
                rec["worker_cpu"].append([cpu1[k] - cpu0[k] for k in cpu0])
    finally:
        cluster.close()
    return {**rec, "t_start": t_start, "res": res, "serial": serial}


_CAPACITY_CHILD = """
import sys, time
from comfort_nodes.analysis.offline import analyze_bag
bags = sys.argv[1:]
analyze_bag(bags[0])
print("ready", flush=True)
sys.stdin.readline()
t = time.perf_counter()
for b in bags:
    analyze_bag(b)
print(time.perf_counter() - t, flush=True)
"""


def _together(bags: list[str], n: int) -> float:
    """Wall time (s) of the slowest of ``n`` plain processes each analysing ``bags`` at the same time
    (each warms up, then all are released together; a fresh interpreter each, no Dask, no fork)."""
    import subprocess

    procs = [subprocess.Popen([sys.executable, "-c", _CAPACITY_CHILD, *bags], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True) for _ in range(n)]
    try:
        for p in procs:
            if p.stdout is None or p.stdout.readline().strip() != "ready":
                raise RuntimeError("capacity baseline: a child process failed to start")
        for p in procs:
            assert p.stdin is not None
            p.stdin.write("go\n")
            p.stdin.flush()
        times = [float(p.communicate(timeout=600)[0].strip()) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    return max(times)


def parallel_capacity(bags: list[Path]) -> dict[str, float]:
    """2 x T(one process alone) / T(two at once) on the same work (see the module docstring)."""
    work = [str(b) for b in bags]
    t1 = _together(work, 1)
    t2 = _together(work, 2)
    return {"t_alone_s": t1, "t_together_s": t2, "capacity": 2.0 * t1 / t2}


def _same(a: list, b: list) -> bool:
    return all(x.windows == y.windows and x.blocks == y.blocks and x.events == y.events
               and x.core_summary == y.core_summary and x.spectra == y.spectra for x, y in zip(a, b, strict=True))


def run(quick: bool, ab: bool = False) -> list[dict]:
    minutes = MINUTES_QUICK if quick else MINUTES_FULL
    bags = fleet_bags(minutes)
    work = Path(tempfile.mkdtemp(prefix="bench_fleet_"))
    rows: list[dict] = []
    tag = f"{len(bags)} bags x 10-30 min, {sum(minutes) / 60:.1f} h"
    try:
        m = Mapping()
        run_bags(bags[:1], m, None, workers=1)  # warm imports and filter designs
        load0 = os.getloadavg()[0]
        reps = 3
        par = _parallel(bags, m, work / "run", local_cluster, reps=reps)
        load1 = os.getloadavg()[0]
        load = f"load {load0:.1f}-{load1:.1f}"
        serial = par["serial"]
        t_serial, t_par = float(np.median(par["t_serial"])), float(np.median(par["t"]))
        per_rep = [a / b for a, b in zip(par["t_serial"], par["t"], strict=True)]
        sp = t_serial / t_par
        rows.append({"figure": f"speed-up, 2 Dask workers vs serial ({tag}; median of {reps} alternated "
                               f"pairs, per pair {min(per_rep):.2f}-{max(per_rep):.2f}x; {load})",
                     "goal": f">= {GOAL}x", "value": sp, "unit": "x", "baseline": t_serial, "ratio": sp,
                     "pass": sp >= GOAL, "load": [load0, load1], "t_parallel_s": t_par,
                     "t_serial_runs_s": par["t_serial"], "t_parallel_runs_s": par["t"]})
        sp2 = t_serial / (t_par + par["t_start"])
        rows.append({"figure": f"speed-up including LocalCluster start-up ({par['t_start']:.1f} s)", "goal": "info",
                     "value": sp2, "unit": "x", "baseline": t_serial, "ratio": sp2, "pass": None})
        cpu_serial = float(np.median(par["cpu_serial"]))
        wcpu = [float(np.median([w[i] for w in par["worker_cpu"]])) for i in range(2)]
        proj = cpu_serial / max(wcpu)
        rows.append({"figure": "projected idle speed-up: serial CPU / busiest worker CPU (medians)", "goal": "info",
                     "value": proj, "unit": "x", "baseline": cpu_serial, "ratio": sum(wcpu) / cpu_serial,
                     "pass": None, "worker_cpu_s": wcpu})
        cap = parallel_capacity(bags[:3])
        rows.append({"figure": "machine's parallel capacity for this work: 2 plain processes at once vs one alone "
                               "(no Dask; 2.0 = two free cores)", "goal": "info", "value": cap["capacity"],
                     "unit": "x", "baseline": cap["t_alone_s"], "ratio": cap["capacity"], "pass": None,
                     "t_together_s": cap["t_together_s"]})
        rows.append({"figure": "Dask speed-up / the machine's parallel capacity", "goal": "info",
                     "value": sp / cap["capacity"], "unit": "x", "baseline": cap["capacity"],
                     "ratio": sp / cap["capacity"], "pass": None})
        same = _same(serial, par["res"])
        rows.append({"figure": "parallel results identical to serial", "goal": "identical", "value": float(same),
                     "unit": "bool", "baseline": None, "ratio": None, "pass": same})
        if ab:
            old = _parallel(bags, m, work / "run_plain", _plain_cluster, plain_order=True)
            load2 = os.getloadavg()[0]
            rows.append({"figure": f"A/B: previous setup (plain LocalCluster, input order; load {load2:.1f})",
                         "goal": "info", "value": old["t_serial"][0] / old["t"][0], "unit": "x",
                         "baseline": old["t_serial"][0], "ratio": old["cpu_serial"][0] / max(old["worker_cpu"][0]),
                         "pass": None, "worker_cpu_s": old["worker_cpu"][0], "t_parallel_s": old["t"][0]})
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="8 bags (2.7 h of log) instead of 16 (5.3 h)")
    ap.add_argument("--ab", action="store_true", help="also time the previous cluster setup in the same run")
    args = ap.parse_args()
    for r in run(args.quick, args.ab):
        extra = {k: r[k] for k in ("baseline", "ratio", "worker_cpu_s", "t_parallel_s", "t_together_s")
                 if r.get(k) is not None}
        print(f"{r['figure']}: {r['value']:.3g} {r['unit']} (goal {r['goal']})  "
              f"{'PASS' if r['pass'] else ('FAIL' if r['pass'] is False else '')}  {extra}")


if __name__ == "__main__":
    main()
