"""Peak memory and time of ``comfort-analyze`` on a real >= 10 GB bag (issue 6: "under 500 MB peak
memory for a 10 GB bag"), measured, not extrapolated.

The bag is written with the project's recorder writer (:class:`comfort_nodes.io.mcap_writer.BagWriter`:
file header, schemas, channels, ``rosbag2`` metadata record, summary with statistics and chunk
index, ``metadata.yaml``) in the recorder's layout: 3 ``sensor_msgs/Imu`` topics at 200 Hz
(``/imu/front_bogie``, ``/imu/centre``, ``/imu/rear_bogie``) plus ``/train/odom`` at 10 Hz, one
zstd chunk per 0.5 s of message time (the recorder's default flush interval), a MessageIndex per
channel after each chunk. To write 10 GB in minutes instead of hours, one 0.5 s block of messages is
encoded once (CDR and MCAP Message records) and re-stamped for every chunk with numpy: receive and
publish times, header stamps, the acceleration (cycled from a 60 s pool of the synthetic car-body
signal of :mod:`comfort_nodes.analysis.testbags`, so windows are plausible and valid) and the
odometry chainage (40 m/s). Chunk and MessageIndex records are laid out here exactly as
``McapFileWriter.add_chunk_record`` does (the index built with numpy instead of one Python call
per message); chunk CRCs are 0 ("not computed", MCAP spec), zstd level 1. Everything else is the
project writer's.

The CLI is then run as a child process (``comfort-analyze BAG -o OUT -q``: all outputs, tables,
figures and report.html) in an interpreter that reports its own ``VmHWM`` at exit (not the kernel's
``ru_maxrss``, which keeps the forking parent's high-water mark across exec),
and a psutil sampler (every 0.2 s) records the RSS over time, from which the growth per hour of
log is fitted over 10-60 % of the run (the scan; the output phase is at the end). The bag is in the page cache after writing, so
the time is CPU-bound, not disk-bound. The outputs are deleted afterwards; the bag is kept in a cache
(``$TMPDIR/bench_bigbag_cache/v1/<size>gb``; ``<size>gb.json`` beside it is written last and marks it complete,
so a killed write is never reused) unless ``--no-cache``; ``--write-only`` writes the cached bag and stops.

Usage: python benchmarks/bench_bigbag.py [--quick] [--gb SIZE] [--keep] [--no-cache] [--write-only]
  full: 10 GB (~92 h of log, several minutes); --quick: 0.5 GB (~4.6 h).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from comfort_nodes.analysis import testbags as tb
from comfort_nodes.io.imu_cdr import IMU_MSGTYPE, ODOMETRY_MSGTYPE

GOAL_MB = 500.0
POSITIONS = ("front_bogie", "centre", "rear_bogie")
FS_HZ = 200.0
ODOM_HZ = 10.0
SPEED_MPS = 40.0
BLOCK_NS = 500_000_000  # recorder default flush interval (0.5 s of message time per chunk)
POOL_S = 60  # distinct acceleration seconds, cycled
T0_NS = 1_700_000_000_000_000_000
_MSG_HEADER = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log, publish
_CHUNK_HEADER = struct.Struct("<QQQI")  # message start, end, uncompressed size, crc
OP_CHUNK, OP_MESSAGE_INDEX = 0x06, 0x07


@dataclass
class _Template:
    raw: npt.NDArray[np.uint8]  # one block of Message records (uncompressed chunk content)
    log_rel: npt.NDArray[np.int64]  # receive time of each message relative to the block start
    idx_log: npt.NDArray[np.intp]  # (n, 8) byte indices of log_time
    idx_pub: npt.NDArray[np.intp]
    idx_sec: npt.NDArray[np.intp]  # (n, 4) header stamp sec
    idx_nsec: npt.NDArray[np.intp]
    idx_acc: npt.NDArray[np.intp]  # (n_imu, 24) linear_acceleration x, y, z
    idx_x: npt.NDArray[np.intp]  # (n_odom, 8) pose.position.x (chainage)
    acc_pool: npt.NDArray[np.uint8]  # (pool blocks, n_imu, 24)
    channels: npt.NDArray[np.int64]  # channel id of each message
    offsets: npt.NDArray[np.int64]  # record offset of each message in the block
    n_imu: int


def _bytes_idx(offs: npt.NDArray[np.int64], width: int) -> npt.NDArray[np.intp]:
    return (offs[:, None] + np.arange(width)[None, :]).astype(np.intp)


def _template(channel_of: dict[str, int], seed: int = 0) -> _Template:
    """One BLOCK_NS block: 3 x 100 IMU messages and 5 odometry messages, in receive order."""
    n_i = int(round(BLOCK_NS / 1e9 * FS_HZ))
    n_o = int(round(BLOCK_NS / 1e9 * ODOM_HZ))
    rel_i = (np.arange(n_i) * (1e9 / FS_HZ)).round().astype(np.int64)
    rel_o = (np.arange(n_o) * (1e9 / ODOM_HZ)).round().astype(np.int64)
    msgs: list[tuple[int, int, str, bytes]] = []  # (time, order, topic, cdr)
    for k, pos in enumerate(POSITIONS):
        cdr = tb.serialize_imu(T0_NS + rel_i, np.zeros((n_i, 3)), f"imu_{pos}")
        msgs += [(int(t), k, f"/imu/{pos}", d) for t, d in zip(rel_i.tolist(), cdr, strict=True)]
    probe = 12345.678
    cdr_o = tb.serialize_odom(T0_NS + rel_o, np.full(n_o, probe), np.full(n_o, SPEED_MPS))
    x_off = cdr_o[0].find(struct.pack("<d", probe))
    assert x_off > 0 and all(c.find(struct.pack("<d", probe)) == x_off for c in cdr_o)
    msgs += [(int(t), 9, "/train/odom", d) for t, d in zip(rel_o.tolist(), cdr_o, strict=True)]
    msgs.sort(key=lambda m: (m[0], m[1]))
    raw = bytearray()
    offs, logs, chans, imu_rows, odom_rows, imu_topic = [], [], [], [], [], []
    for t, _o, topic, d in msgs:
        offs.append(len(raw))
        logs.append(t)
        chans.append(channel_of[topic])
        (imu_rows if topic.startswith("/imu/") else odom_rows).append(len(offs) - 1)
        if topic.startswith("/imu/"):
            imu_topic.append(POSITIONS.index(topic[5:]))
        raw += _MSG_HEADER.pack(0x05, 22 + len(d), channel_of[topic], 0, t, t) + d
    offs_a = np.array(offs, np.int64)
    data = offs_a + _MSG_HEADER.size
    fid_len = np.array([len(f"imu_{POSITIONS[k]}") + 1 for k in imu_topic], np.int64)
    acc_off = data[imu_rows] + 4 + ((12 + fid_len + 7) // 8) * 8 + 25 * 8  # serialize_imu layout
    # acceleration pool: POOL_S s of the synthetic signal per position, in template message order
    n_pool = int(POOL_S * 1e9 // BLOCK_NS)
    sig = [tb.synth_signal(POOL_S, FS_HZ, seed=seed * len(POSITIONS) + k)[1].reshape(n_pool, n_i, 3) for k in range(len(POSITIONS))]
    order_in_pos = np.zeros(len(imu_rows), np.int64)
    seen = [0] * len(POSITIONS)
    for j, k in enumerate(imu_topic):
        order_in_pos[j] = seen[k]
        seen[k] += 1
    pool = np.stack([sig[k][:, i, :] for k, i in zip(imu_topic, order_in_pos.tolist(), strict=True)], axis=1)
    acc_pool = np.ascontiguousarray(pool.astype("<f8")).view(np.uint8).reshape(n_pool, len(imu_rows), 24)
    return _Template(
        raw=np.frombuffer(bytes(raw), np.uint8).copy(), log_rel=np.array(logs, np.int64),
        idx_log=_bytes_idx(offs_a + 15, 8), idx_pub=_bytes_idx(offs_a + 23, 8),
        idx_sec=_bytes_idx(data + 4, 4), idx_nsec=_bytes_idx(data + 8, 4), idx_acc=_bytes_idx(acc_off, 24),
        idx_x=_bytes_idx(data[odom_rows] + x_off, 8), acc_pool=acc_pool, channels=np.array(chans, np.int64),
        offsets=offs_a, n_imu=len(imu_rows))


def write_big_bag(path: Path, target_bytes: int = 0, level: int = 1, log_s: float = 0.0, seed: int = 0) -> dict[str, Any]:
    """Write a bag of >= ``target_bytes`` (the .mcap file) or of ``log_s`` seconds of log at ``path``;
    ``seed`` varies the acceleration pool. Returns counts and timings."""
    import zstandard
    from mcap.records import ChunkIndex

    from comfort_nodes.io.mcap_writer import BagWriter

    t_cpu, t_wall = time.process_time(), time.perf_counter()
    bw = BagWriter(path, flush_thread=False)
    for pos in POSITIONS:
        bw.add_topic(f"/imu/{pos}", IMU_MSGTYPE, tb.QOS_SENSOR)
    bw.add_topic("/train/odom", ODOMETRY_MSGTYPE, tb.QOS_SENSOR)
    channel_of = {name: t.channel_id for name, t in bw._topics.items()}  # noqa: SLF001 - bench of the writer
    tp = _template(channel_of, seed)
    f = bw._file  # noqa: SLF001 - the open McapFileWriter; chunks appended as add_chunk_record lays them out
    compress = zstandard.ZstdCompressor(level=level).compress
    cids = sorted(set(tp.channels.tolist()))
    sel = {c: np.flatnonzero(tp.channels == c) for c in cids}
    idx_tab = {c: np.empty((sel[c].size, 2), "<u8") for c in cids}
    for c in cids:
        idx_tab[c][:, 1] = tp.offsets[sel[c]]
    odom_rows = np.flatnonzero(~np.isin(np.arange(tp.channels.size), np.concatenate(
        [sel[channel_of[f"/imu/{p}"]] for p in POSITIONS])))
    raw = tp.raw.copy()
    n_blocks = 0
    n_want = int(round(log_s * 1e9 / BLOCK_NS)) if log_s > 0 else None
    while (f.offset < target_bytes) if n_want is None else (n_blocks < n_want):
        base = T0_NS + n_blocks * BLOCK_NS
        log = (tp.log_rel + base).astype("<u8")
        lb = log.view(np.uint8).reshape(-1, 8)
        raw[tp.idx_log] = lb
        raw[tp.idx_pub] = lb
        raw[tp.idx_sec] = (log // 1_000_000_000).astype("<u4").view(np.uint8).reshape(-1, 4)
        raw[tp.idx_nsec] = (log % 1_000_000_000).astype("<u4").view(np.uint8).reshape(-1, 4)
        raw[tp.idx_acc] = tp.acc_pool[n_blocks % tp.acc_pool.shape[0]]
        chain = SPEED_MPS * (log[odom_rows] - T0_NS).astype(np.float64) / 1e9
        raw[tp.idx_x] = chain.astype("<f8").view(np.uint8).reshape(-1, 8)
        rb = raw.tobytes()
        comp = compress(rb)
        start, end = int(log[0]), int(log[-1])
        body_len = _CHUNK_HEADER.size + 4 + 4 + 8 + len(comp)
        chunk = b"".join((bytes((OP_CHUNK,)), struct.pack("<Q", body_len),
                          _CHUNK_HEADER.pack(start, end, len(rb), 0), struct.pack("<I", 4), b"zstd",
                          struct.pack("<Q", len(comp)), comp))
        chunk_start = f.offset
        parts, offsets, pos = [], {}, chunk_start + len(chunk)
        for c in cids:
            tab = idx_tab[c]
            tab[:, 0] = log[sel[c]]
            body = tab.tobytes()
            rec = bytes((OP_MESSAGE_INDEX,)) + struct.pack("<QHI", 2 + 4 + len(body), c, len(body)) + body
            offsets[c] = pos
            pos += len(rec)
            parts.append(rec)
        indexes = b"".join(parts)
        f._append(chunk + indexes)  # noqa: SLF001
        f.add_chunk_index(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_start,
            chunk_length=len(chunk), message_index_offsets=offsets, message_index_length=len(indexes),
            compression="zstd", compressed_size=len(comp), uncompressed_size=len(rb)))
        if f.message_count == 0:
            f.message_start_time = start
        f.message_end_time = end
        f.message_count += int(tp.channels.size)
        for c in cids:
            f.channel_counts[c] = f.channel_counts.get(c, 0) + int(sel[c].size)
        n_blocks += 1
    bw.close()
    size = sum(p.stat().st_size for p in path.glob("*.mcap"))
    return {"bytes": size, "log_s": n_blocks * BLOCK_NS / 1e9, "imu_messages": n_blocks * tp.n_imu,
            "messages": n_blocks * int(tp.channels.size), "chunks": n_blocks,
            "write_cpu_s": time.process_time() - t_cpu, "write_wall_s": time.perf_counter() - t_wall}


# The CLI in a fresh interpreter that reports its own VmHWM (peak resident set of this process image) at
# exit. The kernel's ru_maxrss (wait4) is no measure here: it keeps the high-water mark across exec, so a child
# forked from a big parent reports at least the parent's RSS (bench_analyze's process holds ~1.6 GB after its
# one-hour rows, and the 0.05 GB bag's "peak" read 1662 MB though the CLI alone peaks at 259 MB).
_HWM_CHILD = """
import atexit, sys
def _hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM"):
            sys.stderr.write("@@VmHWM " + line.split()[1] + "\\n")
            sys.stderr.flush()
