"""Process plumbing shared by the fault campaign (bench_faults.py), the soak run and the CI tests.

Every child process gets ``track_sim.rosenv.child_env(domain)`` (localhost-only DDS, its own
domain) and its own log file; nodes are started as ``python -m <module> --ros-args -p k:=v``.
Nothing here imports rclpy.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from track_sim.rosenv import child_env

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
PY = sys.executable

MODULES = {
    "sim_node": "track_sim.nodes.sim_node",
    "monitor_node": "comfort_nodes.nodes.monitor_node",
    "recorder_node": "comfort_nodes.nodes.recorder_node",
    "player_node": "comfort_nodes.nodes.player_node",
}


def domain_for(tag: str) -> int:
    """A ROS domain in 1..100 from a tag and this process id (distinct per campaign step)."""
    return (os.getpid() * 31 + sum(map(ord, tag)) * 7) % 100 + 1


def _pval(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(_pval(x) for x in v) + "]"
    if isinstance(v, str):
        return v if v else "''"
    return repr(v)


@dataclass
class Proc:
    """A child process with its log and RSS samples."""

    name: str
    popen: subprocess.Popen[bytes]
    log_path: Path
    rss: list[tuple[float, int]] = field(default_factory=list)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def sample_rss(self, t0: float) -> int | None:
        import psutil

        try:
            r = int(psutil.Process(self.pid).memory_info().rss)
        except (psutil.NoSuchProcess, psutil.ZombieProcess):
            return None
        self.rss.append((time.monotonic() - t0, r))
        return r

    def cpu_times(self) -> float | None:
        import psutil

        try:
            ct = psutil.Process(self.pid).cpu_times()
        except (psutil.NoSuchProcess, psutil.ZombieProcess):
            return None
        return float(ct.user + ct.system)

    def signal(self, sig: int) -> None:
        if self.alive():
            os.kill(self.pid, sig)

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT, then SIGTERM, then SIGKILL; returns the exit code."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if not self.alive():
                break
            self.signal(sig)
            try:
                self.popen.wait(wait)
            except subprocess.TimeoutExpired:
                continue
        rc = self.popen.wait(5)
        return int(rc)

    def kill(self) -> None:
        self.signal(signal.SIGKILL)
        self.popen.wait(5)

    def log_text(self) -> str:
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""


class Suite:
    """The processes of one campaign step, all on one domain; stops them all on exit."""

    def __init__(self, workdir: Path, domain: int) -> None:
        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.domain = domain
        self.env = child_env(domain)
        self.env["PYTHONUNBUFFERED"] = "1"
        self.procs: list[Proc] = []
        self.t0 = time.monotonic()

    def node(self, name: str, executable: str, params: dict[str, Any] | None = None) -> Proc:
        args = [PY, "-m", MODULES[executable]]
        if params:
            args += ["--ros-args"] + [x for k, v in params.items() for x in ("-p", f"{k}:={_pval(v)}")]
        return self._start(name, args)

    def script(self, name: str, script: str, args: list[str]) -> Proc:
        return self._start(name, [PY, str(HERE / script), *args])

    def _start(self, name: str, args: list[str]) -> Proc:
        log = self.workdir / f"{name}.log"
        fh = log.open("ab")
        p = subprocess.Popen(args, env=self.env, stdout=fh, stderr=subprocess.STDOUT, cwd=self.workdir)
        fh.close()
        proc = Proc(name, p, log)
        self.procs.append(proc)
        return proc

    def sample(self) -> None:
        for p in self.procs:
            if p.alive():
                p.sample_rss(self.t0)

    def close(self) -> None:
        for p in reversed(self.procs):
            if p.alive():
                p.stop(timeout=8.0)

    def __enter__(self) -> Suite:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def wait_until(pred: Callable[[], bool], timeout: float, period: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(period)
    return pred()


def jsonl(path: Path) -> Iterator[dict[str, Any]]:
    """Lines of a JSONL file written by another process (a torn last line is skipped)."""
    try:
        text = Path(path).read_text()
    except OSError:
        return
    for line in text.splitlines():
        try:
            yield json.loads(line)
        except json.JSONDecodeError:
            continue


def read_bag_messages(bag: Path) -> dict[str, list[tuple[int, int, bytes]]]:
    """{topic: [(log_time_ns, publish_time_ns, data)]} of a bag read with the ``mcap`` reader."""
    from mcap.reader import make_reader

    out: dict[str, list[tuple[int, int, bytes]]] = {}
    files = sorted(Path(bag).glob("*.mcap")) if Path(bag).is_dir() else [Path(bag)]
    for f in files:
        with f.open("rb") as fh:
            reader = make_reader(fh)
            for _, ch, msg in reader.iter_messages(log_time_order=False):
                out.setdefault(ch.topic, []).append((msg.log_time, msg.publish_time, bytes(msg.data)))
    return out


def imu_stamps(datas: list[bytes]) -> list[int]:
    """Header stamps (ns) of serialized sensor_msgs/Imu messages."""
    from comfort_nodes.nodes.conversions import decode_imu_batch

    if not datas:
        return []
    t_ns, _, _, _ = decode_imu_batch(datas)
    return [int(t) for t in t_ns]


def rss_growth(samples: list[tuple[float, int]], after_s: float) -> tuple[float, int, int]:
    """(relative growth, RSS at ``after_s``, max RSS later) of RSS samples (t_s, bytes)."""
    later = [r for t, r in samples if t >= after_s]
    if len(later) < 2:
        return float("nan"), 0, 0
    base = later[0]
    # median of the first few samples after the warm-up, against the max of the rest
    head = sorted(later[: max(1, len(later) // 10)])
    base = head[len(head) // 2]
    peak = max(later)
    return (peak - base) / base, base, peak


def rss_level_growth(samples: list[tuple[float, int]], after_s: float) -> tuple[float, int, int]:
    """(relative growth, base, end) of RSS samples (t_s, bytes): the median of the last 10 % of the samples
    after ``after_s`` against the median of the first 10 % of them (the same base as :func:`rss_growth`).

    The level at the end against the level after the warm-up, both as medians of the same number of samples:
    a lasting rise counts, a single high sample (a transient such as a file split, gone a few seconds later)
    does not; :func:`rss_growth` (the max of every later sample against that base) reports it. A creep that
    flattens still shows here in full, since the end level is measured at the end (reliability.md, session 6).
    """
    later = [r for t, r in samples if t >= after_s]
    if len(later) < 2:
        return float("nan"), 0, 0
    k = max(1, len(later) // 10)
    head, tail = sorted(later[:k]), sorted(later[-k:])
    base, end = head[len(head) // 2], tail[len(tail) // 2]
    return (end - base) / base, base, end


def rss_plateau(samples: list[tuple[float, int]]) -> tuple[float, int, int]:
    """(relative growth, peak of the first half, peak of the second half) of RSS samples (t_s, bytes).

    Bounded memory shows as a plateau: the second half of a run peaks no higher than the first.
    """
    if len(samples) < 4:
        return float("nan"), 0, 0
    t_mid = (samples[0][0] + samples[-1][0]) / 2
    first = max(r for t, r in samples if t <= t_mid)
    second = max(r for t, r in samples if t > t_mid)
    return (second - first) / first, first, second
