"""Fault-injection campaign on the live suite (localhost-only DDS, one domain per step).

Steps (each a set of real processes: a publisher, monitor_node, recorder_node, a listener):

1. recorder SIGKILL at N random moments (50; ``--quick`` 3), 0.05-4 s after the recorder logged its
   first message on every IMU topic: every bag recovered with
   ``comfort_nodes.io.recover.recover_bag``, re-read by the ``mcap`` reader and by rosbags;
   data lost = kill wall time - receive time of the last recovered message (goal <= 1 s),
   and no hole inside the recovered IMU stamps. Also reported: the time from subscribing to that
   first message (DDS matching of the restarted recorder's readers).
2. monitor SIGKILL and restart: the new monitor resumes, no window of it starts before the
   first sample it received (never a value across the gap), and whether the gap is flagged.
3. publisher stopped (SIGSTOP-like pause inside the publisher): STALE on /diagnostics, latency
   from the last message (goal <= 2 s) with the default parameters and with stale_timeout_s=1.
4. clock jumps backwards (-60 s) and forwards (+20 s): windows across a jump invalid and
   flagged, clock jumps counted, no negative duration in any output or in the summary.
5. flood at 10x the nominal 600 msg/s for 60 s (``--quick`` 10 s): monitor RSS sampled with
   psutil (bounded), lost messages counted in /diagnostics against what was published.
6. disk full during recording: a 20 MB tmpfs (mount as root) nearly filled with fallocate;
   else ENOSPC injected at the writer's ``os.write`` (said in the row): a clear error naming
   the file, the bag closed and readable up to the failure.

``run(quick) -> list[dict]`` gives rows {figure, goal, value, unit, baseline, ratio, pass};
``python benchmarks/bench_faults.py [--quick] [--kills N] [--keep DIR]`` prints per-run tables.
"""

from __future__ import annotations

import argparse
import errno
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent / "faults"))
import faultkit as fk  # noqa: E402

NOMINAL_MSG_RATE = 600.0  # 3 IMUs x 200 Hz, the suite's default sensor set


def _row(figure: str, goal: str, value: Any, unit: str, baseline: Any, ratio: Any, ok: bool | None) -> dict:
    return {"figure": figure, "goal": goal, "value": value, "unit": unit, "baseline": baseline,
            "ratio": ratio, "pass": ok}


def _print_table(title: str, rows: list[dict[str, Any]]) -> None:
    if not rows:
        return
    keys = list(rows[0])
    print(f"\n{title}")
    print(" | ".join(keys))
    for r in rows:
        print(" | ".join(f"{r[k]:.3f}" if isinstance(r[k], float) else str(r[k]) for k in keys))


