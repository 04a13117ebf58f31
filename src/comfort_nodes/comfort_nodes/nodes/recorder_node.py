"""Recorder node: serialized messages into rosbag2 MCAP bags in bags/.

* Subscribes with ``raw=True``: messages are written as the CDR bytes DDS delivered, never
  decoded or re-encoded.
* QoS adapts to the publishers like ``ros2 bag record``: RELIABLE only if every publisher offers
  it, TRANSIENT_LOCAL only if every publisher offers it, keep last ``qos_depth``; the publishers'
  offered profiles go into the bag (``offered_qos_profiles``) so the player can offer them again.
* Timestamps: ``log_time`` = rmw ``received_timestamp`` (system clock at reception),
  ``publish_time`` = rmw ``source_timestamp`` (system clock of the publisher when it wrote the
  sample; rclpy exposes both in the message info of ``take``). Header stamps stay in the payload.
* SIGINT/SIGTERM close the bag (summary, index, ``metadata.yaml``). After SIGKILL the bag's
  chunks written so far are readable and ``comfort_nodes.io.recover.recover_bag`` rebuilds it.
* Split by size and duration is done by the writer (``max_bag_size_bytes``/``max_bag_duration_s``).
  The default splits every hour of log time: the MCAP summary (chunk index) of one file is kept in
  memory until the file is finished, so an unsplit months-long recording grows without bound.
* ``bag_name`` is one directory name: a path separator, ``..`` or an absolute path is refused
  (ValueError naming the parameter), so nothing is written outside ``output_dir``.
* Resident memory: freed C heap is returned to the OS every 30 s (``malloc_trim``, from the
  diagnostics timer; one trim gave back 19 MiB in a soak). The step at each file split (+0.84 MiB) was
  the finished file's zstd context, kept with the file; the writer now drops it (docs/notes/reliability.md).
* Each split is logged (``split: file N started; the previous file finished in X ms; largest queue batch
  ...``): how long finishing the old file held the writer, and the largest backlog one callback drained
  from DDS in that diagnostics period and in the periods before (bench_soak.py reads these lines).
* Write failure (disk full, I/O error): the writer leaves the bag readable up to its last chunk and
  raises one :class:`~comfort_nodes.io.mcap_writer.BagWriteError`; the recorder logs it once,
  publishes an ERROR status on ``/diagnostics``, stops recording and exits with
  :data:`EXIT_WRITE_FAILED` (3), without a traceback.

Exit codes: 0 = closed cleanly, 2 = bad parameter or output path, 3 = the bag could not be written.
"""

from __future__ import annotations

import importlib
import re
import signal
import sys
import time
from datetime import datetime
from pathlib import Path
from typing import Any

from comfort_nodes.nodes.params import Param, declare, node_argv
from track_sim.nodes.heap import HeapTrimmer
from track_sim.rosenv import apply_localhost_defaults

NODE_NAME = "comfort_recorder"
EXIT_BAD_PARAMETER = 2
EXIT_WRITE_FAILED = 3

PARAMS = [
    Param("topics", [], "Topics to record; empty = every topic discovered (except exclude_topics)"),
    Param("exclude_topics", ["/rosout", "/parameter_events"], "Topics never recorded (exact names or regexes)"),
    Param("output_dir", "bags", "Folder that receives the bag directory"),
    Param("bag_name", "", "Name of the bag directory; empty = rosbag2_YYYY_MM_DD-HH_MM_SS"),
    Param("max_bag_size_bytes", 0, "Split the bag into a new .mcap file past this size (bytes); 0 = no split",
          (0, 2**62)),
    Param("max_bag_duration_s", 3600.0, "Split the bag into a new .mcap file past this duration of log time (s); "
          "0 = no split (the chunk index of one file stays in memory until the file is closed)",
          (0.0, 86400.0 * 365)),
    Param("compression", "zstd", "Chunk compression: zstd, lz4 or none"),
    Param("discovery_period_s", 0.5, "Period of topic discovery (s)", (0.05, 60.0)),
    Param("qos_depth", 5000, "History depth of the subscriptions (messages)", (1, 1000000)),
    Param("diagnostics_period_s", 1.0, "Period of the recorder's /diagnostics status (s)", (0.05, 60.0)),
    Param("drain_on_exit_s", 3.0, "On SIGINT/SIGTERM keep recording queued messages until none arrives for 0.5 s, "
          "for at most this long (s)", (0.0, 600.0)),
]


def message_class(msgtype: str) -> Any:
    """'sensor_msgs/msg/Imu' -> the generated Python class; ValueError naming the type otherwise."""
    try:
        pkg, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        raise ValueError(f"message type '{msgtype}' is not importable in this environment") from None


