"""Fleet scale: many bags in parallel on Dask, and the fleet summary.

``--workers N`` starts an embedded :class:`distributed.LocalCluster` (N worker processes with one
thread each, scheduler and workers bound to 127.0.0.1, no dashboard: no traffic leaves the
loopback); ``--scheduler ADDRESS`` sends the same tasks to an existing cluster. Each task is
:func:`comfort_nodes.analysis.offline.analyze_bag` on one bag, which writes that bag's outputs
itself (in the worker; only the :class:`BagResult` comes back, for the fleet summary); a bag's
result does not depend on where it ran, so a parallel run equals a serial one.

Overheads removed for the embedded cluster (measured in ``benchmarks/bench_fleet.py``, see
docs/notes/offline.md "Fleet and memory"):

* bags are submitted largest file first (longest-processing-time-first), so a long bag does not
  start last and leave one worker idle at the end; results still come back in input order;
* the worker's statistical profiler (a thread sampling every task thread's stack every 10 ms, for
  the dashboard we do not start) is off: ``distributed.worker.profile.enabled: False``;
* the nanny's ``MALLOC_TRIM_THRESHOLD_=65536`` is not set in the workers: an explicit trim threshold
  switches glibc's dynamic mmap threshold off, so every numpy array above 128 kB would be a fresh
  mmap (page faults, zeroing) instead of reused heap memory as in the serial process. The one-thread
  BLAS/OpenMP variables the nanny sets are kept.

Fleet summary (``fleet_summary.json`` and ``fleet_*.csv`` beside the per-bag folders):

* per bag: duration, distance, N_MV run per position, C_C max, events, issues, exit status;
* per vehicle (mapping ``vehicle``, else the bag's parent folder name), per day (UTC date of the
  bag start) and per line section (mapping ``sections`` by chainage, else 1 km bins): number of
  valid N_MV blocks, their median and maximum, the share of blocks per EN 12299 class, the 95th
  percentile of valid C_Cy and C_Cz windows, event count.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from comfort_nodes.analysis.mapping import Mapping
from comfort_nodes.analysis.offline import BagResult, analyze_bag, bag_out_dir, jsonable

N_CLASS_EDGES = (1.5, 2.5, 3.5, 4.5)
N_CLASS_NAMES = ("very comfortable", "comfortable", "medium", "uncomfortable", "very uncomfortable")


def _task(path: str, mapping: Mapping, out: str | None, figures: bool = True) -> BagResult:
    return analyze_bag(path, mapping, out, figures=figures)


def run_bags(bags: Sequence[Path], mapping: Mapping, out: Path | None, workers: int = 1,
             scheduler: str | None = None, on_done: Callable[[BagResult], None] | None = None,
             figures: bool = True, progress: Callable[[Path], Any] | None = None) -> list[BagResult]:
    """Analyse ``bags`` serially (workers <= 1 and no scheduler) or on Dask; results in input order.

    ``progress(bag)`` (serial runs only) returns a tqdm-like per-bag sample counter."""
    all_bags = list(bags)
    dsts = [str(bag_out_dir(out, b, all_bags)) if out is not None else None for b in bags]
    if workers <= 1 and scheduler is None:
        results = []
        for b, d in zip(bags, dsts, strict=True):
            bar = progress(b) if progress is not None else None
            r = analyze_bag(str(b), mapping, d, progress=bar, figures=figures)
            if bar is not None:
                bar.close()
            results.append(r)
            if on_done:
                on_done(r)
        return results
    from distributed import Client, as_completed

    cluster = None
    if scheduler is None:
        cluster = local_cluster(workers)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        # this client is the current one while it works, also inside a caller's `with Client(...)`:
        # as_completed tracks futures on default_client().loop, and futures tracked on another client's
        # loop are seen only when that loop next wakes (its 5 s heartbeat): bench_fleet's 8 bags took
        # 5.0 s instead of 2.4 s when its warm-up client was current
        with client.as_current():
            order = submit_order(bags)
            futs = [client.submit(_task, str(bags[i]), mapping, dsts[i], figures, pure=False,
                                  priority=len(bags) - rank, key=f"bag-{i}-{Path(bags[i]).name}")
                    for rank, i in enumerate(order)]
            index = {f.key: i for i, f in zip(order, futs, strict=True)}
            results: list[BagResult | None] = [None] * len(futs)
            for fut in as_completed(futs):
                r = fut.result()
                results[index[fut.key]] = r
                if on_done:
                    on_done(r)
        return [r for r in results if r is not None]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _size(path: Path) -> int:
    """Bytes of a bag (a file, or the files of a bag directory); 0 if unreadable."""
    try:
        p = Path(path)
        if p.is_dir():
            return sum(f.stat().st_size for f in p.iterdir() if f.is_file())
        return p.stat().st_size
    except OSError:
        return 0


def submit_order(bags: Sequence[Path]) -> list[int]:
    """Indices of ``bags``, largest first (ties in input order): longest-processing-time-first keeps
    the last worker from running one long bag alone at the end (time ~ bag size)."""
    sizes = [_size(b) for b in bags]
    return sorted(range(len(bags)), key=lambda i: (-sizes[i], i))


def worker_config() -> dict[str, Any]:
    """dask config for the embedded cluster's workers (see module docstring)."""
    import dask

    env = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    env.pop("MALLOC_TRIM_THRESHOLD_", None)
    return {"distributed.worker.profile.enabled": False, "distributed.nanny.pre-spawn-environ": env}