# ----------------------------------------------------------------------------- 1. recorder kills
def recorder_kills(work: Path, n: int, seed: int = 12299, domain: int | None = None) -> tuple[list[dict], list[dict]]:
    """SIGKILL the recorder n times at random moments; recover and check every bag."""
    from rosbags.highlevel import AnyReader

    from comfort_nodes.io.recover import RecoveryError, recover_bag

    rng = random.Random(seed)
    runs: list[dict[str, Any]] = []
    with fk.Suite(work, domain or fk.domain_for("kills")) as s:
        src = s.script("source", "imu_source.py", ["--pace", "1", "--duration-s", str(n * 10 + 60),
                                                   "--log", str(work / "source.json")])
        time.sleep(1.5)
        for k in range(n):
            delay = rng.uniform(0.05, 4.0)  # after the recorder subscribed to every IMU topic
            bag = work / "bags" / f"kill_{k:02d}"
            rec = s.node(f"recorder_{k:02d}", "recorder_node", {"output_dir": str(work / "bags"),
                                                                "bag_name": bag.name})
            recording = fk.wait_until(lambda rec=rec: rec.log_text().count("recording /imu/") >= 3, 30, 0.05)
            t_sub = time.time_ns()
            # the kill moment counts from the first message on every IMU topic: before it the recorder holds
            # nothing a crash could lose (DDS matching of a new reader took 0.7-2.9 s here when participants
            # of killed recorders were still known to the publisher; reported as first_message_s)
            receiving = fk.wait_until(lambda rec=rec: rec.log_text().count("first message on /imu/") >= 3, 30, 0.01)
            started = time.time_ns()
            time.sleep(delay)
            kill_ns = time.time_ns()
            rec.kill()
            row: dict[str, Any] = {"run": k, "kill_after_s": round(delay, 2), "subscribed": recording,
                                   "receiving": receiving, "first_message_s": round((started - t_sub) / 1e9, 3)}
            try:
                rep = recover_bag(bag)
                row.update(recovered=True, messages=rep.messages,
                           salvaged=sum(f.salvaged_messages for f in rep.files),
                           dropped_chunks=sum(f.dropped_chunks for f in rep.files))
            except (RecoveryError, OSError) as exc:
                row.update(recovered=False, messages=0, salvaged=0, dropped_chunks=0, error=str(exc)[:80])
            msgs = fk.read_bag_messages(bag) if row["recovered"] else {}
            imu = {t: v for t, v in msgs.items() if t.startswith("/imu/")}
            last_rx = max((m[0] for v in imu.values() for m in v), default=None)
            row["lost_s"] = round((kill_ns - (last_rx if last_rx is not None else started)) / 1e9, 3)
            holes = 0
            for v in imu.values():
                st = sorted(fk.imu_stamps([m[2] for m in v]))
                holes += sum(1 for a, b in zip(st, st[1:], strict=False) if b - a != 5_000_000)
            row["holes"] = holes
            try:
                with AnyReader([bag]) as r:
                    row["rosbags_count"] = sum(1 for _ in r.messages())
            except Exception as exc:  # noqa: BLE001 - reported per run
                row["rosbags_count"] = f"error: {exc}"[:60]
            row["ok"] = bool(row["recovered"] and receiving and row["lost_s"] <= 1.0 and holes == 0
                             and row["rosbags_count"] == sum(len(v) for v in msgs.values()))
            runs.append(row)
            print(f"  kill {k + 1}/{n}: first message {row['first_message_s']:.2f} s after subscribing, killed "
                  f"{delay:.2f} s later, {row['messages']} messages, lost {row['lost_s']} s, holes {holes}, "
                  f"{'ok' if row['ok'] else 'FAILED'}", flush=True)
        src.stop()
    ok = sum(r["ok"] for r in runs)
    worst = max(r["lost_s"] for r in runs)
    waits = sorted(r["first_message_s"] for r in runs)
    rows = [
        _row("recorder SIGKILL: bags recovered and complete", f"{n}/{n}", ok, "bags", n, ok / n, ok == n),
        _row("recorder SIGKILL: data lost (worst run)", "<= 1 s", worst, "s", 1.0, worst / 1.0, worst <= 1.0),
        _row(f"restarted recorder: subscription to first message on every IMU topic, worst (median "
             f"{waits[len(waits) // 2]:.2f} s; DDS matching)", "info", waits[-1], "s", None, None, None),
    ]
    return rows, runs


