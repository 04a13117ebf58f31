"""Offline analyser speed, memory and robustness on a generated bag: 3 IMUs x 200 Hz + odometry.

The bag is written by the project's recorder writer (``BagWriter``: zstd chunks closed every
0.5 s of message time, CRCs, message indexes), one hour long as the goal states (also with --quick:
a 10-minute bag pays the per-bag fixed costs six times per hour of log and understates the speed
by ~10 %).

Figures (all in this process, same bag):
- real-time factor of the analysis (read, decode, core, spectra; no output files): goal >= 2000x
  (one hour in < 1.8 s on one core);
- baseline 1: a plain loop that reads with rosbags' AnyReader, deserialises every message with the
  rosbags type store and pushes the same ComfortPipeline (same 8192-sample batches); goal: ours
  >= 10x faster;
- baseline 2: only reading the file and decompressing its chunks (zstandard, no parsing); goal:
  ours within 3x of it;
- peak memory: the VmHWM (own peak resident set, see bench_bigbag.analyze_child) of ``comfort-analyze BAG -o OUT`` (scan and every output) on two real
  recorder-layout bags written by bench_bigbag (0.05 and 0.2 GB with --quick, 0.2 and 1 GB full, cached),
  extrapolated to 10 GB along the measured slope; plus the figure bench_bigbag measured on a real 10 GB
  bag (benchmarks/results/bigbag_10gb.json), the one that counts; goal < 500 MB;
- time to write every output (tables, figures, report.html) for information;
- fuzz campaign (analysis.fuzzing): >= 1000 corrupted bags (100 with --quick), goal: no crash and
  no valid-looking wrong value.

Usage: python benchmarks/bench_analyze.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench_bigbag (bag writer, CLI child)

from comfort_nodes.analysis import fuzzing as fz
from comfort_nodes.analysis import testbags as tb
from comfort_nodes.analysis.offline import PUSH_BATCH, analyze_bag

GOAL_RTF = 2000.0
GOAL_VS_ROSBAGS = 10.0
GOAL_VS_READ = 3.0
GOAL_MEM_MB = 500.0
TEN_GB = 10e9


def _writer() -> str:
    try:
        import comfort_nodes.io.mcap_writer  # noqa: F401

        return "project"
    except ImportError:
        return "mcap"


def make_bag(path: Path, duration_s: float) -> Path:
    return tb.standard_bag(path, duration_s=duration_s, writer=_writer(), extra_topics=True)


def bag_bytes(bag: Path) -> int:
    return sum(f.stat().st_size for f in bag.iterdir() if f.suffix == ".mcap")


def read_decompress_only(bag: Path) -> float:
    """Seconds to read every .mcap record and decompress every chunk (the I/O + zstd floor)."""
    import zstandard

    t0 = time.perf_counter()
    for f in sorted(bag.glob("*.mcap")):
        with f.open("rb", buffering=1 << 16) as fh:
            fh.seek(8)
            while True:
                head = fh.read(9)
                if len(head) < 9:
                    break
                op, ln = head[0], struct.unpack_from("<Q", head, 1)[0]
                body = fh.read(ln)
                if op == 0x06:
                    (clen,) = struct.unpack_from("<I", body, 28)
                    comp = body[32 : 32 + clen].decode()
                    (usize,) = struct.unpack_from("<Q", body, 16)
                    data = memoryview(body)[32 + clen + 8 :]
                    if comp == "zstd":
                        zstandard.ZstdDecompressor().decompress(data, max_output_size=usize)
                elif op in (0x0F, 0x02):
                    break
    return time.perf_counter() - t0


def rosbags_loop(bag: Path) -> tuple[float, int]:
    """Plain loop: rosbags AnyReader + deserialize_cdr per message, then the same core."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    from comfort_nodes.pipeline import ComfortPipeline, PipelineConfig

    ts = get_typestore(Stores.ROS2_JAZZY)
    t0 = time.perf_counter()
    pipe = ComfortPipeline(PipelineConfig.from_dict({"fs_hz": 200.0}))
    buf: dict[str, tuple[list[int], list[tuple[float, float, float]]]] = {}
    n_out = 0
    with AnyReader([bag], default_typestore=ts) as reader:
        conns = [c for c in reader.connections if c.msgtype == "sensor_msgs/msg/Imu"]
        for conn, _t, raw in reader.messages(connections=conns):
            m = ts.deserialize_cdr(raw, conn.msgtype)
            tt, aa = buf.setdefault(conn.topic, ([], []))
            tt.append(m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec)
            a = m.linear_acceleration
            aa.append((a.x, a.y, a.z))
            if len(tt) >= PUSH_BATCH:
                n_out += len(pipe.push(conn.topic.split("/")[-1], np.array(tt, np.int64), np.array(aa)))
                tt.clear()
                aa.clear()
    for topic, (tt, aa) in buf.items():
        if tt:
            n_out += len(pipe.push(topic.split("/")[-1], np.array(tt, np.int64), np.array(aa)))
    pipe.flush()
    pipe.summary()
    return time.perf_counter() - t0, n_out


