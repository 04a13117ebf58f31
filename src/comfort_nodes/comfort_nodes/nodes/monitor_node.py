"""Comfort monitor node: IMU topics in, EN 12299 / ISO 2631 metrics, events and diagnostics out.

A thin adapter over :class:`comfort_nodes.pipeline.ComfortPipeline` (the same core the offline
analyser runs): IMU messages are taken as serialized CDR, decoded in batches with numpy
(:mod:`comfort_nodes.nodes.conversions`) and pushed with their **header stamps**; the receive
time is never used for a metric, so a replayed bag gives the same windows as the live run.

Subscriptions: every ``sensor_msgs/Imu`` topic under ``imu_prefix`` (discovered every
``discovery_period_s``) or the listed ``topics``; sensor-data QoS (best effort, volatile, keep
last ``qos_depth``). The callback drains the subscription's whole queue in one go
(``take_message`` until empty), which is what sustains >10 kmsg/s in Python.

Publications (per position ``<p>``; see docs/notes/nodes.md for the full table):

* ``/comfort/<p>/cc`` ``geometry_msgs/Vector3Stamped``: C_Cx, C_Cy, C_Cz (m/s^2) of each window,
  stamped at the window end (header time), frame ``imu_<p>``.
* ``/comfort/<p>/aw``, ``/comfort/<p>/wz`` ``Vector3Stamped`` when the pipeline reports ISO 2631
  weighted RMS per axis / Sperling Wz per axis.
* ``/comfort/<p>/<record>`` ``std_msgs/String``: one JSON object per pipeline output that is not a
  per-axis triple (N_MV blocks and running estimate, N_VA/N_VD, a_v, ...): the documented
  encoding, identical to the lines of ``output_file``.
* ``/comfort/events`` ``std_msgs/String`` JSON: discrete events (time, chainage, position, axis,
  value, duration).
* ``/diagnostics`` ``diagnostic_msgs/DiagnosticArray``: one status per IMU topic (rate, gaps, NaN,
  saturation, clock jumps, lost messages, stale after ``stale_timeout_s``, data missed before the
  monitor started) and one per position with the latest comfort values and their EN 12299 class.

Restart: a monitor that joins a stream late (first DDS publication sequence number > 1) reports the
messages it never saw as a gap at start; with ``state_file`` the last stamp and sequence number
per topic survive a kill (written every ``diagnostics_period_s``), and the restarted monitor
reports the span of stamps it never processed. No window is ever computed across that gap: the
pipeline of a new process starts from its first received sample.

Exit codes: 0 = stopped (SIGINT/SIGTERM or ``exit_after_idle_s``), 2 = bad parameter or file.
"""

from __future__ import annotations

import csv
import gc
import json
import os
import random
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from comfort_nodes.nodes.conversions import decode_imu_batch, dumps, ns_to_stamp, string_cdr, to_record
from comfort_nodes.nodes.params import Param, declare, node_argv
from track_sim.nodes.heap import HeapTrimmer
from track_sim.rosenv import apply_localhost_defaults

NODE_NAME = "comfort_monitor"
IMU_TYPE = "sensor_msgs/msg/Imu"

PARAMS = [
    Param("topics", [], "IMU topics to monitor; empty = discover every sensor_msgs/Imu topic under imu_prefix"),
    Param("imu_prefix", "/imu/", "Prefix of discovered IMU topics; the rest of the name is the position"),
    Param("mapping_file", "", "Sensor mapping YAML shared with comfort-analyze (topic -> position, kind P/A/D, "
          "mounting rotation, units); empty = /imu/<position>[_seat|_backrest] naming rule"),
    Param("discovery_period_s", 0.5, "Period of IMU topic discovery (s)", (0.05, 60.0)),
    Param("qos_depth", 5000, "History depth of the IMU subscriptions (messages; large: batches arrive at once)",
          (1, 1000000)),
    Param("pipeline_config_file", "", "YAML file with the ComfortPipeline configuration (PipelineConfig); "
          "empty = the pipeline's defaults"),
    Param("output_file", "", "Also write every output record to this file: .jsonl (one JSON object per line) "
          "or .csv; empty = no file"),
    Param("summary_file", "", "On exit write a JSON summary (pipeline summary, health, latency percentiles)"),
    Param("max_batch_delay_s", 0.1, "Longest time a received sample waits before it is pushed to the pipeline "
          "(s). Samples are pushed at once when they complete a C_C hop (hop_s x fs_hz samples), so batching "
          "bounds the CPU without delaying the windows", (0.0, 1.0)),
    Param("prefetch", True, "Filter the samples of a C_C hop received so far while the loop is idle before the "
          "hop's last message burst (ComfortPipeline.prefetch), so the push completing the hop filters only that "
          "burst: the window is published sooner; outputs unchanged (bit-identical)"),
    Param("poll_period_s", 0.05, "Longest wait of the main loop (s): the loop sleeps in a wait set over the IMU "
          "subscriptions and wakes at once when a message arrives, else after this long to run timers",
          (0.0005, 0.1)),
    Param("reliable", False, "Request RELIABLE delivery instead of the sensor-data BEST_EFFORT (needs a reliable "
          "publisher; use it when live and replayed results must be identical)"),
    Param("stale_timeout_s", 1.0, "A topic without messages for this long (wall time, s) is reported STALE; "
          "staleness is checked every 0.1 s and published at once, so STALE appears at most ~0.15 s later",
          (0.1, 3600.0)),
    Param("diagnostics_period_s", 1.0, "Period of /diagnostics (s)", (0.05, 60.0)),
    Param("saturation_mps2", 156.9, "Acceleration magnitude counted as sensor saturation (m/s^2; 16 g)",
          (1.0, 10000.0)),
    Param("gap_factor", 1.5, "A stamp step above gap_factor x the median step counts as a gap", (1.01, 100.0)),
    Param("clock_jump_s", 1.0, "A forward stamp step above this (s), or any backward step, is a clock jump",
          (0.001, 3600.0)),
    Param("odom_topic", "/train/odom", "nav_msgs/Odometry topic giving chainage (pose.position.x, m) for events; "
          "empty = none"),
    Param("summary_period_s", 10.0, "Period of /comfort/<position>/summary (running N_MV, ISO 2631 a_v, Wz) (s); "
          "0 = only at exit", (0.0, 3600.0)),
    Param("drain_on_exit_s", 3.0, "On SIGINT/SIGTERM keep taking queued samples until none arrives for 0.5 s, "
          "for at most this long (s)", (0.0, 600.0)),
    Param("exit_after_idle_s", 0.0, "Exit once data has been received and none arrives for this long (s, "
          "counted from the end of processing the last batch); 0 = run until SIGINT/SIGTERM", (0.0, 3600.0)),
    Param("state_file", "", "JSON file keeping the last header stamp and DDS sequence number per IMU topic "
          "(written every diagnostics_period_s and at exit, read at start): a restarted monitor reports the "
          "span of stamps it never processed in /diagnostics; empty = no state kept"),
]