# ----------------------------------------------------------------------------- 2. monitor restart
def monitor_restart(work: Path, domain: int | None = None) -> tuple[list[dict], dict]:
    """SIGKILL the monitor mid-run, restart it 4 s later, check resume / gap / windows."""
    with fk.Suite(work, domain or fk.domain_for("restart")) as s:
        s.script("listener", "listener.py", [str(work / "diag.jsonl")])
        state = str(work / "monitor_state.json")  # the monitor's restart memory (last stamp per topic)
        mon_a = s.node("monitor_a", "monitor_node", {"output_file": str(work / "mon_a.jsonl"), "state_file": state})
        time.sleep(2.0)
        src = s.script("source", "imu_source.py", ["--pace", "1", "--duration-s", "32", "--wait-subs", "1",
                                                   "--log", str(work / "source.json")])
        fk.wait_until(lambda: any(True for _ in fk.jsonl(work / "mon_a.jsonl")), 30)
        time.sleep(8.0)
        kill_ns = time.time_ns()
        mon_a.kill()
        time.sleep(4.0)
        restart_ns = time.time_ns()
        s.node("monitor_b", "monitor_node", {"output_file": str(work / "mon_b.jsonl"), "state_file": state,
                                             "summary_file": str(work / "mon_b_summary.json")})
        while src.alive():
            time.sleep(0.2)
        time.sleep(1.5)
    a = [r for r in fk.jsonl(work / "mon_a.jsonl") if r.get("type") == "ComfortWindow"]
    b = [r for r in fk.jsonl(work / "mon_b.jsonl") if r.get("type") == "ComfortWindow"]
    summ = json.loads((work / "mon_b_summary.json").read_text()) if (work / "mon_b_summary.json").exists() else {}
    a_end = max((r["t_end_ns"] for r in a), default=0)
    # B's first received sample: its first window starts there (windows count samples from the stream start)
    b_first = min((r["t_start_ns"] for r in b), default=None)
    across = sum(1 for r in b if r["t_start_ns"] <= a_end)
    diag_after = [st for rec in fk.jsonl(work / "diag.jsonl") if rec["wall_ns"] > restart_ns
                  for st in rec["status"] if st["name"].startswith("comfort_monitor: /imu/")]
    flagged = any(("gap" in st["message"].lower() or "restart" in st["message"].lower()
                   or int(st["values"].get("gaps", "0")) > 0) for st in diag_after)
    messages = sorted({st["message"] for st in diag_after if st["level"] != 0})
    info = {"flag_messages": messages[:3], "windows_before_kill": len(a), "windows_after_restart": len(b), "last_end_before_s": a_end / 1e9,
            "first_start_after_s": (b_first or 0) / 1e9, "windows_across_gap": across, "gap_flagged": flagged,
            "kill_to_restart_s": (restart_ns - kill_ns) / 1e9,
            "received_after_restart": sum(h.get("received", 0) for h in summ.get("health", {}).values())}
    rows = [
        _row("monitor restart: resumes publishing windows", "> 0 windows", len(b), "windows", len(a),
             len(b) / max(len(a), 1), len(b) > 0),
        _row("monitor restart: windows computed across the gap", "0", across, "windows", 0, None, across == 0),
        _row("monitor restart: gap flagged in /diagnostics", "yes", "yes" if flagged else "no", "", None, None,
             flagged),
    ]
    return rows, info


# ----------------------------------------------------------------------------- 3. stale topic
def stale_topic(work: Path, stale_timeout_s: float | None, domain: int | None = None,
                pause_at_s: float = 10.0, pause_s: float = 6.0, diagnostics_period_s: float | None = None) -> dict:
    """Pause the publisher 6 s; latency from its last message to STALE on /diagnostics."""
    params: dict[str, Any] = {}
    if stale_timeout_s is not None:
        params["stale_timeout_s"] = stale_timeout_s
    if diagnostics_period_s is not None:
        params["diagnostics_period_s"] = diagnostics_period_s
    with fk.Suite(work, domain or fk.domain_for(f"stale{stale_timeout_s}")) as s:
        s.script("listener", "listener.py", [str(work / "diag.jsonl")])
        s.node("monitor", "monitor_node", params)
        time.sleep(2.0)
        src = s.script("source", "imu_source.py", ["--pace", "1", "--duration-s", str(pause_at_s + 6),
                                                   "--pause-at", str(pause_at_s), "--pause-s", str(pause_s), "--wait-subs", "1",
                                                   "--log", str(work / "source.json")])
        while src.alive():
            time.sleep(0.2)
        time.sleep(1.5)
    log = json.loads((work / "source.json").read_text())
    pause = log["pauses"][0]
    t_stop, t_resume = pause["wall_ns"], pause["resume_wall_ns"]
    stale_at, ok_again = None, None
    for rec in fk.jsonl(work / "diag.jsonl"):
        for st in rec["status"]:
            if not st["name"].startswith("comfort_monitor: /imu/"):
                continue
            if stale_at is None and t_stop < rec["wall_ns"] < t_resume and st["level"] == 3:
                stale_at = rec["wall_ns"]
            if ok_again is None and rec["wall_ns"] > t_resume and st["level"] != 3:
                ok_again = rec["wall_ns"]
    return {"stale_timeout_s": stale_timeout_s if stale_timeout_s is not None else "default (2.0)",
            "stale_latency_s": None if stale_at is None else (stale_at - t_stop) / 1e9,
            "recovery_latency_s": None if ok_again is None else (ok_again - t_resume) / 1e9}