def local_cluster(workers: int) -> Any:
    """The embedded LocalCluster: ``workers`` processes with one thread each, 127.0.0.1, no dashboard."""
    import dask
    from distributed import LocalCluster

    with dask.config.set(worker_config()):
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address=None, worker_dashboard_address=None, silence_logs=50)


def _vehicle(res: BagResult) -> str:
    return res.vehicle or Path(res.path).resolve().parent.name or "unknown"


def _day(res: BagResult) -> str:
    if res.start_ns is None:
        return "unknown"
    return _dt.datetime.fromtimestamp(res.start_ns / 1e9, tz=_dt.UTC).date().isoformat()


def _section(res: BagResult, chainage_m: float | None) -> str | None:
    if chainage_m is None or not math.isfinite(chainage_m):
        return None
    for s in res.sections:
        if float(s.get("start_m", -math.inf)) <= chainage_m < float(s.get("end_m", math.inf)):
            return str(s.get("name", f"{s.get('start_m')}-{s.get('end_m')} m"))
    if res.sections:
        return "outside sections"
    km = int(math.floor(chainage_m / 1000.0))
    return f"km {km}-{km + 1}"


class _Group:
    """Accumulated valid N_MV block values, valid C_Cy / C_Cz window values and an event count."""

    def __init__(self) -> None:
        self.nmv: list[np.ndarray] = []
        self.cy: list[np.ndarray] = []
        self.cz: list[np.ndarray] = []
        self.events = 0

    def stats(self) -> dict[str, Any]:
        nmv = np.concatenate(self.nmv) if self.nmv else np.empty(0)
        cy = np.concatenate(self.cy) if self.cy else np.empty(0)
        cz = np.concatenate(self.cz) if self.cz else np.empty(0)
        nmv, cy, cz = nmv[np.isfinite(nmv)], cy[np.isfinite(cy)], cz[np.isfinite(cz)]
        share = {}
        if nmv.size:
            cls = np.searchsorted(np.array(N_CLASS_EDGES), nmv, side="right")
            share = {name: float(np.mean(cls == i)) for i, name in enumerate(N_CLASS_NAMES)}
        return {
            "n_mv_blocks": int(nmv.size),
            "n_mv_median": float(np.median(nmv)) if nmv.size else None,
            "n_mv_max": float(nmv.max()) if nmv.size else None,
            "n_mv_class_share": share,
            "cc_windows": int(cz.size),
            "cc_y_p95": float(np.percentile(cy, 95)) if cy.size else None,
            "cc_z_p95": float(np.percentile(cz, 95)) if cz.size else None,
            "events": self.events,
        }


def _sections(res: BagResult, chainage_m: np.ndarray) -> np.ndarray:
    return np.array([_section(res, float(c)) if np.isfinite(c) else None for c in chainage_m], dtype=object)


