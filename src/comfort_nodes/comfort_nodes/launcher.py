"""comfort-suite: start a configured suite (simulator or player, monitor, recorder) as processes on localhost-only DDS.

A suite file (YAML) lists the processes::

    domain_id: 0              # 0 or absent: one derived from this process id
    stop_when_done: [sim]     # when these have exited, stop the others (empty: run until Ctrl-C)
    processes:
      - name: monitor
        executable: monitor_node            # sim_node, monitor_node, recorder_node, player_node
        params_file: monitor.yaml           # relative to the suite file
        params: {output_file: out/live.jsonl}   # -p NAME:=VALUE overrides
      - name: sim
        executable: sim_node
        params_file: sim.yaml
        start_delay_s: 1.0

Every child gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the suite's ``ROS_DOMAIN_ID``
(:func:`track_sim.rosenv.child_env`), its own log file, and is shown on a status line
(pid, state, CPU, memory, last log line). Ctrl-C / SIGTERM: SIGINT to every child, SIGTERM after
``sigint_timeout_s``, SIGKILL after ``sigterm_timeout_s``.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from track_sim.rosenv import child_env, default_domain_id

#: Executables the suite can start, as Python modules (the same code as the console scripts).
EXECUTABLES = {
    "sim_node": "track_sim.nodes.sim_node",
    "monitor_node": "comfort_nodes.nodes.monitor_node",
    "recorder_node": "comfort_nodes.nodes.recorder_node",
    "player_node": "comfort_nodes.nodes.player_node",
}
CONFIG_DIR = Path(__file__).resolve().parents[1] / "config"


def config_path(name: str) -> Path:
    """A file of comfort_nodes/config (source tree or installed share folder)."""
    p = Path(name)
    if p.exists():
        return p
    for base in (CONFIG_DIR, Path(sys.prefix) / "share" / "comfort_nodes" / "config"):
        if (base / name).exists():
            return base / name
    raise FileNotFoundError(f"{name}: no such file (looked in ., {CONFIG_DIR})")


def _param_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "[" + ",".join(f"'{x}'" if isinstance(x, str) else _param_value(x) for x in v) + "]"
    return str(v)


@dataclass
class ProcessSpec:
    """One child process of a suite."""

    name: str
    executable: str
    params_file: str = ""
    params: dict[str, Any] = field(default_factory=dict)
    start_delay_s: float = 0.0

    def command(self) -> list[str]:
        module = EXECUTABLES.get(self.executable)
        if module is None:
            raise ValueError(f"process '{self.name}': unknown executable '{self.executable}' "
                             f"(one of {', '.join(EXECUTABLES)})")
        cmd = [sys.executable, "-m", module, "--ros-args"]
        if self.params_file:
            cmd += ["--params-file", str(self.params_file)]
        for k, v in self.params.items():
            cmd += ["-p", f"{k}:={_param_value(v)}"]
        return cmd


def load_suite(path: Path | str) -> tuple[list[ProcessSpec], dict[str, Any]]:
    """(processes, options) of a suite YAML; errors name the file and the entry."""
    path = Path(path)
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict) or not isinstance(data.get("processes"), list):
        raise ValueError(f"{path}: a suite needs a 'processes' list")
    specs = []
    for i, entry in enumerate(data["processes"]):
        if not isinstance(entry, dict) or "executable" not in entry:
            raise ValueError(f"{path}: processes[{i}] needs an 'executable'")
        pf = entry.get("params_file", "")
        if pf:
            pf_path = (path.parent / pf) if not Path(pf).is_absolute() else Path(pf)
            if not pf_path.exists():
                raise ValueError(f"{path}: processes[{i}] params_file {pf_path} does not exist")
            pf = str(pf_path)
        specs.append(ProcessSpec(str(entry.get("name", entry["executable"])), str(entry["executable"]), pf,
                                 dict(entry.get("params") or {}), float(entry.get("start_delay_s", 0.0))))
    opts = {k: v for k, v in data.items() if k != "processes"}
    return specs, opts


class Suite:
    """Child processes sharing one localhost-only ROS domain."""

    def __init__(self, specs: list[ProcessSpec], domain_id: int | None = None, log_dir: Path | str = "out/suite",
                 sigint_timeout_s: float = 10.0, sigterm_timeout_s: float = 5.0) -> None:
        self.specs = specs
        self.domain_id = domain_id or default_domain_id()
        self.env = child_env(self.domain_id)
        self.env["PYTHONUNBUFFERED"] = "1"
        self.log_dir = Path(log_dir)
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self.logs: dict[str, Path] = {}
        self.sigint_timeout_s = sigint_timeout_s
        self.sigterm_timeout_s = sigterm_timeout_s

    def start(self, names: list[str] | None = None) -> None:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for spec in self.specs:
            if names is not None and spec.name not in names:
                continue
            if spec.start_delay_s:
                time.sleep(spec.start_delay_s)
            log = self.logs[spec.name] = self.log_dir / f"{spec.name}.log"
            fh = log.open("wb")
            self.procs[spec.name] = subprocess.Popen(spec.command(), env=self.env, stdout=fh, stderr=subprocess.STDOUT,
                                                     start_new_session=True)
            fh.close()

    def running(self, name: str) -> bool:
        p = self.procs.get(name)
        return p is not None and p.poll() is None

    def wait(self, names: list[str], timeout_s: float | None = None, poll_s: float = 0.2,
             on_tick: Any = None) -> bool:
        """Wait until every process in ``names`` has exited; False on timeout."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while any(self.running(n) for n in names):
            if deadline is not None and time.monotonic() > deadline:
                return False
            if on_tick is not None:
                on_tick()
            time.sleep(poll_s)
        return True

    def stop(self, names: list[str] | None = None) -> dict[str, int | None]:
        """SIGINT, then SIGTERM, then SIGKILL; returns exit codes."""
        targets = [n for n in (names or list(self.procs)) if self.running(n)]
        for sig, timeout in ((signal.SIGINT, self.sigint_timeout_s), (signal.SIGTERM, self.sigterm_timeout_s),
                             (signal.SIGKILL, 5.0)):
            alive = [n for n in targets if self.running(n)]
            if not alive:
                break
            for n in alive:
                try:
                    self.procs[n].send_signal(sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline and any(self.running(n) for n in alive):
                time.sleep(0.05)
        return {n: p.poll() for n, p in self.procs.items()}

    def status_lines(self) -> list[str]:
        """One line per process: name, pid, state, CPU, RSS, last log line."""
        try:
            import psutil
        except ImportError:
            psutil = None
        lines = []
        for name, p in self.procs.items():
            rc = p.poll()
            state = "running" if rc is None else f"exited {rc}"
            extra = ""
            if rc is None and psutil is not None:
                try:
                    pp = psutil.Process(p.pid)
                    t = pp.cpu_times()
                    extra = f" cpu {t.user + t.system:6.1f}s rss {pp.memory_info().rss / 2**20:5.0f} MB"
                except psutil.Error:
                    pass
            last = ""
            try:
                text = self.logs[name].read_bytes()[-400:].decode(errors="replace").strip().splitlines()
                last = text[-1][-90:] if text else ""
            except OSError:
                pass
            lines.append(f"  {name:<10} pid {p.pid:<7} {state:<10}{extra} | {last}")
        return lines


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(
        prog="comfort-suite",
        description="Start a configured suite (simulator or player, monitor, recorder) as separate processes on "
        "localhost-only DDS with one ROS_DOMAIN_ID; show a status line per process; Ctrl-C stops all cleanly.",
    )
    parser.add_argument("suite", nargs="?", default="suite_sim.yaml",
                        help="suite YAML (default: comfort_nodes/config/suite_sim.yaml)")
    parser.add_argument("--domain", type=int, default=None, help="ROS_DOMAIN_ID for the suite (default: from the "
                        "suite file, else $ROS_DOMAIN_ID, else derived from the process id)")
    parser.add_argument("--log-dir", default="out/suite", help="folder of the per-process logs (default out/suite)")
    parser.add_argument("--status-period", type=float, default=2.0, help="seconds between status lines")
    parser.add_argument("--duration", type=float, default=0.0, help="stop everything after this many seconds")
    args = parser.parse_args(argv)
    try:
        specs, opts = load_suite(config_path(args.suite))
    except (OSError, ValueError) as exc:
        print(f"comfort-suite: {exc}", file=sys.stderr)
        return 2
    env_domain = os.environ.get("ROS_DOMAIN_ID", "")
    domain = (args.domain or int(opts.get("domain_id") or 0) or (int(env_domain) if env_domain.isdigit() else 0)
              or None)
    suite = Suite(specs, domain, args.log_dir)
    stop = {"now": False}

    def _stop(*_: Any) -> None:
        stop["now"] = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    profile = suite.env.get("FASTRTPS_DEFAULT_PROFILES_FILE") or "Fast DDS defaults"
    print(f"comfort-suite: ROS_DOMAIN_ID={suite.domain_id} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, "
          f"DDS profile {profile}, logs in {suite.log_dir}/")
    suite.start()
    done_names = [str(n) for n in opts.get("stop_when_done") or []]
    t0 = time.monotonic()
    last = 0.0
    try:
        while not stop["now"]:
            now = time.monotonic()
            if now - last >= args.status_period:
                last = now
                print(f"[{now - t0:7.1f} s]")
                print("\n".join(suite.status_lines()), flush=True)
            if not any(suite.running(n) for n in suite.procs):
                break
            if done_names and not any(suite.running(n) for n in done_names):
                break
            if args.duration and now - t0 > args.duration:
                break
            time.sleep(0.1)
    finally:
        codes = suite.stop()
        print("comfort-suite: stopped: " + ", ".join(f"{n} -> {c}" for n, c in codes.items()))
    bad = [c for c in codes.values() if c not in (0, None, -signal.SIGINT)]
    return 1 if bad else 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