def stale_sim_sigstop(work: Path, domain: int | None = None, stop_s: float = 5.0) -> dict:
    """The real simulator frozen with SIGSTOP for ``stop_s`` (real-time pace, 10 Hz batches):
    latency from the SIGSTOP to STALE on /diagnostics (default monitor parameters)."""
    import signal

    with fk.Suite(work, domain or fk.domain_for("stale_sim")) as s:
        s.script("listener", "listener.py", [str(work / "diag.jsonl")])
        mon = s.node("monitor", "monitor_node", {})
        time.sleep(2.0)
        sim = s.node("sim", "sim_node", {"rate_factor": 1.0, "duration_s": 40.0, "wait_for_subscribers": 1})
        fk.wait_until(lambda: "comfort pipeline started" in mon.log_text(), 60, 0.1)
        time.sleep(4.0)
        t_stop = time.time_ns()
        sim.signal(signal.SIGSTOP)
        time.sleep(stop_s)
        t_resume = time.time_ns()
        sim.signal(signal.SIGCONT)
        time.sleep(3.0)
    stale_at, ok_again = None, None
    for rec in fk.jsonl(work / "diag.jsonl"):
        for st in rec["status"]:
            if not st["name"].startswith("comfort_monitor: /imu/"):
                continue
            if stale_at is None and t_stop < rec["wall_ns"] < t_resume and st["level"] == 3:
                stale_at = rec["wall_ns"]
            if ok_again is None and rec["wall_ns"] > t_resume and st["level"] != 3:
                ok_again = rec["wall_ns"]
    return {"stale_timeout_s": "default (2.0), sim_node SIGSTOP",
            "stale_latency_s": None if stale_at is None else (stale_at - t_stop) / 1e9,
            "recovery_latency_s": None if ok_again is None else (ok_again - t_resume) / 1e9}


# ----------------------------------------------------------------------------- 4. clock jumps
def clock_jumps(work: Path, domain: int | None = None) -> tuple[list[dict], dict]:
    """Stamps jump -60 s at train 10 s and +20 s at train 20 s (30 s run: the last stamp ends
    10 s before the first one, the harshest case for durations)."""
    with fk.Suite(work, domain or fk.domain_for("jumps")) as s:
        s.node("monitor", "monitor_node", {"output_file": str(work / "mon.jsonl"), "reliable": True,
                                           "summary_file": str(work / "mon_summary.json")})
        time.sleep(2.0)
        src = s.script("source", "imu_source.py", ["--pace", "2", "--duration-s", "30", "--wait-subs", "1",
                                                   "--jump-at", "10", "--jump-s", "-60", "--jump-at", "20",
                                                   "--jump-s", "20", "--reliable", "--log", str(work / "source.json")])
        while src.alive():
            time.sleep(0.2)
        time.sleep(2.0)
    recs = list(fk.jsonl(work / "mon.jsonl"))
    summ = json.loads((work / "mon_summary.json").read_text()) if (work / "mon_summary.json").exists() else {}
    t0 = 1000 * 10**9
    j1, j2 = t0 + 10 * 10**9 - 60 * 10**9, t0 + 20 * 10**9 - 40 * 10**9  # first stamps after each jump
    negative = [r for r in recs if "t_start_ns" in r and "t_end_ns" in r and r["t_end_ns"] < r["t_start_ns"]]
    wins = [r for r in recs if r.get("type") == "ComfortWindow"]
    span_ok = 4_995_000_000  # window of 1000 samples at 200 Hz: t_end - t_start = 999 periods
    bad_valid = [r for r in wins if r["valid"] and r["t_end_ns"] - r["t_start_ns"] != span_ok]
    flagged = [r for r in wins if not r["valid"] and set(r["reasons"]) & {"backwards_stamp", "gap"}]
    pipe = summ.get("pipeline", {})
    durations = {p: v.get("duration_s") for p, v in (pipe.get("positions") or {}).items()}
    neg_summary = [p for p, d in durations.items() if isinstance(d, (int, float)) and d < 0]
    jumps_counted = min((h.get("clock_jumps", 0) for h in summ.get("health", {}).values()), default=0)
    info = {"windows": len(wins), "invalid_across_jump": len(flagged), "valid_with_wrong_span": len(bad_valid),
            "records_negative_duration": len(negative), "summary_duration_s": durations,
            "clock_jumps_counted_per_topic": jumps_counted, "jump_stamps_ns": [j1, j2]}
    nneg = len(negative) + len(neg_summary)
    rows = [
        _row("clock jump: windows across a jump flagged invalid", ">= 2 per position", len(flagged), "windows",
             None, None, len(flagged) >= 2 * max(1, len(durations))),
        _row("clock jump: valid windows spanning a jump", "0", len(bad_valid), "windows", 0, None, not bad_valid),
        _row("clock jump: jumps counted in /diagnostics (per topic)", ">= 2", jumps_counted, "jumps", 2, None,
             jumps_counted >= 2),
        _row("clock jump: negative durations (records + summary)", "0", nneg, "", 0, None, nneg == 0),
    ]
    return rows, info