STALE_CHECK_PERIOD_S = 0.1
#: the main loop waits event-driven from this long (stamp time, s) before a C_C hop completes
HOP_GUARD_S = 0.03
LATENCY_RESERVOIR = 4096
#: most messages taken from one IMU subscription per poll. Draining a queue "until empty" is unbounded
#: whenever messages arrive faster than they are taken (a flood, a slowed process): the pending list, its
#: decoded arrays and every message's bytes and info dict grow with the backlog, and pymalloc keeps the
#: arenas of the largest batch ever taken (reliability.md, 24 h soak of session 6). With the cap the backlog
#: stays in the subscription's DDS queue (bounded by ``qos_depth``), and the loop polls again at once
#: while a queue still holds messages. 2048 messages = ~2 MB of Python objects, >10 C_C hops at 200 Hz.
MAX_TAKE_PER_POLL = 2048
#: the executor is spun when a service request waits (the wait set wakes on it) and, as a fallback
#: for anything else on the main node, this often (s); a round costs ~1 ms of Python
EXECUTOR_FALLBACK_S = 2.0


class Reservoir:
    """Fixed-size uniform sample of a stream (Vitter's algorithm R) for percentiles of an endless
    run: memory stays ``size`` floats; count, max and the percentiles of the sample are reported
    (exact while fewer than ``size`` values were added). Seeded, so a run is reproducible."""

    def __init__(self, size: int = LATENCY_RESERVOIR, seed: int = 12299) -> None:
        self.size = size
        self.n = 0
        self.max = float("-inf")
        self.values: list[float] = []
        self._rng = random.Random(seed)

    def add(self, x: float) -> None:
        self.n += 1
        self.max = max(self.max, x)
        if len(self.values) < self.size:
            self.values.append(x)
        else:
            j = self._rng.randrange(self.n)
            if j < self.size:
                self.values[j] = x

    def percentiles(self) -> dict[str, float]:
        if not self.values:
            return {}
        a = np.asarray(self.values)
        return {"n": self.n, "p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
                "max": self.max, "sample": len(self.values)}


def read_state(path: str) -> dict[str, dict[str, Any]]:
    """The ``state_file`` of a previous run ({topic: {last_stamp_ns, last_seq, wall_ns}}); {} if absent."""
    if not path or not Path(path).exists():
        return {}
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"state_file {path}: not a monitor state file ({exc}); delete it or pick another") from None
    topics = data.get("topics") if isinstance(data, dict) else None
    if not isinstance(topics, dict):
        raise ValueError(f"state_file {path}: no 'topics' mapping; delete it or pick another")
    return {str(k): v for k, v in topics.items() if isinstance(v, dict)}


def write_state(path: str, health: dict[str, Health], previous: dict[str, dict[str, Any]] | None = None) -> None:
    """Write the state file atomically (temporary file + rename: a kill never leaves half a file);
    topics without a sample yet in this run keep their ``previous`` entry."""
    topics = dict(previous or {})
    topics.update({t: {"last_stamp_ns": h.last_stamp_ns, "last_seq": h.last_seq, "wall_ns": time.time_ns()}
                   for t, h in health.items() if h.last_stamp_ns is not None})
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(json.dumps({"topics": topics}, sort_keys=True))
    os.replace(tmp, p)