def fleet_summary(results: Sequence[BagResult]) -> dict[str, Any]:
    """Per bag, per vehicle, per day and per line section (see module docstring)."""
    from comfort_nodes.analysis.outputs import exit_code, position_status

    per_bag = []
    groups: dict[str, dict[str, _Group]] = {"vehicle": {}, "day": {}, "section": {}}
    for r in results:
        pst = position_status(r)
        pos = r.core_summary.get("positions", {}) if isinstance(r.core_summary, dict) else {}
        dist = None
        if r.odom.get("chainage_m"):
            c = r.odom["chainage_m"]
            dist = float(abs(c[-1] - c[0]))
        per_bag.append({
            "bag": r.path, "vehicle": _vehicle(r), "day": _day(r), "storage": r.storage,
            "duration_s": (r.end_ns - r.start_ns) / 1e9 if r.start_ns is not None and r.end_ns is not None else 0.0,
            "distance_m": dist, "exit_code": exit_code([r]), "fatal": r.fatal, "issues": len(r.issues),
            "events": len(r.events),
            "positions": {p: {"n_mv_run": v.get("n_mv_run"), "n_mv_class": v.get("n_mv_class"),
                              "cc_max": v.get("cc_max"), "valid": pst.get(p, {}).get("valid", False)}
                          for p, v in pos.items()},
        })
        b, w, e = r.blocks, r.windows, r.events
        b_ok = (b.column("type", "") == "NmvBlock") & b.column("valid", True).astype(bool) if len(b) else np.zeros(0, bool)
        b_nmv = b.float_column("n_mv")[b_ok] if len(b) else np.empty(0)
        w_ok = w.column("valid", True).astype(bool) if len(w) else np.zeros(0, bool)
        cy = w.float_column("cc_y")[w_ok] if len(w) else np.empty(0)
        cz = w.float_column("cc_z")[w_ok] if len(w) else np.empty(0)
        for key, name in (("vehicle", _vehicle(r)), ("day", _day(r))):
            g = groups[key].setdefault(name, _Group())
            g.nmv.append(b_nmv)
            g.cy.append(cy)
            g.cz.append(cz)
            g.events += len(e)
        if len(b):
            sb = _sections(r, b.float_column("chainage_m"))[b_ok]
            for s_name in dict.fromkeys(x for x in sb.tolist() if x is not None):
                groups["section"].setdefault(s_name, _Group()).nmv.append(b_nmv[sb == s_name])
        if len(w):
            sw = _sections(r, w.float_column("chainage_m"))[w_ok]
            for s_name in dict.fromkeys(x for x in sw.tolist() if x is not None):
                g = groups["section"].setdefault(s_name, _Group())
                g.cy.append(cy[sw == s_name])
                g.cz.append(cz[sw == s_name])
        if len(e):
            se = _sections(r, e.float_column("chainage_m"))
            for s_name in [x for x in se.tolist() if x is not None]:
                groups["section"].setdefault(s_name, _Group()).events += 1
    out: dict[str, Any] = {"schema": "comfort-analyze/fleet", "schema_version": "1.0", "bags": per_bag}
    for key, gg in groups.items():
        out[f"per_{key}"] = {name: g.stats() for name, g in sorted(gg.items())}
    return jsonable(out)


def write_fleet_summary(results: Sequence[BagResult], out: Path) -> dict[str, Any]:
    """Write ``fleet_summary.json`` and ``fleet_{bags,vehicle,day,section}.csv`` into ``out``."""
    import pandas as pd

    out.mkdir(parents=True, exist_ok=True)
    fs = fleet_summary(results)
    (out / "fleet_summary.json").write_text(json.dumps(fs, indent=1, allow_nan=False))
    rows = []
    for b in fs["bags"]:
        for p, v in (b["positions"] or {"": {}}).items():
            rows.append({k: b[k] for k in ("bag", "vehicle", "day", "storage", "duration_s", "distance_m", "exit_code",
                                           "issues", "events")} | {"position": p, **{k: v.get(k) for k in ("n_mv_run", "n_mv_class", "valid")}})
    pd.DataFrame(rows).to_csv(out / "fleet_bags.csv", index=False)
    for key in ("vehicle", "day", "section"):
        grp = fs[f"per_{key}"]
        pd.DataFrame([{key: k, **{kk: vv for kk, vv in v.items() if kk != "n_mv_class_share"},
                       **{f"share_{c.replace(' ', '_')}": v["n_mv_class_share"].get(c) for c in N_CLASS_NAMES}}
                      for k, v in grp.items()]).to_csv(out / f"fleet_{key}.csv", index=False)
    return fs


def default_workers() -> int:
    return max(1, (os.cpu_count() or 1))