def subscription_qos(offered: list[Any], depth: int) -> Any:
    """QoS that matches every offered profile (the rule of rosbag2's recorder)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    reliable = bool(offered) and all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    transient = bool(offered) and all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


def checked_bag_dir(output_dir: str, bag_name: str) -> Path:
    """``output_dir/bag_name``; ValueError naming ``bag_name`` unless it is one plain directory name."""
    name = bag_name or datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
    if (name in (".", "..") or "/" in name or "\\" in name or "\0" in name or Path(name).is_absolute()
            or Path(name).name != name):
        raise ValueError(f"parameter bag_name {bag_name!r} must be a single directory name (no path separator, "
                         f"no '..', not absolute): the bag is always created inside output_dir {output_dir!r}")
    return Path(output_dir) / name


def open_writer(bag_dir: Path, p: dict[str, Any]) -> Any:
    """comfort_nodes.io.mcap_writer.BagWriter for ``bag_dir`` with the split and compression options."""
    from comfort_nodes.io.mcap_writer import BagWriter

    return BagWriter(bag_dir, max_bagfile_size_bytes=int(p["max_bag_size_bytes"]),
                     max_bagfile_duration_s=float(p["max_bag_duration_s"]), compression=p["compression"])


class Recorder:
    """Subscriptions and the bag writer."""

    def __init__(self, node: Any, p: dict[str, Any]) -> None:
        self.node = node
        self.p = p
        self.log = node.get_logger()
        self.bag_dir = checked_bag_dir(p["output_dir"], p["bag_name"])
        if self.bag_dir.exists():
            raise FileExistsError(f"{self.bag_dir}: bag directory exists already")
        self.bag_dir.parent.mkdir(parents=True, exist_ok=True)
        self.writer = open_writer(self.bag_dir, p)
        self.subs: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        #: monotonic time each topic was subscribed, until its first message is logged (DDS matching can
        #: take seconds, e.g. while participants of killed processes are still in the publisher's database)
        self.subscribed_at: dict[str, float] = {}
        self.excludes = [re.compile(f"^{x}$") for x in p["exclude_topics"]]
        self.closed = False
        #: the writer's error that stopped the recording (disk full, I/O error), reported once
        self.failure: str | None = None
        self.diag_pub: Any = None
        #: freed C heap back to the OS every 30 s (track_sim.nodes.heap)
        self.trimmer = HeapTrimmer(30.0)
        #: largest number of messages one callback took from a reader queue in this diagnostics period, and
        #: in every period so far that logged no split (the backlog DDS held: a stalled callback shows here)
        self.max_batch = 0
        self.max_batch_steady = 0
        self._splits_logged = 0
        self.log.info(f"recording into {self.bag_dir}")
        self.discover()
        node.create_timer(p["discovery_period_s"], self.discover)
        from diagnostic_msgs.msg import DiagnosticArray

        self.diag_pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        node.create_timer(p["diagnostics_period_s"], self.publish_diagnostics)

    def wanted(self, topic: str) -> bool:
        if self.p["topics"]:
            return topic in self.p["topics"]
        return not any(x.match(topic) for x in self.excludes)

    def discover(self) -> None:
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.subs or not self.wanted(topic) or not types:
                continue
            infos = [i for i in self.node.get_publishers_info_by_topic(topic) if i.node_name != NODE_NAME]
            if not infos:
                continue  # no publisher yet: its offered QoS is unknown, retry at the next discovery
            msgtype = types[0]
            try:
                cls = message_class(msgtype)
            except ValueError as exc:
                self.log.warning(f"{topic}: {exc}; not recorded")
                self.subs[topic] = None
                continue
            offered = [i.qos_profile for i in infos]
            from comfort_nodes.io.metadata import qos_profiles_yaml

            self.writer.add_topic(topic, msgtype, qos_profiles_yaml(offered))
            self.counts[topic] = 0
            self.subscribed_at[topic] = time.monotonic()
            holder: dict[str, Any] = {}

            def callback(raw: bytes, info: dict[str, Any], topic: str = topic, cls: Any = cls,
                         holder: dict[str, Any] = holder) -> None:
                self.on_message(topic, cls, holder["sub"], raw, info)

            holder["sub"] = self.node.create_subscription(
                cls, topic, callback, subscription_qos(offered, self.p["qos_depth"]), raw=True)
            self.subs[topic] = holder["sub"]
            self.log.info(f"recording {topic} [{msgtype}]")

    def on_message(self, topic: str, cls: Any, sub: Any, raw: bytes, info: dict[str, Any]) -> None:
        if self.closed or self.failure is not None:
            return
        from comfort_nodes.io.mcap_writer import BagWriteError

        try:
            self._write(topic, raw, info)
            since = self.subscribed_at.pop(topic, None)  # present until the topic's first message
            if since is not None:
                self.log.info(f"first message on {topic} {time.monotonic() - since:.3f} s after subscribing")
            n = 1
            with sub.handle:  # drain everything already queued for this topic
                while True:
                    taken = sub.handle.take_message(cls, True)
                    if taken is None:
                        break
                    self._write(topic, taken[0], taken[1])
                    n += 1
            if n > self.max_batch:
                self.max_batch = n
        except BagWriteError as exc:
            self.fail(str(exc))

    def check_writer(self) -> None:
        """A failure found by the writer's flush thread (between messages) stops the recording too."""
        err = getattr(self.writer, "error", None)
        if err is not None and self.failure is None:
            self.fail(str(err))

    def fail(self, message: str) -> None:
        """Stop recording after a write failure: log the writer's message once, ERROR on /diagnostics."""
        if self.failure is not None:
            return
        self.failure = message
        self.log.error(f"recording stopped: {message}")
        self.publish_diagnostics()

    def _write(self, topic: str, raw: bytes, info: dict[str, Any]) -> None:
        rx = int(info.get("received_timestamp") or time.time_ns())
        src = int(info.get("source_timestamp") or rx)
        self.writer.write(topic, raw, rx, src)
        self.counts[topic] += 1

    def publish_diagnostics(self) -> None:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        self.trimmer.maybe_trim()
        splits = getattr(self.writer, "rollover_count", 0)
        if splits != self._splits_logged:
            self._splits_logged = splits
            self.log.info(f"split: file {splits} started; the previous file finished in "
                          f"{1e3 * self.writer.last_rollover_s:.1f} ms; largest queue batch in this period "
                          f"{self.max_batch} messages (periods without a split: {self.max_batch_steady})")
        else:
            self.max_batch_steady = max(self.max_batch_steady, self.max_batch)
        self.max_batch = 0
        if self.failure is None:
            self.check_writer()  # may call back here with the failure set
            if self.failure is not None:
                return
        if self.diag_pub is None:
            return
        arr = DiagnosticArray()
        arr.header.stamp = self.node.get_clock().now().to_msg()
        st = DiagnosticStatus(name=f"{NODE_NAME}: {self.bag_dir}", hardware_id=str(self.bag_dir),
                              level=DiagnosticStatus.OK, message=f"{sum(self.counts.values())} messages")
        if self.failure is not None:
            st.level = DiagnosticStatus.ERROR
            st.message = f"recording stopped: {self.failure}"
        st.values = [KeyValue(key=t, value=str(c)) for t, c in sorted(self.counts.items())]
        arr.status.append(st)
        self.diag_pub.publish(arr)

    def close(self) -> None:
        """Finish the bag; after a write failure the writer has already left it readable."""
        from comfort_nodes.io.mcap_writer import BagWriteError

        if not self.closed:
            self.closed = True
            try:
                self.writer.close()
            except BagWriteError as exc:
                self.fail(str(exc))
            if self.failure is None:
                self.log.info(f"closed {self.bag_dir}: {sum(self.counts.values())} messages")