class GcPauses:
    """Cyclic-GC pauses per generation (count, total and max wall ms) from ``gc.callbacks``, for
    the summary: tells whether collections sit in the latency tail."""

    def __init__(self) -> None:
        self.stats: dict[int, list[float]] = {}
        self._t0 = 0.0
        gc.callbacks.append(self._cb)

    def _cb(self, phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            self._t0 = time.perf_counter()
            return
        ms = (time.perf_counter() - self._t0) * 1e3
        st = self.stats.setdefault(int(info.get("generation", -1)), [0, 0.0, 0.0])
        st[0] += 1
        st[1] += ms
        st[2] = max(st[2], ms)

    def close(self) -> None:
        if self._cb in gc.callbacks:
            gc.callbacks.remove(self._cb)

    def summary(self) -> dict[str, Any]:
        return {f"gen{g}": {"n": int(n), "total_ms": round(t, 3), "max_ms": round(m, 3)}
                for g, (n, t, m) in sorted(self.stats.items())}


CC_CLASSES = [(0.2, "very comfortable"), (0.3, "comfortable"), (0.4, "medium"), (float("inf"), "less comfortable")]
NMV_CLASSES = [(1.5, "very comfortable"), (2.5, "comfortable"), (3.5, "medium"), (4.5, "uncomfortable"),
               (float("inf"), "very uncomfortable")]


def comfort_class(value: float, scale: list[tuple[float, str]]) -> str:
    """EN 12299 comfort class of a value (scales of /work/shared/reference/weightings.md, seed 004 Table 2.1)."""
    for upper, name in scale:
        if value < upper:
            return name
    return scale[-1][1]


@dataclass
class Health:
    """Sensor health of one IMU topic (counts since start; rates over the last diagnostics period)."""

    topic: str
    received: int = 0
    lost: int = 0
    nan: int = 0
    saturated: int = 0
    gaps: int = 0
    clock_jumps: int = 0
    last_stamp_ns: int | None = None
    last_rx_wall: float | None = None
    last_seq: int | None = None
    median_step_ns: float | None = None
    period_count: int = 0
    rate_hz: float = 0.0
    stamp_rate_hz: float = 0.0
    steps: list[int] = field(default_factory=list)
    #: messages published on the topic before the first one this monitor received (DDS sequence)
    start_missed: int = 0
    #: stamps never processed before this monitor's first sample: (last stamp of the previous run
    #: from ``state_file``, first stamp received) in ns
    start_gap_ns: tuple[int, int] | None = None
    previous: dict[str, Any] | None = None

    def start_gap(self, first_stamp_ns: int, first_seq: int | None) -> None:
        """What this process missed before its first sample: a late join or a restart."""
        prev = self.previous or {}
        prev_seq, prev_stamp = prev.get("last_seq"), prev.get("last_stamp_ns")
        if first_seq is not None:
            before = int(prev_seq) if isinstance(prev_seq, int) and 0 < prev_seq < first_seq else 0
            self.start_missed = max(0, first_seq - 1 - before)
        if isinstance(prev_stamp, int) and first_stamp_ns > prev_stamp:
            self.start_gap_ns = (prev_stamp, int(first_stamp_ns))

    def update(self, t_ns: np.ndarray, acc: np.ndarray, seqs: list[int | None], saturation: float,
               gap_factor: float, jump_ns: int) -> None:
        n = len(t_ns)
        if self.received == 0 and n:
            self.start_gap(int(t_ns[0]), next((s for s in seqs if s is not None), None))
        self.received += n
        self.period_count += n
        self.last_rx_wall = time.monotonic()
        # fast paths (one reduction each) for the common batch: every value finite and below half
        # the saturation magnitude (|a| <= sqrt(3) max|a_i| < saturation; NaN fails the test), no
        # step outside (0, gap] and consecutive sequence numbers; the counts equal the full tests
        if not (n and float(np.max(np.abs(acc))) < 0.5 * saturation):
            finite = np.isfinite(acc)
            self.nan += int(np.count_nonzero(~finite.all(axis=1)))
            self.saturated += int(np.count_nonzero(np.linalg.norm(np.where(finite, acc, 0.0), axis=1) >= saturation))
        stamps = t_ns if self.last_stamp_ns is None else np.concatenate(([self.last_stamp_ns], t_ns))
        steps = np.diff(stamps)
        if len(steps):
            if self.median_step_ns is None or len(self.steps) < 200:
                self.steps.extend(int(s) for s in steps[:200])
                pos = [s for s in self.steps if s > 0]
                if pos:
                    self.median_step_ns = float(np.median(pos))
            lo, hi = int(steps.min()), int(steps.max())
            if lo <= 0 or hi > jump_ns:
                self.clock_jumps += int(np.count_nonzero((steps <= 0) | (steps > jump_ns)))
            if self.median_step_ns and hi > gap_factor * self.median_step_ns:
                self.gaps += int(np.count_nonzero((steps > gap_factor * self.median_step_ns) & (steps <= jump_ns)))
        self.last_stamp_ns = int(t_ns[-1])
        # DDS publication sequence numbers: a hole above the highest number seen so far is a
        # message lost on the way (a late, lower number is neither lost nor a new maximum)
        if (seqs and None not in seqs and (self.last_seq is None or seqs[0] > self.last_seq)
                and seqs[-1] - seqs[0] == len(seqs) - 1 and seqs == list(range(seqs[0], seqs[-1] + 1))):
            if self.last_seq is not None:  # consecutive: at most the hole before the first
                self.lost += seqs[0] - self.last_seq - 1
            self.last_seq = int(seqs[-1])
            return
        known = [s for s in seqs if s is not None] if None in seqs else seqs
        if known:
            sq = np.asarray(known, dtype=np.int64)
            top = np.maximum.accumulate(sq)
            prev = np.empty_like(top)
            prev[1:] = top[:-1]
            prev[0] = sq[0] - 1 if self.last_seq is None else self.last_seq
            if self.last_seq is not None:
                np.maximum(prev, self.last_seq, out=prev)
            holes = sq - prev - 1
            self.lost += int(holes[holes > 0].sum())
            self.last_seq = int(max(top[-1], prev[0]))

    def close_period(self, period_s: float) -> None:
        self.rate_hz = self.period_count / period_s if period_s > 0 else 0.0
        self.stamp_rate_hz = 1e9 / self.median_step_ns if self.median_step_ns else 0.0
        self.period_count = 0


def load_pipeline(config: dict[str, Any]) -> Any:
    """A ComfortPipeline built exactly as comfort-analyze builds it (``analysis.offline.load_core``)."""
    from comfort_nodes.analysis.offline import load_core

    make, _ = load_core()
    return make(config)


def load_pipeline_config(path: str) -> dict[str, Any]:
    if not path:
        return {}
    data = yaml.safe_load(Path(path).read_text()) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path}: the pipeline configuration must be a YAML mapping")
    return data


class OutputFile:
    """JSONL or CSV writer of output records (flushed per batch so a killed node keeps its lines)."""

    def __init__(self, path: str) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = self.path.open("w", newline="")
        self._csv = self.path.suffix.lower() == ".csv"
        self._writer: Any = None

    def write(self, recs: list[dict[str, Any]], texts: dict[int, str] | None = None) -> None:
        """Append records; ``texts`` maps ``id(rec)`` to its already encoded JSON (``dumps(rec)``,
        e.g. the text just published), which a .jsonl file reuses."""
        for rec in recs:
            if self._csv:
                flat = {k: (json.dumps(v) if isinstance(v, (list, dict)) else v) for k, v in rec.items()}
                if self._writer is None:
                    self._writer = csv.DictWriter(self._fh, fieldnames=sorted(flat), extrasaction="ignore")
                    self._writer.writeheader()
                self._writer.writerow(flat)
            else:
                text = texts.get(id(rec)) if texts else None
                self._fh.write((dumps(rec) if text is None else text) + "\n")
        self._fh.flush()

    def close(self) -> None:
        self._fh.close()