# VmHWM (peak resident set of this process image): unlike ru_maxrss it is not inherited across exec
_CHILD = """
import sys, time
from comfort_nodes.analysis.offline import analyze_bag
t = time.perf_counter(); r = analyze_bag(sys.argv[1]); dt = time.perf_counter() - t
hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM")][0].split()[1]
print("@@", int(hwm) / 1024.0, dt, len(r.windows))
"""


def peak_rss_mb(bag: Path) -> tuple[float, float]:
    proc = subprocess.run([sys.executable, "-c", _CHILD, str(bag)], capture_output=True, text=True, timeout=3600)
    for line in proc.stdout.splitlines():
        if line.startswith("@@"):
            _, mb, dt, _n = line.split()
            return float(mb), float(dt)
    raise RuntimeError(proc.stderr[-2000:])


BIGBAG_RESULT = Path(__file__).resolve().parent / "results" / "bigbag_10gb.json"


def memory_rows(quick: bool, work: Path) -> list[dict]:
    """Peak RSS of ``comfort-analyze BAG -o OUT`` (all outputs) on two real bags; slope per GB -> 10 GB."""
    import bench_bigbag as bb

    sizes = (0.05, 0.2) if quick else (0.2, 1.0)
    pts = []
    for gb in sizes:
        bag, w = bb.cached_bag(gb)
        a = bb.analyze_child(bag, work / f"mem_out_{gb:g}")
        shutil.rmtree(work / f"mem_out_{gb:g}", ignore_errors=True)
        if a["rc"] not in (0, 1):
            raise RuntimeError(f"comfort-analyze failed on the {gb} GB bag: {a['stderr']}")
        pts.append((w["bytes"] / 1e9, w["log_s"] / 3600.0, a["peak_mb"]))
    (g0, h0, m0), (g1, h1, m1) = pts
    slope = (m1 - m0) / (g1 - g0)  # MB per GB of bag
    mem_10 = m1 + slope * (TEN_GB / 1e9 - g1)
    rows = [_row(f"peak RSS of comfort-analyze (child VmHWM), {g0:.2f} / {g1:.2f} GB bags ({h0:.1f} / {h1:.1f} h)", "info",
                 m1, "MB", m0, None, True)]
    measured = json.loads(BIGBAG_RESULT.read_text()) if BIGBAG_RESULT.exists() else None
    # small bags peak in the fixed output phase (figures), so their slope underestimates a 10 GB bag
    # (0.05 / 0.2 GB: +0 MB/GB; the real 10 GB bag: 496 MB): the measured figure is the goal row when present
    rows.append(_row(f"peak RSS extrapolated to 10 GB from that slope (+{slope:.1f} MB/GB = +{slope * g1 / h1:.2f} MB/h; "
                     "underestimates: small bags peak in the fixed output phase)",
                     "info" if measured else f"< {GOAL_MEM_MB:.0f} MB", mem_10, "MB", None, None,
                     True if measured else mem_10 < GOAL_MEM_MB))
    if measured:
        r = measured
        rows.append(_row(f"peak RSS measured on a real {r['gb']:.1f} GB bag (bench_bigbag.py, {r['utc']}, "
                         f"commit {r['commit']}, load {r['load']:.1f})", f"< {GOAL_MEM_MB:.0f} MB", r["peak_mb"], "MB",
                         None, None, r["peak_mb"] < GOAL_MEM_MB))
    return rows


def _row(figure: str, goal: str, value: float, unit: str, baseline: float | None, ratio: float | None, ok: bool) -> dict:
    return {"figure": figure, "goal": goal, "value": value, "unit": unit, "baseline": baseline, "ratio": ratio, "pass": bool(ok)}


