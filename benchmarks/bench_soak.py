"""Soak run: hours of train time at accelerated pace through sim_node -> monitor_node + recorder_node.

* sim_node plays the embedded default scenario (5 floor IMUs at 200 Hz, 1000 msg per train second)
  for ``--hours`` of train time (default 24; ``--quick`` 20 minutes) at ``--rate-factor``
  (0 = as fast as the chain goes); RELIABLE QoS end to end so the live and recorded data are the
  same samples.
* Resident memory of every process is sampled with psutil (``--sample-s``) and plotted against
  time (PNG); the figure of merit is the growth after the warm-up (the first hour, or the first
  quarter of a run shorter than 4 h): goal under 5 %. Two figures: ``faultkit.rss_growth`` (the highest
  single sample later against the median of the first 10 % after the warm-up: counts transients) and
  ``faultkit.rss_level_growth`` (the median of the last 10 % against the same base: the lasting rise).
* At the end the monitor's whole-run summary (``summary_file``) is compared with an offline
  analysis of the recorded bag (``comfort_nodes.analysis.offline.analyze_bag``, the same core):
  N_MV, a95, C_C max, sample counts and duration per position must agree (goal: to 1e-9 relative).
* The achievable acceleration factor (train seconds per wall second) is reported.

``run(quick) -> list[dict]`` rows {figure, goal, value, unit, baseline, ratio, pass};
``python benchmarks/bench_soak.py [--quick] [--hours H] [--rate-factor F] [--out DIR] [--monitor-param K:=V]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent / "faults"))
import faultkit as fk  # noqa: E402

FIELDS = ("n_mv_run", "a95_run", "a50_run", "cc_max", "valid_window_fraction", "duration_s", "n_samples", "a_v")


def _row(figure: str, goal: str, value: Any, unit: str, baseline: Any, ratio: Any, ok: bool | None) -> dict:
    return {"figure": figure, "goal": goal, "value": value, "unit": unit, "baseline": baseline,
            "ratio": ratio, "pass": ok}


def _positions(summary: dict[str, Any]) -> dict[str, dict[str, Any]]:
    pos = summary.get("positions") or {}
    return {p: {k: v.get(k) for k in FIELDS} for p, v in pos.items()} if isinstance(pos, dict) else {}


def _flat(v: Any) -> list[float]:
    if isinstance(v, dict):
        return [float(x) for _, x in sorted(v.items())]
    if isinstance(v, (list, tuple)):
        return [float(x) for x in v]
    return [float(v)] if isinstance(v, (int, float)) else []


def compare(live: dict[str, Any], offline: dict[str, Any]) -> tuple[float, list[str]]:
    """Largest relative difference between the live and offline per-position summaries, and notes."""
    a, b = _positions(live), _positions(offline)
    notes: list[str] = []
    if set(a) != set(b):
        notes.append(f"positions differ: live {sorted(a)} offline {sorted(b)}")
    worst = 0.0
    for p in sorted(set(a) & set(b)):
        for k in FIELDS:
            x, y = _flat(a[p][k]), _flat(b[p][k])
            if len(x) != len(y):
                notes.append(f"{p}.{k}: live {a[p][k]} offline {b[p][k]}")
                worst = math.inf
                continue
            for u, v in zip(x, y, strict=True):
                if math.isnan(u) and math.isnan(v):
                    continue
                d = abs(u - v) / max(abs(u), abs(v), 1e-300)
                if d > 1e-9:
                    notes.append(f"{p}.{k}: live {u!r} offline {v!r}")
                worst = max(worst, d)
    return worst, notes


def plot_rss(procs: list[fk.Proc], path: Path, warmup_s: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 4.5))
    for p in procs:
        if p.rss:
            ax.plot([t / 60 for t, _ in p.rss], [r / 2**20 for _, r in p.rss], label=p.name)
    ax.axvline(warmup_s / 60, color="grey", ls="--", lw=0.8, label="end of warm-up")
    ax.set_xlabel("wall time (min)")
    ax.set_ylabel("resident memory (MiB)")
    ax.set_title("Soak run: RSS of every process")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


DEFAULT_SCENARIO = Path(__file__).resolve().parents[1] / "src/track_sim/track_sim/scenarios/default.yaml"
#: the recorder splits the bag by size in a soak: the default hourly split counts log (= wall) time, which an
#: accelerated run compresses, so one file would hold a day's chunk index; 1 GiB is ~4 train hours at 5 IMUs
SPLIT_BYTES = 2**30


def soak_scenario(work: Path, positions: list[str] | None) -> str:
    """The packaged default scenario, or a copy of it in ``work`` with only ``positions`` as IMUs."""
    if not positions:
        return ""
    import yaml

    sc = yaml.safe_load(DEFAULT_SCENARIO.read_text())
    known = sc["sensors"]["positions"]
    bad = [x for x in positions if x not in known]
    if bad:
        raise SystemExit(f"--positions: {bad} not in the default scenario's positions {known}")
    sc["sensors"]["positions"] = list(positions)
    path = work / "soak_scenario.yaml"
    path.write_text(yaml.safe_dump(sc, sort_keys=False))
    return str(path)


#: history depth of every subscription and publisher in the soak (the monitor's and recorder's reader queues)
QOS_DEPTH = 20000


def env_domain() -> int | None:
    """``ROS_DOMAIN_ID`` of this process if set (the soak's nodes then use it), else None."""
    v = os.environ.get("ROS_DOMAIN_ID", "").strip()
    return int(v) if v.isdigit() else None


def split_times(log: str, t0_epoch: float) -> list[list[float]]:
    """[[suite time s, finishing s]] of the recorder's file splits, from its log lines
    ``[INFO] [EPOCH] [comfort_recorder]: split: file N started ... finished in X ms``."""
    out = []
    for ln in log.splitlines():
        if "split: file" not in ln:
            continue
        try:
            epoch = float(ln.split("[")[2].split("]")[0])
            ms = float(ln.split("finished in ")[1].split()[0])
        except (IndexError, ValueError):
            continue
        out.append([round(epoch - t0_epoch, 1), ms / 1e3])
    return out


def rss_kinds(pid: int) -> tuple[int, int, int] | None:
    """(RssAnon, RssFile, RssShmem) in KiB of ``pid`` from /proc (Linux), None if unreadable. Tells heap
    growth (anon) from library pages (file) and the DDS shared-memory segments mapped by a reader (shmem)."""
    try:
        with open(f"/proc/{pid}/status") as f:
            kv = {ln.split(":")[0]: ln.split()[1] for ln in f if ln.startswith("Rss")}
        return int(kv["RssAnon"]), int(kv["RssFile"]), int(kv["RssShmem"])
    except (OSError, KeyError, IndexError, ValueError):
        return None


def soak(work: Path, hours: float, rate_factor: float = 0.0, sample_s: float = 2.0,
         domain: int | None = None, positions: list[str] | None = None, split_bytes: int = SPLIT_BYTES,
         qos_depth: int = QOS_DEPTH, monitor_params: dict[str, Any] | None = None) -> tuple[list[dict], dict[str, Any]]:
    from tqdm import tqdm

    from comfort_nodes.analysis.offline import analyze_bag

    train_s = hours * 3600.0
    work.mkdir(parents=True, exist_ok=True)
    scenario = soak_scenario(work, positions)
    bag = work / "bags" / "soak"
    with fk.Suite(work, domain if domain is not None else fk.domain_for("soak")) as s:
        t0_epoch = time.time() - (time.monotonic() - s.t0)  # epoch of the suite's time origin
        mon = s.node("monitor", "monitor_node", {"reliable": True, "summary_file": str(work / "monitor_summary.json"),
                                                 "qos_depth": qos_depth, **(monitor_params or {})})
        rec = s.node("recorder", "recorder_node", {"output_dir": str(work / "bags"), "bag_name": "soak",
                                                   "qos_depth": qos_depth, "max_bag_size_bytes": split_bytes})
        time.sleep(2.0)
        sim = s.node("sim", "sim_node", {**({"scenario": scenario} if scenario else {}),
                                         "rate_factor": rate_factor, "duration_s": train_s, "reliable": True,
                                         "wait_for_subscribers": 2, "wait_timeout_s": 60.0, "linger_s": 3.0,
                                         "qos_depth": qos_depth})
        wall0 = time.monotonic()
        last = wall0
        kinds: dict[str, list[list[float]]] = {}
        with tqdm(total=None, desc="soak (wall s)", unit="s", disable=not sys.stderr.isatty()) as bar:
            while sim.alive():
                s.sample()
                for p in s.procs:
                    k = rss_kinds(p.pid) if p.alive() else None
                    if k is not None:
                        kinds.setdefault(p.name, []).append([round(time.monotonic() - s.t0, 1), *k])
                time.sleep(sample_s)
                now = time.monotonic()
                bar.update(now - last)
                last = now
        sim_wall = time.monotonic() - wall0
        time.sleep(3.0)
        s.sample()
        rc_rec = rec.stop(30.0)
        rc_mon = mon.stop(30.0)
        procs = list(s.procs)
    log = sim.log_text()
    pub_line = next((ln for ln in log.splitlines() if "published" in ln and "IMU messages" in ln), "")
    try:
        published = int(pub_line.split("published ")[1].split()[0])
        pub_wall = float(pub_line.split(" in ")[1].split()[0])
    except (IndexError, ValueError):
        published, pub_wall = 0, sim_wall
    accel = train_s / pub_wall if pub_wall > 0 else 0.0
    # memory after warm-up
    warm = 3600.0 / accel if hours >= 4 and accel > 0 else 0.25 * sim_wall
    growth: dict[str, float] = {}
    level: dict[str, float] = {}
    figures: dict[str, dict[str, float]] = {}
    for p in procs:
        samples = [(t, r) for t, r in p.rss]
        after = (samples[0][0] if samples else 0.0) + warm
        g, base, peak = fk.rss_growth(samples, after)
        lg, _, end = fk.rss_level_growth(samples, after)
        growth[p.name], level[p.name] = g, lg
        figures[p.name] = {"base_mib": base / 2**20, "peak_mib": peak / 2**20, "end_mib": end / 2**20}
    plot_rss(procs, work / "soak_rss.png", warm)
    splits = split_times(rec.log_text(), t0_epoch)
    (work / "soak_rss.json").write_text(json.dumps(  # the series behind the figure, to locate a creep later
        {"warmup_s": warm, "split_bytes": split_bytes, "qos_depth": qos_depth, "domain": s.domain,
         "splits": splits, "rss": {p.name: [[round(t, 1), r] for t, r in p.rss] for p in procs},
         "rss_kinds_kib": {"columns": ["t_s", "anon", "file", "shmem"], **kinds}}))
    live = json.loads((work / "monitor_summary.json").read_text()).get("pipeline", {}) \
        if (work / "monitor_summary.json").exists() else {}
    t0 = time.perf_counter()
    res = analyze_bag(bag)
    offline_s = time.perf_counter() - t0
    worst, notes = compare(live, res.core_summary)
    recv = sum(h.get("received", 0) for h in json.loads((work / "monitor_summary.json").read_text())
               .get("health", {}).values()) if (work / "monitor_summary.json").exists() else 0
    info = {"train_s": train_s, "sim_wall_s": sim_wall, "published": published, "monitor_received": recv,
            "bag_imu_messages": res.n_imu_messages, "bag_files": len(list(bag.glob("*.mcap"))),
            "positions": positions or "default (5)", "acceleration": accel, "rss_growth": growth,
            "rss_level_growth": level, "rss_figures": figures,
            "rss_mb_end": {p.name: (p.rss[-1][1] / 2**20 if p.rss else None) for p in procs},
            "live_vs_offline_max_rel": worst, "differences": notes[:10], "offline_analysis_s": offline_s,
            "split_bytes": split_bytes, "qos_depth": qos_depth, "splits": len(splits),
            "split_finish_s_max": max((x[1] for x in splits), default=None),
            "monitor_params": monitor_params or {}, "recorder_exit": rc_rec, "monitor_exit": rc_mon, "png": str(work / "soak_rss.png")}
    g_max = max((g for g in growth.values() if not math.isnan(g)), default=math.nan)
    lg_max = max((g for g in level.values() if not math.isnan(g)), default=math.nan)
    rows = [
        _row(f"soak {hours:g} h train time: acceleration factor", "> 1 (faster than real time)", accel, "x",
             1.0, accel, accel > 1.0),
        _row("soak: RSS growth after warm-up (worst process)", "< 5 %", 100 * g_max, "%", None, None,
             bool(g_max < 0.05)),
        _row("soak: RSS level growth after warm-up (median of the last 10 % vs the first 10 %, worst process)",
             "< 5 %", 100 * lg_max, "%", None, None, bool(lg_max < 0.05)),
        _row("soak: IMU messages in bag / published", "1", res.n_imu_messages / published if published else None,
             "", published, None, res.n_imu_messages == published),
        _row("soak: live monitor summary vs offline analysis of the bag (max rel. diff)", "<= 1e-9", worst, "",
             None, None, worst <= 1e-9),
    ]
    return rows, info


def run(quick: bool, hours: float | None = None, rate_factor: float = 0.0, out: Path | None = None,
        positions: list[str] | None = None, split_bytes: int = SPLIT_BYTES, qos_depth: int = QOS_DEPTH,
        domain: int | None = None, monitor_params: dict[str, Any] | None = None) -> list[dict]:
    if hours is None:  # COMFORT_SOAK_HOURS lets run_all.py bound the full run (24 h takes ~1.5 h of wall time)
        hours = float(os.environ.get("COMFORT_SOAK_HOURS", "24"))
    h = 20.0 / 60.0 if quick else hours
    work = Path(out) if out else Path(tempfile.mkdtemp(prefix="bench_soak_"))
    try:
        rows, info = soak(work, h, rate_factor, positions=positions, split_bytes=split_bytes, qos_depth=qos_depth,
                          domain=domain, monitor_params=monitor_params)
        print(json.dumps(info, indent=1, default=str))
    finally:
        if out is None:
            shutil.rmtree(work, ignore_errors=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Soak run of simulator, monitor and recorder at accelerated pace.")
    ap.add_argument("--quick", action="store_true", help="20 minutes of train time")
    ap.add_argument("--hours", type=float, default=None, help="hours of train time (default 24)")
    ap.add_argument("--rate-factor", type=float, default=0.0, help="sim_node rate_factor (0 = as fast as possible)")
    ap.add_argument("--out", type=Path, default=None, help="keep the bag, logs and soak_rss.png here")
    ap.add_argument("--positions", nargs="+", default=None, metavar="POS",
                    help="IMU positions of the default scenario to simulate (default: all five)")
    ap.add_argument("--split-bytes", type=int, default=SPLIT_BYTES,
                    help=f"recorder max_bag_size_bytes (default {SPLIT_BYTES} = 1 GiB)")
    ap.add_argument("--qos-depth", type=int, default=QOS_DEPTH,
                    help=f"history depth of sim, monitor and recorder (default {QOS_DEPTH})")
    ap.add_argument("--domain", type=int, default=None,
                    help="ROS_DOMAIN_ID of the nodes (default: this process's ROS_DOMAIN_ID, else one from the pid)")
    ap.add_argument("--monitor-param", action="append", default=[], metavar="NAME:=VALUE",
                    help="extra monitor_node parameter (repeatable), e.g. odom_topic:='' to bisect a creep")
    a = ap.parse_args(argv)
    domain = a.domain if a.domain is not None else env_domain()
    mparams: dict[str, Any] = {}
    for kv in a.monitor_param:
        k, sep, v = kv.partition(":=")
        if not sep:
            ap.error(f"--monitor-param {kv!r}: expected NAME:=VALUE")
        import yaml

        mparams[k] = yaml.safe_load(v) if v else ""
    rows = run(a.quick, a.hours, a.rate_factor, a.out, a.positions, a.split_bytes, a.qos_depth, domain, mparams)
    print("\n| figure | goal | value | unit | baseline | ratio | pass |\n|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k]) for k in
                                ("figure", "goal", "value", "unit", "baseline", "ratio", "pass")) + " |")
    return 0 if all(r["pass"] is not False for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