atexit.register(_hwm)
from comfort_nodes.cli.analyze import main
sys.exit(main(sys.argv[1:]))
"""


def analyze_child(bag: Path, out: Path, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """Run the CLI on ``bag``: peak RSS = the child's VmHWM (see _HWM_CHILD), CPU from its rusage, RSS
    timeline from psutil."""
    import psutil

    t_wall = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", _HWM_CHILD, str(bag), "-o", str(out), "-q", *extra],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    samples: list[tuple[float, float]] = []
    stop = threading.Event()

    def sample() -> None:
        try:
            p = psutil.Process(proc.pid)
            while not stop.is_set():
                samples.append((time.perf_counter() - t_wall, p.memory_info().rss / 1e6))
                stop.wait(0.2)
        except psutil.Error:
            pass

    th = threading.Thread(target=sample, daemon=True)
    th.start()
    _pid, status, ru = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t_wall
    stop.set()
    th.join()
    proc.returncode = os.waitstatus_to_exitcode(status)  # reaped by wait4; tell Popen
    err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
    hwm = [ln.split()[1] for ln in err.splitlines() if ln.startswith("@@VmHWM ")]
    if not hwm:
        raise RuntimeError(f"comfort-analyze on {bag} reported no VmHWM (exit {proc.returncode}): {err[-2000:]}")
    err = "\n".join(ln for ln in err.splitlines() if not ln.startswith("@@VmHWM "))
    return {"rc": proc.returncode, "wall_s": wall, "cpu_s": ru.ru_utime + ru.ru_stime,
            "peak_mb": int(hwm[-1]) * 1024 / 1e6, "samples": samples, "stderr": err[-2000:]}


def growth_mb_per_h(samples: list[tuple[float, float]], log_h: float) -> float:
    """Slope of RSS over 10-60 % of the run (inside the scan), per hour of log (the scan streams the bag at
    a roughly constant rate, so wall time maps linearly to log time)."""
    if len(samples) < 10:
        return float("nan")
    t = np.array([s[0] for s in samples])
    r = np.array([s[1] for s in samples])
    m = (t >= 0.1 * t[-1]) & (t <= 0.6 * t[-1])
    if m.sum() < 5:
        return float("nan")
    slope = np.polyfit(t[m], r[m], 1)[0]  # MB per wall second
    return float(slope * t[-1] / log_h)


CACHE = Path(tempfile.gettempdir()) / "bench_bigbag_cache" / "v1"


def cached_bag(size_gb: float, cache: Path = CACHE) -> tuple[Path, dict[str, Any]]:
    """The ``size_gb`` bag in the cache (written once; ``<size>gb.json`` beside it holds the write's counts)."""
    bag = cache / f"{size_gb:g}gb"
    info = cache / f"{size_gb:g}gb.json"
    if bag.is_dir() and info.exists():
        return bag, json.loads(info.read_text())
    cache.mkdir(parents=True, exist_ok=True)
    shutil.rmtree(bag, ignore_errors=True)  # a bag without its json is an interrupted write
    w = write_big_bag(bag, int(size_gb * 1e9))
    info.write_text(json.dumps(w))  # written last: marks the bag complete
    return bag, w


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                              cwd=Path(__file__).resolve().parent, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "?"


def run(quick: bool, gb: float | None = None, keep: bool = False, cache: bool = True) -> list[dict]:
    size_gb = gb if gb is not None else (0.5 if quick else 10.0)
    work = Path(tempfile.mkdtemp(prefix="bench_bigbag_"))
    rows: list[dict] = []
    try:
        if cache:
            bag, w = cached_bag(size_gb)
        else:
            bag = work / "big"
            w = write_big_bag(bag, int(size_gb * 1e9))
        log_h = w["log_s"] / 3600.0
        load0 = os.getloadavg()[0]
        a = analyze_child(bag, work / "out")
        load = max(load0, os.getloadavg()[0])
        summ_path = work / "out" / "summary.json"
        summ = json.loads(summ_path.read_text()) if summ_path.exists() else {}
        n_imu = (summ.get("bag") or {}).get("n_imu_messages")
        all_read = n_imu == w["imu_messages"]
        desc = f"{w['bytes'] / 1e9:.1f} GB bag, {log_h:.1f} h of 3 IMUs x 200 Hz + odometry"
        rows.append({"figure": f"peak RSS of comfort-analyze ({'quick, ' if quick else ''}{desc})",
                     "goal": f"< {GOAL_MB:.0f} MB", "value": a["peak_mb"], "unit": "MB", "baseline": None,
                     "ratio": a["peak_mb"] / GOAL_MB, "pass": bool(a["peak_mb"] < GOAL_MB and a["rc"] in (0, 1)),
                     "load": load})
        g = growth_mb_per_h(a["samples"], log_h)
        if size_gb >= 10.0 and a["rc"] in (0, 1):  # the figure bench_analyze reports
            res = {"gb": w["bytes"] / 1e9, "log_h": log_h, "peak_mb": a["peak_mb"], "cpu_s": a["cpu_s"],
                   "wall_s": a["wall_s"], "load": load, "utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                   "commit": _commit()}
            out_json = Path(__file__).resolve().parent / "results" / "bigbag_10gb.json"
            out_json.parent.mkdir(exist_ok=True)
            out_json.write_text(json.dumps(res, indent=1) + "\n")
        rows.append({"figure": "RSS growth during the scan, per hour of log (psutil, 10-60 % of the run)", "goal": "info",
                     "value": g, "unit": "MB/h", "baseline": None, "ratio": None, "pass": None})
        rows.append({"figure": f"comfort-analyze time on that bag (CPU of the child; load {load:.1f})", "goal": "info",
                     "value": a["cpu_s"], "unit": "s", "baseline": a["wall_s"],
                     "ratio": w["log_s"] / a["cpu_s"] if a["cpu_s"] else None, "pass": None})
        rows.append({"figure": "every IMU message of the big bag analysed (summary n_imu_messages)", "goal": "all",
                     "value": float(all_read), "unit": "bool", "baseline": w["imu_messages"], "ratio": None,
                     "pass": bool(all_read and a["rc"] in (0, 1))})
        rows.append({"figure": "writing the big bag (project BagWriter, re-stamped block, zstd 1)", "goal": "info",
                     "value": w["write_wall_s"], "unit": "s", "baseline": w["write_cpu_s"], "ratio": None, "pass": None})
        if a["rc"] not in (0, 1):
            rows.append({"figure": "comfort-analyze exit code", "goal": "0 or 1", "value": a["rc"], "unit": "",
                         "baseline": None, "ratio": None, "pass": False, "stderr": a["stderr"]})
        print(json.dumps({"write": w, "analyze": {k: v for k, v in a.items() if k != "samples"},
                          "rss_samples": a["samples"][:: max(1, len(a["samples"]) // 40)]}, default=str),
              file=sys.stderr)
    finally:
        if keep:
            print(f"kept {work}", file=sys.stderr)
        else:
            shutil.rmtree(work, ignore_errors=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="0.5 GB instead of 10 GB")
    ap.add_argument("--gb", type=float, default=None, help="bag size in GB (overrides --quick)")
    ap.add_argument("--keep", action="store_true", help="keep the bag and outputs (prints the folder)")
    ap.add_argument("--no-cache", action="store_true", help="write the bag into the work folder (deleted after)")
    ap.add_argument("--write-only", action="store_true", help="write the cached bag and stop")
    args = ap.parse_args()
    if args.write_only:
        bag, w = cached_bag(args.gb if args.gb is not None else (0.5 if args.quick else 10.0))
        print(f"{bag}: {json.dumps(w)}")
        return
    for r in run(args.quick, args.gb, args.keep, cache=not args.no_cache):
        v = r["value"]
        print(f"{r['figure']}: {v:.4g} {r['unit']} (goal {r['goal']})  "
              f"{'PASS' if r['pass'] else ('FAIL' if r['pass'] is False else '')}")


if __name__ == "__main__":
    main()