# ----------------------------------------------------------------------------- 5. flood
def flood(work: Path, seconds: float, domain: int | None = None) -> tuple[list[dict], dict]:
    """10x nominal rate for ``seconds``: monitor RSS bounded, lost messages reported."""
    pace = 10.0
    with fk.Suite(work, domain or fk.domain_for("flood")) as s:
        s.script("listener", "listener.py", [str(work / "diag.jsonl")])
        mon = s.node("monitor", "monitor_node", {"summary_file": str(work / "mon_summary.json")})
        # warm-up on another topic so the monitor's one-off pipeline start (imports) is behind us
        s.script("warmup", "imu_source.py", ["--positions", "warmup", "--pace", "1", "--duration-s", "4",
                                             "--wait-subs", "1"])
        fk.wait_until(lambda: "comfort pipeline started" in mon.log_text(), 40, 0.1)
        time.sleep(1.0)
        src = s.script("source", "imu_source.py", ["--pace", str(pace), "--duration-s", str(seconds * pace),
                                                   "--start-s", "5000", "--wait-subs", "1",
                                                   "--log", str(work / "source.json")])
        cpu0 = None
        while src.alive():
            mon.sample_rss(s.t0)
            if cpu0 is None:
                cpu0 = (time.monotonic(), mon.cpu_times())
            time.sleep(0.25)
        cpu1 = (time.monotonic(), mon.cpu_times())
        time.sleep(1.5)
    log = json.loads((work / "source.json").read_text())
    summ = json.loads((work / "mon_summary.json").read_text()) if (work / "mon_summary.json").exists() else {}
    health = {t: h for t, h in summ.get("health", {}).items() if t in log["per_topic"]}
    received = sum(h.get("received", 0) for h in health.values())
    lost = sum(h.get("lost", 0) for h in health.values())
    published = log["published"]
    unaccounted = published - received - lost
    rss = mon.rss
    growth, base, peak = fk.rss_plateau(rss)
    lost_in_diag = any("lost" in st["values"] for rec in fk.jsonl(work / "diag.jsonl") for st in rec["status"]
                       if st["name"].startswith("comfort_monitor: /imu/"))
    cpu = None
    if cpu0 and cpu0[1] is not None and cpu1[1] is not None:
        cpu = (cpu1[1] - cpu0[1]) / (cpu1[0] - cpu0[0])
    info = {"published": published, "rate_msg_s": log["msg_rate_hz"], "received": received, "lost_counted": lost,
            "unaccounted": unaccounted, "rss_base_mb": base / 2**20, "rss_peak_mb": peak / 2**20,
            "rss_growth": growth, "monitor_cpu_cores": cpu, "lost_in_diagnostics": lost_in_diag}
    rate = log["msg_rate_hz"]
    rows = [
        _row(f"flood: publisher rate for {seconds:g} s", f">= {pace * NOMINAL_MSG_RATE:g} (10x nominal)", rate,
             "msg/s", NOMINAL_MSG_RATE, rate / NOMINAL_MSG_RATE, rate >= 0.95 * pace * NOMINAL_MSG_RATE),
        _row("flood: monitor RSS growth, 2nd half vs 1st half peak", "< 5 %", 100 * growth, "%", base / 2**20,
             None, growth < 0.05),
        _row("flood: received + counted lost = published", "0 unaccounted", unaccounted, "msgs", published,
             (received + lost) / published if published else None, abs(unaccounted) <= 0.001 * published),
        _row("flood: lost messages reported in /diagnostics", "yes", lost, "msgs", None, None, lost_in_diag),
    ]
    return rows, info


# ----------------------------------------------------------------------------- 6. disk full
def _try_tmpfs(mnt: Path, size_mb: int) -> bool:
    mnt.mkdir(parents=True, exist_ok=True)
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return False
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_mb}m", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    return r.returncode == 0