class ComfortMonitor:
    """The monitor's ROS shell around one ComfortPipeline."""

    def __init__(self, node: Any, p: dict[str, Any], input_node: Any = None) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String

        self.node = node
        #: IMU subscriptions live on a node that no executor spins: the main loop sleeps in one
        #: rcl wait set over them (:meth:`wait`) and :meth:`poll` drains every queue with
        #: ``take_message``. One wake-up per burst instead of one executor round (wait-set rebuild
        #: over every entity) per message keeps the CPU low at 10 kmsg/s, and a window is computed
        #: as soon as its last sample arrives rather than at the next poll tick.
        self.input_node = input_node or node
        self.p = p
        self.log = node.get_logger()
        # The pipeline is created once the first stream's sample rate is known, exactly as
        # comfort-analyze does: fs_hz from the configuration if given, else the median stamp step
        # of the first >10 samples rounded to an integer Hz; until then samples wait in warmup.
        self.pipeline_config = {**self.mapping_pipeline(p), **load_pipeline_config(p["pipeline_config_file"])}
        from comfort_nodes.analysis.offline import load_core

        load_core()  # import the core (scipy.signal: seconds on a loaded machine) now, not in the first callback
        self.previous_state = read_state(p["state_file"])
        self.pipeline: Any = None
        self.warmup: list[tuple[str, np.ndarray, np.ndarray, Any, list[dict[str, Any]]]] = []
        self.odom_backlog: list[tuple[int, float]] = []
        self._warm_up(float(self.pipeline_config.get("fs_hz", 200.0)))
        self._freeze_heap()
        self.gc_pauses = GcPauses()
        self._gc_off = False
        from comfort_nodes.analysis.mapping import load_mapping

        self.mapping = load_mapping(p["mapping_file"] or None)
        self.smaps: dict[str, Any] = {}
        self.qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=p["qos_depth"],
                              reliability=ReliabilityPolicy.RELIABLE if p["reliable"] else ReliabilityPolicy.BEST_EFFORT,
                              durability=DurabilityPolicy.VOLATILE)
        self.hop_samples = 200
        self.pushed: dict[str, int] = {}
        self.subs: dict[str, Any] = {}
        self._wait_set: Any = None
        self.announced: set[str] = set()
        self.health: dict[str, Health] = {}
        self.pending: dict[str, list[tuple[bytes, dict[str, Any]]]] = {}
        self.pending_age: dict[str, float | None] = {}
        self.vec_pubs: dict[tuple[str, str], tuple[Any, Any]] = {}
        self.json_pubs: dict[str, Any] = {}
        self.events_pub = node.create_publisher(String, "/comfort/events", 100)
        self.diag_pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.out = OutputFile(p["output_file"]) if p["output_file"] else None
        self.latest: dict[str, dict[str, Any]] = {}
        self.latency_rx_ms = Reservoir()
        self.latency_src_ms = Reservoir()
        #: critical path in CPU time of this thread (load-independent enough to compare code):
        #: each hop-completing ``pipeline.push`` (returned a window), and per poll from the first
        #: hop-completing push to the publication of the last window
        self.hop_push_cpu_ms = Reservoir()
        self.hop_poll_cpu_ms = Reservoir()
        self.hop_push_unfiltered = Reservoir()  # samples the hop-completing push still had to filter
        #: prefetch (``ComfortPipeline.prefetch``): messages of the last burst taken while the loop
        #: waited event-driven, per topic, and the hop (pushed // hop_samples) last prefetched
        self.event_driven = False
        self.burst: dict[str, int] = {}
        self.prefetched_hop: dict[str, int] = {}
        self.prefetches = 0
        self.prefetch_cpu_ms = 0.0
        self.records = 0
        #: largest batch taken from one subscription in one poll, and polls that stopped at the cap
        #: (MAX_TAKE_PER_POLL) with messages still queued: the loop then polls again without sleeping
        self.take_max = 0
        self.take_capped = 0
        self.more_queued = False
        #: JSON text of records published in this poll, by id(record), reused for output_file
        self._texts: dict[int, str] = {}
        #: outputs of this poll's pushes whose windows are published (their records by output index)
        #: but whose other records (events, blocks) and output_file lines wait for the end of the
        #: poll (:meth:`emit_deferred`)
        self.deferred: list[tuple[list[Any], dict[int, dict[str, Any]], str]] = []
        self.first_rx: float | None = None
        self.last_rx: float | None = None
        self.errors: list[str] = []
        self._last_diag = time.monotonic()
        self.trimmer = HeapTrimmer(30.0)
        self._subscribe_listed()
        # Periodic jobs run by the main loop (:meth:`run_due`), not rclpy timers: an executor round
        # over the main node costs ~1 ms of Python, more than all the IMU work at 3 x 200 Hz.
        now = time.monotonic()
        self.jobs: list[list[Any]] = []  # [period_s, next_due, job]
        if not p["topics"]:
            self.discover()
            self.jobs.append([p["discovery_period_s"], now + p["discovery_period_s"], self.discover])
        self.jobs.append([p["diagnostics_period_s"], now + p["diagnostics_period_s"], self.publish_diagnostics])
        self.stale_topics: set[str] = set()
        self.jobs.append([STALE_CHECK_PERIOD_S, now + STALE_CHECK_PERIOD_S, self.check_stale])
        if p["summary_period_s"] > 0:
            self.jobs.append([p["summary_period_s"], now + p["summary_period_s"], self.publish_summary])
        self.odom_sub: Any = None
        if p["odom_topic"]:
            from nav_msgs.msg import Odometry

            # on the unspun input node: taken by poll() before the IMU samples
            self.odom_sub = self.input_node.create_subscription(Odometry, p["odom_topic"], self.on_odom, 100)

    def run_due(self, now: float) -> float:
        """Run the periodic jobs that are due; returns the monotonic time of the next one."""
        for job in self.jobs:
            if now >= job[1]:
                job[1] = max(job[1] + job[0], now)  # like a timer: no burst of catch-up calls
                job[2]()
        return min(job[1] for job in self.jobs)

    # ------------------------------------------------------------------ subscriptions
    def _subscribe_listed(self) -> None:
        for topic in self.p["topics"]:
            self.subscribe(topic)

    def sensor_map(self, topic: str, frame_ids: tuple[str, ...] = ()) -> Any:
        """Position, kind and mounting of a topic: the same rule the offline analyser applies."""
        smap = self.smaps.get(topic)
        if smap is None:
            smap = self.smaps[topic] = self.mapping.resolve(topic, frame_ids)
        return smap

    def discover(self) -> None:
        prefix = self.p["imu_prefix"]
        for topic, types in self.node.get_topic_names_and_types():
            if topic.startswith(prefix) and IMU_TYPE in types and topic not in self.subs:
                self.subscribe(topic)

    def subscribe(self, topic: str) -> None:
        from sensor_msgs.msg import Imu

        def never_called(raw: bytes, info: dict[str, Any]) -> None:  # the input node is not spun
            self.pending[topic].append((raw, info))

        self.subs[topic] = self.input_node.create_subscription(Imu, topic, never_called, self.qos, raw=True)
        self._wait_set = None  # rebuilt with the new subscription
        self.health[topic] = Health(topic, previous=self.previous_state.get(topic))
        self.pending[topic] = []
        self.pending_age[topic] = None
        self.pushed[topic] = 0
        self.log.info(f"monitoring {topic}")

    def wait(self, timeout_s: float) -> bool:
        """Sleep in one rcl wait set until a message is queued on an IMU or odometry subscription,
        a request reaches a service of the main node (parameters), or ``timeout_s`` (s) passed.
        Returns True when a service request waits (the caller spins the executor)."""
        subs = [*self.subs.values(), *([self.odom_sub] if self.odom_sub is not None else [])]
        services = list(self.node.services)
        if self._wait_set is None:
            from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

            self._wait_set = _rclpy.WaitSet(len(subs), 0, 0, 0, len(services), 0, self.input_node.context.handle)
        ws = self._wait_set
        ws.clear_entities()  # rcl_wait nulls what was not ready: the entities are added before each wait
        for sub in subs:
            ws.add_subscription(sub.handle)
        for srv in services:
            ws.add_service(srv.handle)
        ws.wait(max(0, int(timeout_s * 1e9)))
        return bool(services and ws.get_ready_entities("service"))

    def hop_horizon_s(self) -> float:
        """Stamp time (s) until the first topic completes its next C_C hop, from the sample count
        still missing and the topic's stamp rate; 0 while a rate is unknown. The main loop sleeps
        without waking on messages until ``HOP_GUARD_S`` before that, then waits event-driven, so
        a window is computed when its last sample arrives without a wake-up per message burst."""
        horizon = float("inf")
        for topic, h in self.health.items():
            if not h.median_step_ns:
                return 0.0
            missing = self.hop_samples - (self.pushed[topic] + len(self.pending[topic])) % self.hop_samples
            horizon = min(horizon, (missing - 1) * h.median_step_ns / 1e9)
        return horizon if self.health else 0.0

    def next_due(self, now: float) -> float:
        """Monotonic time at which pending samples reach ``max_batch_delay_s`` (inf if none wait)."""
        ages = [a for a in self.pending_age.values() if a is not None]
        return min(ages) + self.p["max_batch_delay_s"] if ages else float("inf")

    def poll(self) -> int:
        """Drain every IMU subscription; push a topic's samples when they complete a C_C hop or
        have waited ``max_batch_delay_s``. Returns the number of messages taken."""
        now = time.monotonic()
        taken_total = 0
        if self.odom_sub is not None:
            with self.odom_sub.handle:
                while (odom := self.odom_sub.handle.take_message(self.odom_sub.msg_type, False)) is not None:
                    self.on_odom(odom[0])
        try:
            taken_total = self._take_and_push(now, taken_total)
        finally:
            if self._gc_off:  # collections wait until this poll's windows are published
                self._gc_off = False
                gc.enable()
        self.emit_deferred()
        if taken_total:
            self.last_rx = time.monotonic()  # idle is counted from the end of processing, not reception
        return taken_total

    def _take_and_push(self, now: float, taken_total: int) -> int:
        """Drain each IMU queue; push a topic's samples when due (see :meth:`poll`). The cyclic GC
        is disabled from the first hop-completing push on (``_gc_off``; :meth:`poll` enables it
        again), so no collection pause lands between a hop's last sample and its window's
        publication."""
        from sensor_msgs.msg import Imu

        path_c0: float | None = None
        self.more_queued = False
        for topic, sub in self.subs.items():
            batch = self.pending[topic]
            n0 = len(batch)
            with sub.handle:
                for _ in range(MAX_TAKE_PER_POLL):
                    taken = sub.handle.take_message(Imu, True)
                    if taken is None:
                        break
                    batch.append(taken)
                else:  # stopped at the cap: the queue may hold more, the main loop polls again at once
                    self.more_queued = True
                    self.take_capped += 1
            n_new = len(batch) - n0
            self.take_max = max(self.take_max, n_new)
            if n_new:
                taken_total += n_new
                if self.first_rx is None:
                    self.first_rx = now
                self.last_rx = now
                self.health[topic].last_rx_wall = now
                if self.pending_age[topic] is None:
                    self.pending_age[topic] = now
                if self.event_driven:
                    self.burst[topic] = n_new
            if not batch:
                continue
            done = self.pushed[topic]
            completes_hop = (done + len(batch)) // self.hop_samples > done // self.hop_samples
            age = now - (self.pending_age[topic] or now)
            if completes_hop or age >= self.p["max_batch_delay_s"]:
                if completes_hop:
                    if not self._gc_off and gc.isenabled():
                        gc.disable()
                        self._gc_off = True
                    if path_c0 is None:
                        path_c0 = time.thread_time()
                self.flush_topic(topic)
        if path_c0 is not None:
            self.hop_poll_cpu_ms.add((time.thread_time() - path_c0) * 1e3)
        return taken_total

    def flush_topic(self, topic: str, hold: bool = True) -> None:
        """Decode and push the topic's pending messages (``hold=False``: and prefetch what the
        pipeline holds of the topic's channel)."""
        batch = self.pending[topic]
        if batch:
            self.pending[topic] = []
            self.pending_age[topic] = None
            self.pushed[topic] += len(batch)
            self.process(topic, batch, hold)
            if self.last_rx is not None:
                self.last_rx = max(self.last_rx, time.monotonic())
        elif not hold and self.pipeline is not None and topic in self.smaps and not self.smaps[topic].ignore:
            self.pipeline.prefetch(self.smaps[topic].position, self.smaps[topic].kind)

    def prefetch_idle(self) -> None:
        """Called by the main loop before it sleeps or waits: a topic whose next burst (the size of
        its last burst taken while waiting event-driven, at least ``HOP_GUARD_S`` of samples) will
        complete its C_C hop gets its pending messages pushed and the pipeline's held samples
        filtered now (once per hop), so the hop-completing push filters only that burst. Costs one
        extra filtering call per topic and hop; outputs are unchanged (ComfortPipeline.prefetch)."""
        if self.pipeline is None or not self.p["prefetch"] or not hasattr(self.pipeline, "prefetch"):
            return
        c0 = None
        for topic in self.subs:
            have = self.pushed[topic] + len(self.pending[topic])
            into = have % self.hop_samples
            hop = have // self.hop_samples
            if not into or self.prefetched_hop.get(topic) == hop:
                continue
            step = self.health[topic].median_step_ns
            guard = int(HOP_GUARD_S * 1e9 / step) if step else 1
            if self.hop_samples - into > max(self.burst.get(topic, 1), guard):
                continue
            if c0 is None:
                c0 = time.thread_time()
            self.prefetched_hop[topic] = hop
            self.flush_topic(topic, hold=False)
            self.prefetches += 1
        if c0 is not None:
            self.prefetch_cpu_ms += (time.thread_time() - c0) * 1e3
            if self.deferred:  # outputs of a push whose hop the pipeline saw end (e.g. after a time fault)
                self.emit_deferred()

    def flush_pending(self) -> None:
        for topic in list(self.pending):
            self.flush_topic(topic)
        self.emit_deferred()

    def on_odom(self, msg: Any) -> None:
        t = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self.pipeline is None:
            self.odom_backlog.append((t, msg.pose.pose.position.x))
        elif hasattr(self.pipeline, "push_odometry"):
            self.pipeline.push_odometry(np.array([t], dtype=np.int64), np.array([msg.pose.pose.position.x]))

    @staticmethod
    def _freeze_heap() -> None:
        """Collect once, then move every object alive now (modules, scipy, filter designs, the
        pipeline) to the permanent generation: later collections only scan what the monitor
        allocates while running, so a full collection no longer walks the ~10^5 start-up objects."""
        gc.collect()
        gc.freeze()

    def _warm_up(self, fs_hz: float) -> None:
        """Design the weighting filters once before subscribing (seconds of CPU; they are cached),
        so the first window is not late by the design time."""
        t0 = time.monotonic()
        try:
            warm = load_pipeline({**self.pipeline_config, "fs_hz": fs_hz})
            n = int(fs_hz)
            t = np.arange(n, dtype=np.int64) * int(1e9 / fs_hz)
            acc = np.zeros((n, 3))
            acc[:, 2] = 9.80665
            for kind in ("P", "A", "D"):
                warm.push("warm-up", t, acc, kind=kind)
        except Exception as exc:  # noqa: BLE001 - a bad configuration is reported when the data arrive
            self.log.warning(f"pipeline warm-up failed: {exc}")
        self.log.info(f"pipeline warm-up at {fs_hz:g} Hz took {time.monotonic() - t0:.1f} s")

    @staticmethod
    def mapping_pipeline(p: dict[str, Any]) -> dict[str, Any]:
        if not p["mapping_file"]:
            return {}
        from comfort_nodes.analysis.mapping import load_mapping

        return dict(load_mapping(p["mapping_file"]).pipeline)

    def start_pipeline(self, fs_est_hz: float) -> None:
        from comfort_nodes.analysis.offline import nominal_rate_hz

        cfg = dict(self.pipeline_config)
        cfg.setdefault("fs_hz", nominal_rate_hz(fs_est_hz))
        self.pipeline = load_pipeline(cfg)
        conf = getattr(self.pipeline, "config", None)
        self.hop_samples = max(1, int(round(getattr(conf, "hop_s", 1.0) * getattr(conf, "fs_hz", cfg["fs_hz"]))))
        self.log.info(f"comfort pipeline started: {type(self.pipeline).__name__} fs_hz={cfg['fs_hz']}")
        self._freeze_heap()
        if self.odom_backlog and hasattr(self.pipeline, "push_odometry"):
            ot, oc = zip(*self.odom_backlog, strict=True)
            self.pipeline.push_odometry(np.array(ot, dtype=np.int64), np.array(oc))
        self.odom_backlog = []

    def publish_summary(self) -> None:
        """Running whole-run results per position (N_MV run estimate, a_v, Wz) as JSON."""
        from std_msgs.msg import String

        if self.pipeline is None:
            return
        try:
            summary = self.pipeline.summary()
        except Exception as exc:  # noqa: BLE001 - a summary failure must not stop monitoring
            self.log.warning(f"pipeline summary failed: {exc}")
            return
        positions = getattr(summary, "positions", None)
        if not isinstance(positions, dict):
            return
        for pos, ps in positions.items():
            rec = to_record(ps)
            self._json_pub(str(pos), "summary").publish(String(data=dumps(rec)))
            if isinstance(rec.get("n_mv_run"), (int, float)):
                self.latest.setdefault(str(pos), {})["n_mv_run"] = rec["n_mv_run"]

    # ------------------------------------------------------------------ processing
    def process(self, topic: str, batch: list[tuple[bytes, dict[str, Any]]], hold: bool = True) -> None:
        try:
            t_ns, acc, _, frame_ids = decode_imu_batch([b[0] for b in batch])
        except ValueError as exc:
            msg = f"{topic}: {exc}"
            self.errors.append(msg)
            self.log.error(msg)
            return
        infos = [b[1] for b in batch]
        self.health[topic].update(
            t_ns, acc, [i.get("publication_sequence_number") for i in infos], self.p["saturation_mps2"],
            self.p["gap_factor"], int(self.p["clock_jump_s"] * 1e9),
        )
        smap = self.sensor_map(topic, tuple(frame_ids[:1]))
        if smap.ignore:
            return
        if topic not in self.announced:
            self.announced.add(topic)
            self.log.info(f"{topic}: position '{smap.position}' channel {smap.kind} ({smap.source})")
        if self.pipeline is None:
            self.warmup.append((topic, t_ns, acc, smap, infos))
            mine = np.concatenate([w[1] for w in self.warmup if w[0] == topic])
            steps = np.diff(mine)
            steps = steps[steps > 0]
            if steps.size < 10:
                return
            self.start_pipeline(1e9 / float(np.median(steps)))
            pending, self.warmup = self.warmup, []
            for tp, t, a, sm, inf in pending:
                self.push(tp, t, a, sm, inf)
            return
        self.push(topic, t_ns, acc, smap, infos, hold)

    def push(self, topic: str, t_ns: np.ndarray, acc: np.ndarray, smap: Any, infos: list[dict[str, Any]],
             hold: bool = True) -> None:
        c0 = time.thread_time()
        held = self.pipeline.held_samples(smap.position, smap.kind) if hasattr(self.pipeline, "held_samples") else 0
        if hold:
            outputs = self.pipeline.push(smap.position, t_ns, smap.apply(acc), kind=smap.kind)
        else:
            outputs = self.pipeline.push(smap.position, t_ns, smap.apply(acc), kind=smap.kind, hold=False)
        if not outputs:
            return
        if any(_is_window(o) for o in outputs):
            self.hop_push_cpu_ms.add((time.thread_time() - c0) * 1e3)
            self.hop_push_unfiltered.add(float(held + len(t_ns)))

        def latency(rec: dict[str, Any]) -> None:  # of a window: reception of its last sample -> published
            if not isinstance(rec.get("t_end_ns"), int):
                return
            now_ns = time.time_ns()
            i = int(np.searchsorted(t_ns, rec["t_end_ns"], side="right")) - 1
            info = infos[min(max(i, 0), len(infos) - 1)]
            rx, src = info.get("received_timestamp") or 0, info.get("source_timestamp") or 0
            if rx:
                self.latency_rx_ms.add((now_ns - rx) / 1e6)
            if src:
                self.latency_src_ms.add((now_ns - src) / 1e6)

        # Windows first, at once: the other topics' pushes of this poll and the events (which the
        # pipeline lists before the window; ~25 per hop on a rough track) would otherwise delay them
        # by milliseconds; only the windows are converted here, the rest at the end of the poll.
        windows = {i: to_record(o) for i, o in enumerate(outputs) if _is_window(o)}
        self.emit(list(windows.values()), smap.position, latency, write=False)
        self.deferred.append((outputs, windows, smap.position))

    def emit_deferred(self) -> None:
        """Convert and publish the deferred records and write every record to ``output_file`` in
        pipeline order."""
        deferred, self.deferred = self.deferred, []
        for outputs, windows, position in deferred:
            recs = [windows[i] if i in windows else to_record(o) for i, o in enumerate(outputs)]
            self.emit([r for i, r in enumerate(recs) if i not in windows], position, write=False)
            if self.out is not None:
                self.out.write(recs, self._texts)
        self._texts.clear()

    def emit(self, recs: list[dict[str, Any]], position: str, published: Any = None, write: bool = True) -> None:
        """Publish each record (``published(rec)`` is called right after), then write them to ``output_file``."""
        for rec in recs:
            rec.setdefault("position", position)
            try:
                text = self._publish_record(rec)
                if text is not None and self.out is not None:
                    self._texts[id(rec)] = text
            except Exception as exc:  # noqa: BLE001 - a publishing problem must never stop the monitor
                msg = f"publishing {rec.get('type')} of {rec.get('position')}: {exc}"
                if msg not in self.errors:
                    self.errors.append(msg)
                    self.log.error(msg)
            if published is not None:
                published(rec)
        self.records += len(recs)
        if write and self.out is not None:
            self.out.write(recs, self._texts)
            self._texts.clear()

    def _publish_record(self, rec: dict[str, Any]) -> str | None:
        """Publish one record on its topic(s); returns its JSON text if one was published. JSON
        records go out pre-serialized (:func:`string_cdr`: the bytes rclpy would produce)."""
        rtype = str(rec.get("type", "record"))
        if rtype == "DiscreteEvent":  # the many per-peak records: one JSON message each, not in ``latest``
            text = dumps(rec)
            self.events_pub.publish(string_cdr(text))
            return text
        pos = str(rec.get("position"))
        published_triple = False
        for prefix, keys in _TRIPLES:
            if keys[0] in rec and keys[1] in rec and keys[2] in rec:
                self._publish_vector(pos, prefix, rec, keys)
                published_triple = True
        text = None
        if "event" in rtype.lower():  # event statistics
            text = dumps(rec)
            self.events_pub.publish(string_cdr(text))
        elif not published_triple or any(k in rec for k in ("n_mv", "a_v", "n_va", "n_vd")):
            text = dumps(rec)
            self._json_pub(pos, _snake(rtype)).publish(string_cdr(text))
        latest = self.latest.get(pos)
        if latest is None:
            latest = self.latest[pos] = {}
        latest.update({k: v for k, v in rec.items() if isinstance(v, (int, float))})
        return text

    def _publish_vector(self, position: str, prefix: str, rec: dict[str, Any], keys: tuple[str, str, str]) -> None:
        """Publish one per-axis triple; the message of each topic is allocated once and refilled
        (``publish`` serializes it at the call, so reuse is safe)."""
        key = (position, prefix)
        pm = self.vec_pubs.get(key)
        if pm is None:
            from geometry_msgs.msg import Vector3Stamped

            msg = Vector3Stamped()
            msg.header.frame_id = f"imu_{position}"
            pub = self.node.create_publisher(Vector3Stamped, f"/comfort/{topic_token(position)}/{prefix}", 50)
            pm = self.vec_pubs[key] = (pub, msg)
        pub, msg = pm
        t_end = rec.get("t_end_ns", rec.get("t_ns", 0)) or 0
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns_to_stamp(int(t_end))
        vals = [rec[k] for k in keys]
        msg.vector.x, msg.vector.y, msg.vector.z = (float("nan") if v is None else float(v) for v in vals)
        pub.publish(msg)

    def _json_pub(self, position: str, name: str) -> Any:
        from std_msgs.msg import String

        key = f"{position}/{name}"
        pub = self.json_pubs.get(key)
        if pub is None:
            pub = self.json_pubs[key] = self.node.create_publisher(String, f"/comfort/{topic_token(position)}/{name}", 50)
        return pub

    # ------------------------------------------------------------------ diagnostics
    def is_stale(self, h: Health, now: float) -> bool:
        return h.last_rx_wall is None or now - h.last_rx_wall > self.p["stale_timeout_s"]

    def check_stale(self) -> None:
        """Every 0.1 s: a topic that has just turned stale is reported at once, not at the next period."""
        now = time.monotonic()
        stale = {t for t, h in self.health.items() if h.last_rx_wall is not None and self.is_stale(h, now)}
        if stale - self.stale_topics:
            self.stale_topics = stale
            self.publish_diagnostics(close_period=False)
        self.stale_topics = stale

    def publish_diagnostics(self, close_period: bool = True) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        now = time.monotonic()
        if close_period:
            period = now - self._last_diag
            self._last_diag = now
            self.trimmer.maybe_trim()  # freed C heap back to the OS every 30 s (track_sim.nodes.heap)
            if self.p["state_file"]:
                try:
                    write_state(self.p["state_file"], self.health, self.previous_state)
                except OSError as exc:
                    msg = f"state_file {self.p['state_file']}: {exc}"
                    if msg not in self.errors:
                        self.errors.append(msg)
                        self.log.error(msg)
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        for topic, h in self.health.items():
            if close_period:
                h.close_period(period)
            st = DiagnosticStatus(name=f"{NODE_NAME}: {topic}", hardware_id=topic)
            stale = self.is_stale(h, now)
            problems = [name for name, v in (("NaN", h.nan), ("saturation", h.saturated), ("gaps", h.gaps),
                                             ("clock jumps", h.clock_jumps), ("lost", h.lost)) if v]
            if h.start_gap_ns is not None:
                a, b = h.start_gap_ns
                problems.append(f"restart gap: {(b - a) / 1e9:.3f} s of stamps not processed ({a} .. {b} ns)")
            if h.start_missed:
                problems.append(f"gap at start: {h.start_missed} messages published before the first one received")
            if stale:
                st.level, st.message = DiagnosticStatus.STALE, "stale: no message for " + (
                    "ever" if h.last_rx_wall is None else f"{now - h.last_rx_wall:.1f} s")
            elif problems:
                st.level, st.message = DiagnosticStatus.WARN, ", ".join(problems)
            else:
                st.level, st.message = DiagnosticStatus.OK, "ok"
            vals = {"rate_hz": f"{h.rate_hz:.1f}", "stamp_rate_hz": f"{h.stamp_rate_hz:.2f}", "received": h.received,
                    "lost": h.lost, "nan": h.nan, "saturated": h.saturated, "gaps": h.gaps,
                    "clock_jumps": h.clock_jumps, "last_stamp_ns": h.last_stamp_ns, "start_missed": h.start_missed}
            if h.start_gap_ns is not None:
                vals.update(start_gap_s=f"{(h.start_gap_ns[1] - h.start_gap_ns[0]) / 1e9:.6f}",
                            start_gap_from_ns=h.start_gap_ns[0], start_gap_to_ns=h.start_gap_ns[1])
            st.values = [KeyValue(key=k, value=str(v)) for k, v in vals.items()]
            arr.status.append(st)
        for position, latest in self.latest.items():
            st = DiagnosticStatus(name=f"{NODE_NAME}: comfort {position}", hardware_id=position)
            st.level = DiagnosticStatus.OK
            parts = []
            if "n_mv" in latest:
                parts.append(f"N_MV {latest['n_mv']:.2f} {comfort_class(latest['n_mv'], NMV_CLASSES)}")
            if "n_mv_run" in latest:
                parts.append(f"N_MV run {latest['n_mv_run']:.2f}")
            ccs = [latest.get(f"cc_{ax}") for ax in "xyz"]
            if all(isinstance(c, (int, float)) for c in ccs):
                worst = max(float(c) for c in ccs if c is not None)
                parts.append(f"max C_C {worst:.3f} m/s^2 {comfort_class(worst, CC_CLASSES)}")
            st.message = "; ".join(parts) or "no window yet"
            st.values = [KeyValue(key=k, value=repr(v)) for k, v in sorted(latest.items())]
            arr.status.append(st)
        self.diag_pub.publish(arr)

    # ------------------------------------------------------------------ end
    def idle_expired(self) -> bool:
        limit = self.p["exit_after_idle_s"]
        return bool(limit > 0 and self.last_rx is not None and time.monotonic() - self.last_rx > limit)

    def summary(self) -> dict[str, Any]:
        try:
            pipe = to_record(self.pipeline.summary()) if self.pipeline is not None else {}
        except Exception as exc:  # the summary must never lose the health report
            pipe = {"error": str(exc)}
        return {
            "records": self.records,
            "health": {t: {k: v for k, v in vars(h).items() if k not in ("steps", "previous")}
                       for t, h in self.health.items()},
            "latency_rx_ms": self.latency_rx_ms.percentiles(), "latency_src_ms": self.latency_src_ms.percentiles(),
            "hop_push_cpu_ms": self.hop_push_cpu_ms.percentiles(), "hop_poll_cpu_ms": self.hop_poll_cpu_ms.percentiles(),
            "hop_push_unfiltered": self.hop_push_unfiltered.percentiles(),
            "prefetch": {"enabled": bool(self.p["prefetch"]), "calls": self.prefetches,
                         "cpu_ms": round(self.prefetch_cpu_ms, 3)},
            "take": {"max_per_poll": self.take_max, "cap": MAX_TAKE_PER_POLL, "capped_polls": self.take_capped},
            "pipeline": pipe, "errors": self.errors, "gc_pauses": self.gc_pauses.summary(),
            "active_s": (self.last_rx - self.first_rx) if self.first_rx and self.last_rx else 0.0,
        }

    def close(self) -> None:
        """End of data: push what is pending, close open events (pipeline.flush), write files."""
        self.flush_pending()
        flush = getattr(self.pipeline, "flush", None)
        if callable(flush):
            outs = flush()
            if outs:
                self.emit([to_record(o) for o in outs], "")
        if self.out is not None:
            self.out.close()
        if self.p["state_file"]:
            write_state(self.p["state_file"], self.health, self.previous_state)
        if self.p["summary_file"]:
            Path(self.p["summary_file"]).write_text(json.dumps(self.summary(), indent=1, default=str))