def run(quick: bool) -> list[dict]:
    dur = 3600.0  # the goal's bag, in both modes (--quick shortens the memory and fuzz rows only)
    rows: list[dict] = []
    work = Path(tempfile.mkdtemp(prefix="bench_analyze_"))
    try:
        t = time.perf_counter()
        bag = make_bag(work / "bag", dur)
        gen_s = time.perf_counter() - t
        size = bag_bytes(bag)
        print(f"bag: {dur:.0f} s, 3 IMUs x 200 Hz + odometry, {size / 1e6:.1f} MB ({_writer()} writer), "
              f"generated in {gen_s:.1f} s", flush=True)
        analyze_bag(bag)  # warm imports and caches
        ours = float("inf")
        for _ in range(2):
            t = time.perf_counter()
            res = analyze_bag(bag)
            ours = min(ours, time.perf_counter() - t)
        # CPU time (time.process_time) is the one-core figure and is robust to other load on the machine;
        # the read+decompress floor is timed right after each analysis, and the ratio is the median of the
        # pairs' ratios: the VM's speed drifts by up to 1.6x within minutes, and a ratio of two minima
        # taken in different moments moved by +-15 % (2.7-4.3 in one run of 3 pairs)
        pairs: list[tuple[float, float]] = []
        for _ in range(5):
            t = time.process_time()
            analyze_bag(bag)
            a = time.process_time() - t
            t = time.process_time()
            read_decompress_only(bag)
            pairs.append((a, time.process_time() - t))
        ours_cpu = min(a for a, _ in pairs)
        rd = min(r for _, r in pairs)
        ratio = float(np.median([a / r for a, r in pairs]))
        print("analysis / read+decompress per pair: " + ", ".join(f"{a:.3f}/{r:.3f} = {a / r:.2f}" for a, r in pairs),
              flush=True)
        rtf = dur / ours_cpu
        rows.append(_row(f"analysis real-time factor, one core ({dur / 60:.0f} min bag; CPU {ours_cpu:.2f} s, wall {ours:.2f} s)",
                         f">= {GOAL_RTF:.0f}x (1 h < {3600 / GOAL_RTF:.1f} s)", rtf, "x real time", None, None,
                         rtf >= GOAL_RTF))
        rows.append(_row("analysis CPU time per hour of log", f"< {3600 / GOAL_RTF:.1f} s", ours_cpu * 3600 / dur, "s", None,
                         None, ours_cpu * 3600 / dur < 3600 / GOAL_RTF))
        t = time.process_time()
        rosbags_loop(bag)
        base_s = time.process_time() - t
        rows.append(_row("speed-up vs rosbags deserialise-per-message loop + same core (CPU)", f">= {GOAL_VS_ROSBAGS:.0f}x",
                         base_s / ours_cpu, "x", base_s, base_s / ours_cpu, base_s / ours_cpu >= GOAL_VS_ROSBAGS))
        rows.append(_row("analysis / read+decompress-only (CPU; median of 5 back-to-back pairs)", f"<= {GOAL_VS_READ:.0f}x",
                         ratio, "x", rd, ratio, ratio <= GOAL_VS_READ))
        # memory: peak RSS (the CLI child's own VmHWM: scan + every output) on two
        # real recorder-layout bags of different size (bench_bigbag's writer), the slope between them per
        # GB, extrapolated to 10 GB; and the figure measured on a real 10 GB bag by bench_bigbag, if any
        rows += memory_rows(quick, work)
        # outputs
        from comfort_nodes.analysis.outputs import write_bag_outputs

        t = time.perf_counter()
        write_bag_outputs(res, work / "out")
        rows.append(_row("writing tables, figures and report.html", "info", time.perf_counter() - t, "s", None, None, True))
        # fuzz campaign on a short bag with small chunks
        n_fuzz = 100 if quick else 1000
        fbag = tb.standard_bag(work / "fuzz", 24.0, chunk_size=48 * 1024)  # the CI fuzz test's bag
        t = time.perf_counter()
        camp = fz.run_campaign(fbag, work / "fuzzwork", n_fuzz, seed=12345)
        fz_s = time.perf_counter() - t
        bad = camp.failures
        rows.append(_row(f"fuzz cases without crash or wrong valid value ({fz_s:.0f} s; {camp.counts})",
                         f"{n_fuzz} of {n_fuzz}", float(n_fuzz - len(bad)), "cases", float(n_fuzz), None, not bad))
        for c in bad[:5]:
            print("FUZZ FAILURE:", json.dumps(vars(c)))
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="small memory bags and 100 fuzz cases (speed: one-hour bag as in full)")
    args = ap.parse_args()
    for r in run(args.quick):
        ratio = f"  ratio {r['ratio']:.3g}" if r.get("ratio") is not None else ""
        base = f"  baseline {r['baseline']:.4g}" if r.get("baseline") is not None else ""
        print(f"{r['figure']}: {r['value']:.4g} {r['unit']} (goal {r['goal']}){base}{ratio}  "
              f"{'PASS' if r['pass'] else 'FAIL'}")


if __name__ == "__main__":
    main()