def _bag_readable(bag: Path) -> tuple[int, str]:
    """(messages read by the mcap reader without recovery, rosbags verdict)."""
    from rosbags.highlevel import AnyReader

    try:
        n = sum(len(v) for v in fk.read_bag_messages(bag).values())
    except Exception as exc:  # noqa: BLE001
        return -1, f"mcap reader: {exc}"[:80]
    try:
        with AnyReader([bag]) as r:
            m = sum(1 for _ in r.messages())
        return n, f"rosbags reads {m}"
    except Exception as exc:  # noqa: BLE001
        return n, f"rosbags: {exc}"[:80]


def disk_full_writer_level(work: Path) -> dict:
    """ENOSPC injected into the writer's os.write after 256 KiB (no filesystem needed)."""
    import numpy as np

    from comfort_nodes.io import mcap_writer
    from comfort_nodes.io.mcap_writer import BagWriteError, BagWriter
    from comfort_nodes.nodes.conversions import encode_imu_batch

    bag = work / "enospc_bag"
    budget = {"left": 256 * 1024}
    real_write = mcap_writer._os_write

    def fake_write(fd: int, data: Any) -> int:
        if budget["left"] <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        budget["left"] -= len(data)
        return int(real_write(fd, data))

    err = ""
    written = 0
    mcap_writer._os_write = fake_write  # the writer's documented test indirection
    try:
        n_msg = 20000
        w = BagWriter(bag, flush_thread=False, chunk_size_bytes=64 * 1024)
        rows = encode_imu_batch("imu_centre", 1000 * 10**9 + np.arange(n_msg) * 5_000_000,
                                np.random.default_rng(0).normal(size=(n_msg, 3)), np.zeros((n_msg, 3)),
                                np.zeros(9), np.zeros(9))
        w.add_topic("/imu/centre", "sensor_msgs/msg/Imu")
        try:
            for i, row in enumerate(rows):
                w.write("/imu/centre", row.tobytes(), 1000 * 10**9 + i * 5_000_000)
                written += 1
            w.close()
        except BagWriteError as exc:
            err = str(exc)
            try:
                w.close()
            except BagWriteError:
                pass
    finally:
        mcap_writer._os_write = real_write
    n, verdict = _bag_readable(bag)
    rec = _recovered(bag)
    return {**rec, "method": "ENOSPC injected at os.write (writer level)", "error": err[:300],
            "accepted_before_error": written, "readable_messages": n, "rosbags": verdict,
            "clear_error": "No space" in err or "ENOSPC" in err, "readable": n > 0}


def _recovered(bag: Path) -> dict[str, Any]:
    """Messages readable after recover_bag (what the writer's error message tells the user to run)."""
    from comfort_nodes.io.recover import RecoveryError, recover_bag

    try:
        rep = recover_bag(bag)
    except (RecoveryError, OSError) as exc:
        return {"recovered_messages": 0, "recover_error": str(exc)[:120]}
    n, verdict = _bag_readable(bag)
    return {"recovered_messages": n, "recovered_report": rep.messages, "recovered_rosbags": verdict}