#: per-axis triples published as Vector3Stamped: (topic suffix, record keys)
_TRIPLES = tuple((prefix, (f"{prefix}_x", f"{prefix}_y", f"{prefix}_z")) for prefix in ("cc", "aw", "wz"))


def _is_window(output: Any) -> bool:
    """Is a pipeline output a C_C window (record type ``ComfortWindow``)?"""
    if isinstance(output, dict):
        return output.get("type") == "ComfortWindow"
    return type(output).__name__ == "ComfortWindow"


def topic_token(name: str) -> str:
    """A position name as a valid ROS topic token (letters, digits, '_'; not starting with a digit)."""
    token = "".join(c if c.isalnum() or c == "_" else "_" for c in name) or "unnamed"
    return f"p{token}" if token[0].isdigit() else token


def _snake(name: str) -> str:
    out = "".join(("_" + c.lower()) if c.isupper() else c for c in name).lstrip("_")
    return out.replace("__", "_") or "record"


def run(argv: list[str]) -> int:
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    apply_localhost_defaults()
    rclpy.init(args=argv, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node(NODE_NAME)
    input_node = rclpy.create_node(NODE_NAME + "_input")
    stop = {"now": False}

    def _stop(*_: Any) -> None:
        stop["now"] = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    try:
        p = declare(node, PARAMS)
        monitor = ComfortMonitor(node, p, input_node)
    except (ValueError, OSError, ParameterException) as exc:  # one line naming the parameter, no traceback
        node.get_logger().error(str(exc))
        input_node.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)  # parameter services (woken by the wait set) and anything else, every 2 s
    period = p["poll_period_s"]
    next_spin = 0.0
    service_ready = False
    try:
        while not stop["now"] and not monitor.idle_expired():
            monitor.poll()
            t = time.monotonic()
            next_job = monitor.run_due(t)
            if service_ready or t >= next_spin:
                executor.spin_once(timeout_sec=0.0)
                next_spin = t + EXECUTOR_FALLBACK_S
            # event-driven near a hop's end (wake when a message or request arrives), else sleep until
            # a pending batch, a job or the hop's last samples are due
            monitor.prefetch_idle()  # idle before the hop's last burst: filter what it holds now
            if monitor.more_queued:  # a queue still holds messages (MAX_TAKE_PER_POLL): no sleep
                service_ready = False
                continue
            until = min(next_spin, next_job, monitor.next_due(t), t + period)
            quiet = monitor.hop_horizon_s() - HOP_GUARD_S
            if quiet > 0.002:
                monitor.event_driven = False
                time.sleep(max(0.0, min(until, t + quiet) - time.monotonic()))
                service_ready = False
            else:
                monitor.event_driven = True
                service_ready = monitor.wait(until - time.monotonic())
    except ExternalShutdownException:
        pass
    finally:
        # SIGINT/SIGTERM: finish what DDS already holds (a monitor behind a fast publisher may lag);
        # stop once nothing arrived for 0.5 s, at most drain_on_exit_s.
        deadline = time.monotonic() + p["drain_on_exit_s"]
        quiet_since = time.monotonic()
        while time.monotonic() < deadline and time.monotonic() - quiet_since < 0.5:
            if monitor.poll():
                quiet_since = time.monotonic()
            else:
                time.sleep(period)
        monitor.close()
        input_node.destroy_node()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point (``ros2 run comfort_nodes monitor_node --ros-args --params-file config/monitor.yaml``)."""
    return run(node_argv(argv, "Comfort monitor node: IMU topics in (header stamps), EN 12299 / ISO 2631 metrics on "
        "/comfort/<position>/..., events on /comfort/events, health on /diagnostics.", PARAMS))


if __name__ == "__main__":
    sys.exit(main())