def run(argv: list[str]) -> int:
    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    apply_localhost_defaults()
    rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(NODE_NAME)
    stop = {"now": False}

    def _stop(*_: Any) -> None:
        stop["now"] = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    try:
        rec = Recorder(node, declare(node, PARAMS))
    except (ValueError, OSError, ParameterException) as exc:  # one line, no traceback
        node.get_logger().error(str(exc))
        node.destroy_node()
        rclpy.try_shutdown()
        return EXIT_BAD_PARAMETER
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop["now"] and rec.failure is None:
            executor.spin_once(timeout_sec=0.1)
        # finish what DDS already holds: stop once nothing arrived for 0.5 s, at most drain_on_exit_s
        deadline = time.monotonic() + rec.p["drain_on_exit_s"]
        last, quiet_since = sum(rec.counts.values()), time.monotonic()
        while rec.failure is None and time.monotonic() < deadline and time.monotonic() - quiet_since < 0.5:
            executor.spin_once(timeout_sec=0.05)
            now_count = sum(rec.counts.values())
            if now_count != last:
                last, quiet_since = now_count, time.monotonic()
    finally:
        rec.close()
        if rec.failure is not None:
            for _ in range(3):  # let the ERROR status reach /diagnostics subscribers
                rec.publish_diagnostics()
                executor.spin_once(timeout_sec=0.05)
        node.destroy_node()
        rclpy.try_shutdown()
    return EXIT_WRITE_FAILED if rec.failure is not None else 0


def main(argv: list[str] | None = None) -> int:
    """Entry point (``ros2 run comfort_nodes recorder_node --ros-args -p bag_name:=run1``)."""
    return run(node_argv(argv, "Recorder node: serialized messages (no decode) into a rosbag2 MCAP bag under bags/. "
        "SIGINT/SIGTERM close the bag cleanly.", PARAMS))


if __name__ == "__main__":
    sys.exit(main())
