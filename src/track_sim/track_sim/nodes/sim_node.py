"""Simulator node: publishes sensor_msgs/Imu per configured IMU plus speed and chainage.

Topics (see docs/notes/nodes.md):

* ``/imu/<position>`` ``sensor_msgs/Imu``, frame ``imu_<position>``, REP 145: accelerations
  include gravity, no orientation (``orientation_covariance[0] = -1``), acceleration and rate
  covariances set to the configured noise variances (0 = unknown); sensor-data QoS (best effort,
  keep last ``qos_depth``; the depth is large because samples are published in batches).
* ``/train/odom`` ``nav_msgs/Odometry`` once per batch: ``pose.pose.position.x`` = chainage (m),
  ``twist.twist.linear.x`` = speed (m/s), frame ``odom`` -> ``base_link`` (REP 105).
* ``/clock`` ``rosgraph_msgs/Clock`` (train time of the last sample of each batch) so that
  ``use_sim_time`` consumers follow when ``rate_factor`` != 1.

Header stamps are the simulation's train time (``t_ns`` of the scenario), so a run is
deterministic for a seed: the same stamps and values whatever the pacing.

Memory does not grow with ``duration_s``: ``simulate_chunks`` reads the route's irregularity tile by
tile (``track_sim.track.stream``, the same whole-route realisation) and streams the stamps, so a 24 h
scenario runs in the RSS of a 1 h one (docs/notes/track.md, "Streaming track for the simulator").
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

from track_sim.nodes.imu_msgs import encode_imu_batch, ns_to_stamp
from track_sim.nodes.params import Param, declare, node_argv
from track_sim.rosenv import apply_localhost_defaults

NODE_NAME = "sim_node"

PARAMS = [
    Param("scenario", "", "Scenario YAML file (track_sim.scenario); empty = the packaged default scenario"),
    Param("rate_factor", 1.0, "Train time per wall time: 1 = real time, 10 = ten times faster, 0 = as fast as possible",
          (0.0, 1000.0)),
    Param("chunk_s", 0.1, "Train time published per batch (s); one Odometry and one Clock per batch", (0.005, 10.0)),
    Param("duration_s", 0.0, "Override of the scenario duration (s of train time); 0 = the scenario's",
          (0.0, 31 * 86400.0)),
    Param("seed", -1, "Override of the scenario random seed; -1 = the scenario's", (-1, 2**31 - 1)),
    Param("publish_clock", True, "Publish /clock (train time) for use_sim_time consumers"),
    Param("publish_truth", False, "Publish the excitation truth on /train/excitation (std_msgs/String JSON) when "
          "the scenario provides it"),
    Param("qos_depth", 2000, "History depth of the IMU publishers (messages)", (1, 100000)),
    Param("reliable", False, "Offer RELIABLE instead of BEST_EFFORT on the IMU topics"),
    Param("wait_for_subscribers", 0, "Before publishing, wait until every IMU topic has this many subscriptions",
          (0, 100)),
    Param("wait_timeout_s", 20.0, "Longest wait for subscribers (s) before publishing anyway", (0.0, 3600.0)),
    Param("accel_variance_m2ps4", 0.0, "Diagonal of linear_acceleration_covariance ((m/s^2)^2); 0 = unknown",
          (0.0, 100.0)),
    Param("gyro_variance_rad2ps2", 0.0, "Diagonal of angular_velocity_covariance ((rad/s)^2); 0 = unknown",
          (0.0, 100.0)),
    Param("linger_s", 1.0, "Wall time to keep the node alive after the last batch so subscribers drain (s)",
          (0.0, 60.0)),
]



# ----------------------------------------------------------------------------- signal source


def _get(obj: Any, name: str, default: Any = None) -> Any:
    if isinstance(obj, dict):
        return obj.get(name, default)
    return getattr(obj, name, default)


def open_source(scenario_path: str, chunk_s: float, duration_s: float, seed: int) -> tuple[str, Iterator[Any]]:
    """(description, iterator of chunks) of ``track_sim.scenario.simulate_chunks``.

    ``scenario_path`` empty: the packaged default scenario (``track_sim/scenarios/default.yaml``).
    """
    from track_sim.scenario import Scenario, simulate_chunks

    path = scenario_path or _default_scenario_file()
    scen = Scenario.from_yaml(path)
    if duration_s > 0:
        scen = scen.replace(duration_s=duration_s)
    if seed >= 0:
        scen = scen.replace(seed=seed)
    return f"track_sim scenario {path}", iter(simulate_chunks(scen, chunk_s))


def _default_scenario_file() -> str:
    from importlib.resources import files

    return str(files("track_sim") / "scenarios" / "default.yaml")


def chunk_arrays(chunk: Any) -> tuple[np.ndarray, dict[str, tuple[np.ndarray, np.ndarray | None]], np.ndarray, np.ndarray]:
    """(t_ns, {position: (acc (n,3), gyro (n,3) or None)}, speed_mps (n,), chainage_m (n,)) of a chunk."""
    t_ns = np.asarray(_get(chunk, "t_ns"), dtype=np.int64)
    imu = _get(chunk, "imu", {}) or {}
    out: dict[str, tuple[np.ndarray, np.ndarray | None]] = {}
    for pos, sig in imu.items():
        if isinstance(sig, np.ndarray):
            out[pos] = (sig, None)
        else:
            gyro = _get(sig, "gyro_radps")
            out[pos] = (np.asarray(_get(sig, "acc_mps2")), None if gyro is None else np.asarray(gyro))
    n = len(t_ns)
    speed = np.broadcast_to(np.asarray(_get(chunk, "speed_mps", 0.0), dtype=float), (n,))
    chain = np.broadcast_to(np.asarray(_get(chunk, "chainage_m", 0.0), dtype=float), (n,))
    return t_ns, out, speed, chain


# ----------------------------------------------------------------------------- node


def run(argv: list[str]) -> int:
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import Imu
    from std_msgs.msg import String

    apply_localhost_defaults()
    rclpy.init(args=argv)
    node = rclpy.create_node(NODE_NAME)
    log = node.get_logger()
    try:
        p = declare(node, PARAMS)
    except rclpy.exceptions.ParameterException as exc:  # out of range / wrong type: one line, exit 2
        log.error(str(exc))
        node.destroy_node()
        rclpy.try_shutdown()
        return 2
    stop = {"now": False}

    def _stop(*_: Any) -> None:
        stop["now"] = True

    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)

    desc, chunks = open_source(p["scenario"], p["chunk_s"], p["duration_s"], p["seed"])
    log.info(f"simulating {desc} at rate factor {p['rate_factor']}")
    imu_qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=p["qos_depth"],
        reliability=ReliabilityPolicy.RELIABLE if p["reliable"] else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )
    odom_pub = node.create_publisher(Odometry, "/train/odom", 50)
    clock_pub = node.create_publisher(Clock, "/clock", 10) if p["publish_clock"] else None
    truth_pub = node.create_publisher(String, "/train/excitation", 10) if p["publish_truth"] else None
    imu_pubs: dict[str, Any] = {}
    acc_cov = np.eye(3).ravel() * p["accel_variance_m2ps4"]
    gyro_cov = np.eye(3).ravel() * p["gyro_variance_rad2ps2"]

    first = next(chunks, None)
    if first is None:
        log.error("the scenario produced no samples")
        return 1
    t_first, imu_first, _, _ = chunk_arrays(first)
    for pos in imu_first:
        imu_pubs[pos] = node.create_publisher(Imu, f"/imu/{pos}", imu_qos)

    if p["wait_for_subscribers"] > 0:
        deadline = time.monotonic() + p["wait_timeout_s"]
        while not stop["now"] and time.monotonic() < deadline:
            if all(pub.get_subscription_count() >= p["wait_for_subscribers"] for pub in imu_pubs.values()):
                break
            rclpy.spin_once(node, timeout_sec=0.05)
        time.sleep(0.3)  # let the matched endpoints finish their handshake

    wall0 = time.monotonic()
    sim0 = int(t_first[0])
    published = 0

    def _chunks() -> Iterator[Any]:
        yield first
        yield from chunks

    for chunk in _chunks():
        if stop["now"]:
            break
        t_ns, imu, speed, chain = chunk_arrays(chunk)
        if len(t_ns) == 0:
            continue
        if p["rate_factor"] > 0:  # pace: publish a batch once its first sample is due
            due = wall0 + (int(t_ns[0]) - sim0) / 1e9 / p["rate_factor"]
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.5:  # the solver fell behind (segment computation): resume pacing from
                wall0 -= delay  # now instead of bursting everything that is late
        if clock_pub is not None:
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = ns_to_stamp(int(t_ns[-1]))
            clock_pub.publish(msg)
        for pos, (acc, gyro) in imu.items():
            pub = imu_pubs.get(pos)
            if pub is None:
                pub = imu_pubs[pos] = node.create_publisher(Imu, f"/imu/{pos}", imu_qos)
            rows = encode_imu_batch(f"imu_{pos}", t_ns, acc, gyro, acc_cov, gyro_cov)
            for row in rows:
                pub.publish(row.tobytes())
            published += len(rows)
        odom = Odometry()
        odom.header.stamp.sec, odom.header.stamp.nanosec = ns_to_stamp(int(t_ns[0]))
        odom.header.frame_id = "odom"
        odom.child_frame_id = "base_link"
        odom.pose.pose.position.x = float(chain[0])
        odom.twist.twist.linear.x = float(speed[0])
        odom_pub.publish(odom)
        truth = _get(chunk, "excitation")
        if truth_pub is not None and truth is not None:
            import json

            truth_pub.publish(String(data=json.dumps({"t_ns": int(t_ns[0]), "excitation": _truth_record(truth)})))
        rclpy.spin_once(node, timeout_sec=0.0)
    log.info(f"published {published} IMU messages in {time.monotonic() - wall0:.2f} s")
    from rclpy.duration import Duration

    for pub in imu_pubs.values():  # reliable subscribers: wait until they hold every sample
        pub.wait_for_all_acked(Duration(seconds=10))
    end = time.monotonic() + p["linger_s"]
    while time.monotonic() < end and not stop["now"]:
        rclpy.spin_once(node, timeout_sec=0.05)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def _truth_record(truth: Any) -> Any:
    """The excitation truth as JSON-able data: the analyser's record normalisation when the comfort
    package is installed (as before), else plain dataclass fields (track_sim alone)."""
    try:
        from comfort_nodes.nodes.conversions import to_record  # optional: comfort_nodes depends on us
    except ImportError:
        from track_sim.nodes.imu_msgs import plain

        rec = plain(truth)
        return dict(rec, type=type(truth).__name__) if isinstance(rec, dict) else rec
    return to_record(truth)


def main(argv: list[str] | None = None) -> int:
    """Entry point (``ros2 run track_sim sim_node [--ros-args --params-file F -p rate_factor:=10]``)."""
    return run(node_argv(argv, "Simulator node: publishes sensor_msgs/Imu per configured IMU (/imu/<position>), "
        "/train/odom (nav_msgs/Odometry: pose.position.x = chainage m, twist.linear.x = speed m/s) and /clock.", PARAMS))


if __name__ == "__main__":
    sys.exit(main())