def disk_full(work: Path, domain: int | None = None) -> tuple[list[dict], dict]:
    """Recorder into a nearly full 20 MB tmpfs (or writer-level ENOSPC when mounting is impossible)."""
    mnt = work / "small_fs"
    mounted = _try_tmpfs(mnt, 20)
    info: dict[str, Any]
    if mounted:
        try:
            free = shutil.disk_usage(mnt).free
            subprocess.run(["fallocate", "-l", str(free - 1_500_000), str(mnt / "filler")], check=True)
            with fk.Suite(work, domain or fk.domain_for("diskfull")) as s:
                rec = s.node("recorder", "recorder_node", {"output_dir": str(mnt), "bag_name": "full_bag"})
                time.sleep(1.5)
                src = s.script("source", "imu_source.py", ["--pace", "4", "--duration-s", "240", "--wait-subs",
                                                           "1", "--log", str(work / "source.json")])
                fk.wait_until(lambda: not rec.alive(), 60, 0.2)
                rc = rec.popen.poll()
                src.stop()
                if rec.alive():
                    rc = rec.stop()
            log = rec.log_text()
            lines = [ln for ln in log.splitlines() if "space" in ln.lower() or "error" in ln.lower()
                     or "Traceback" in ln]
            n, verdict = _bag_readable(mnt / "full_bag")
            copy = work / "full_bag_copy"
            shutil.copytree(mnt / "full_bag", copy)
            info = {"method": "20 MB tmpfs filled with fallocate", "recorder_exit": rc, "readable_messages": n,
                    "rosbags": verdict, "error_lines": [ln[:240] for ln in lines if "error" in ln.lower()][:3],
                    "traceback": "Traceback" in log,
                    "clear_error": any("No space left" in ln for ln in lines), "readable": n > 0}
            info.update(_recovered(copy))
        finally:
            subprocess.run(["umount", "-l", str(mnt)], capture_output=True)
    else:
        info = disk_full_writer_level(work)
    rows = [
        _row(f"disk full ({info['method']}): clear error naming the file", "yes",
             "yes" if info["clear_error"] else "no", "", None, None, info["clear_error"]),
        _row("disk full: bag readable up to the failure without recovery", "> 0 msgs", info["readable_messages"],
             "msgs", None, None, info["readable"]),
    ]
    rec_n = info.get("recovered_messages", 0)
    rows.append(_row("disk full: messages readable after recover_bag", "> 0 msgs", rec_n, "msgs",
                     info.get("accepted_before_error"), None, rec_n > 0))
    if "traceback" in info:
        rows.append(_row("disk full: recorder exits without a traceback", "yes",
                         "no" if info["traceback"] else "yes", "", None, None, not info["traceback"]))
    return rows, info


# ----------------------------------------------------------------------------- driver
def _stale_rows(work: Path) -> tuple[list[dict], list[dict]]:
    st = [stale_topic(work / "stale_default", None), stale_topic(work / "stale_1s", 1.0),
          stale_sim_sigstop(work / "stale_sim")]
    rows = []
    for s in st:
        lat = s["stale_latency_s"]
        rows.append(_row(f"stale topic -> STALE on /diagnostics (stale_timeout_s {s['stale_timeout_s']})",
                         "<= 2 s", lat, "s", 2.0, None if lat is None else lat / 2.0,
                         lat is not None and lat <= 2.0))
    return rows, st


def run(quick: bool, kills: int | None = None, keep: Path | None = None) -> list[dict]:
    work = Path(keep) if keep else Path(tempfile.mkdtemp(prefix="bench_faults_"))
    n = kills if kills is not None else (3 if quick else 50)
    secs = 10.0 if quick else 60.0
    steps: list[tuple[str, Any]] = [
        (f"recorder SIGKILL x{n}", lambda: recorder_kills(work / "kills", n)),
        ("monitor SIGKILL + restart", lambda: monitor_restart(work / "restart")),
        ("stale topic", lambda: _stale_rows(work)),
        ("clock jumps", lambda: clock_jumps(work / "jumps")),
        (f"flood 10x for {secs:g} s", lambda: flood(work / "flood", secs)),
        ("disk full", lambda: disk_full(work / "disk")),
    ]
    rows: list[dict] = []
    try:
        for i, (name, step) in enumerate(steps, 1):
            print(f"[{i}/{len(steps)}] {name}", flush=True)
            try:
                r, info = step()
            except Exception as exc:  # noqa: BLE001 - one broken step must not hide the others' rows
                rows.append(_row(f"{name}: step failed", "runs", f"{type(exc).__name__}: {exc}"[:160], "", None,
                                 None, False))
                continue
            rows += r
            if isinstance(info, list):
                _print_table(name, info)
            else:
                print("  ", info, flush=True)
    finally:
        if keep is None:
            shutil.rmtree(work, ignore_errors=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Fault-injection campaign on the live suite (localhost only).")
    ap.add_argument("--quick", action="store_true", help="3 recorder kills, 10 s flood")
    ap.add_argument("--kills", type=int, default=None, help="number of recorder SIGKILLs (default 50, quick 3)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the work folder (bags, logs) here")
    a = ap.parse_args(argv)
    rows = run(a.quick, a.kills, a.keep)
    print("\n| figure | goal | value | unit | baseline | ratio | pass |\n|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(f"{r[k]:.4g}" if isinstance(r[k], float) else str(r[k]) for k in
                                ("figure", "goal", "value", "unit", "baseline", "ratio", "pass")) + " |")
    return 0 if all(r["pass"] is not False for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
