"""Synthetic rosbag2 bags for tests and benchmarks (written by rosbags or by the ``mcap`` library).

Signals: gravity on z plus band-limited random vibration and a few sines per axis, at ``fs_hz``,
with header stamps on an exact grid. Messages are serialised in bulk with numpy (same CDR layout
as :mod:`comfort_nodes.io.imu_cdr`), so an hour at 3 x 200 Hz is written in seconds.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from comfort_nodes.io.imu_cdr import IMU_MSGTYPE, ODOMETRY_MSGTYPE

QOS_SENSOR = ("- history: 1\n  depth: 5\n  reliability: 2\n  durability: 2\n  deadline:\n    sec: 0\n    nsec: 0\n"
              "  lifespan:\n    sec: 0\n    nsec: 0\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 0\n"
              "    nsec: 0\n  avoid_ros_namespace_conventions: false\n")


@dataclass
class ImuSeries:
    """One IMU topic: header stamps (ns), acceleration (n, 3) in the sensor frame, frame id."""

    topic: str
    frame_id: str
    t_ns: npt.NDArray[np.int64]
    acc: npt.NDArray[np.float64]


def synth_signal(duration_s: float, fs_hz: float = 200.0, seed: int = 0, t0_ns: int = 1_700_000_000_000_000_000,
                 gravity: float = 9.80665) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.float64]]:
    """Header stamps and a (n, 3) car-body-like acceleration with gravity on z."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs_hz))
    k = np.arange(n)
    t_ns = t0_ns + (k * (1e9 / fs_hz)).round().astype(np.int64)
    ts = k / fs_hz
    acc = 0.04 * rng.standard_normal((n, 3))
    for ax, (f, a) in enumerate([(1.3, 0.08), (0.9, 0.12), (1.6, 0.2)]):
        acc[:, ax] += a * np.sin(2 * np.pi * (f + 0.05 * seed) * ts + seed)
        acc[:, ax] += 0.05 * np.sin(2 * np.pi * 8.0 * ts + ax)
    acc[:, 2] += gravity
    return t_ns, acc


def serialize_imu(t_ns: npt.NDArray[np.int64], acc: npt.NDArray[np.float64], frame_id: str) -> list[bytes]:
    """CDR little-endian ``sensor_msgs/Imu`` for each sample (orientation identity, covariances 0)."""
    n = t_ns.shape[0]
    fid = frame_id.encode() + b"\0"
    head = 4 + 12 + len(fid)
    off = 4 + ((12 + len(fid) + 7) // 8) * 8
    size = off + 296
    buf = np.zeros((n, size), np.uint8)
    buf[:, 1] = 1
    buf[:, 4:8] = (t_ns // 1_000_000_000).astype("<i4").view(np.uint8).reshape(n, 4)
    buf[:, 8:12] = (t_ns % 1_000_000_000).astype("<u4").view(np.uint8).reshape(n, 4)
    buf[:, 12:16] = np.frombuffer(np.array([len(fid)], "<u4").tobytes(), np.uint8)
    buf[:, 16:head] = np.frombuffer(fid, np.uint8)
    tail = np.zeros((n, 37), "<f8")
    tail[:, 3] = 1.0
    tail[:, 25:28] = acc
    buf[:, off:] = tail.view(np.uint8).reshape(n, 296)
    raw = buf.tobytes()
    return [raw[i * size : (i + 1) * size] for i in range(n)]


@functools.lru_cache(maxsize=1)
def _typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def serialize_odom(t_ns: npt.NDArray[np.int64], chainage_m: npt.NDArray[np.float64],
                   speed_mps: npt.NDArray[np.float64]) -> list[bytes]:
    """CDR ``nav_msgs/Odometry`` with frame ``map`` / child ``base_link`` (project convention)."""
    ts = _typestore()
    T = ts.types
    out = []
    z36 = np.zeros(36)
    for t, c, v in zip(t_ns.tolist(), chainage_m.tolist(), speed_mps.tolist(), strict=True):
        m = T["nav_msgs/msg/Odometry"](
            header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9), frame_id="map"),
            child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=c, y=0.0, z=0.0),
                                                 orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
                covariance=z36),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=v, y=0.0, z=0.0),
                                                   angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)),
                covariance=z36))
        out.append(bytes(ts.serialize_cdr(m, ODOMETRY_MSGTYPE)))
    return out


def _interleave(streams: Sequence[tuple[str, str, npt.NDArray[np.int64], list[bytes]]]) -> Iterator[tuple[str, str, int, bytes]]:
    """(topic, msgtype, log_time, data) merged in receive order. Log time (receive time) is the header
    stamp made non-decreasing in publication order, so a bag with backwards stamps keeps them."""
    if not streams:
        return
    tt = np.concatenate([np.maximum.accumulate(s[2]) for s in streams])
    which = np.concatenate([np.full(s[2].shape[0], i) for i, s in enumerate(streams)])
    idx = np.concatenate([np.arange(s[2].shape[0]) for s in streams])
    order = np.lexsort((idx, which, tt))
    for j in order.tolist():
        s = streams[int(which[j])]
        yield s[0], s[1], int(tt[j]), s[3][int(idx[j])]


def write_bag(path: str | os.PathLike[str], imus: Sequence[ImuSeries], odom: tuple[npt.NDArray[np.int64], npt.NDArray[np.float64], npt.NDArray[np.float64]] | None = None,
              storage: str = "mcap", writer: str = "rosbags", extra_topics: bool = True,
              chunk_size: int = 4 << 20, compression: str = "zstd") -> Path:
    """Write a bag directory at ``path`` (must not exist).

    ``writer="rosbags"``: ``rosbags.rosbag2.Writer`` (mcap or sqlite3 storage, metadata.yaml);
    ``writer="mcap"``: the ``mcap`` library with the ros2 profile, zstd chunks (or ``compression``
    "lz4" / "none") and CRCs (the layout ``ros2 bag record`` writes), plus a metadata.yaml; ``writer="project"``: the project's recorder
    writer :class:`comfort_nodes.io.mcap_writer.BagWriter`.
    """
    ts = _typestore()
    p = Path(path)
    streams: list[tuple[str, str, npt.NDArray[np.int64], list[bytes]]] = [
        (s.topic, IMU_MSGTYPE, s.t_ns, serialize_imu(s.t_ns, s.acc, s.frame_id)) for s in imus]
    if odom is not None:
        streams.append(("/train/odom", ODOMETRY_MSGTYPE, odom[0], serialize_odom(*odom)))
    if extra_topics and imus:
        t = imus[0].t_ns[:: max(1, imus[0].t_ns.size // 50)]
        strs = [bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data=f"note {i}"), "std_msgs/msg/String"))
                for i in range(t.size)]
        streams.append(("/operator/notes", "std_msgs/msg/String", t, strs))
    if writer == "rosbags":
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

        plug = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
        w = Writer(p, version=9, storage_plugin=plug)
        if storage == "mcap":
            w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        w.open()
        conns = {s[0]: w.add_connection(s[0], s[1], typestore=ts) for s in streams}
        for topic, _typ, t_i, data in _interleave(streams):
            w.write(conns[topic], t_i, data)
        w.close()
        return p
    if writer == "project":  # the project's crash-safe recorder writer (zstd chunks every 0.5 s of message time)
        from comfort_nodes.io.mcap_writer import BagWriter

        bw = BagWriter(p, flush_thread=False)
        for topic, typ, *_ in streams:
            bw.add_topic(topic, typ, QOS_SENSOR)
        for topic, _typ, t_i, data in _interleave(streams):
            bw.write(topic, data, t_i, t_i)
        bw.close()
        return p
    from mcap.writer import CompressionType
    from mcap.writer import Writer as McapWriter

    p.mkdir(parents=True)
    fname = f"{p.name}_0.mcap"
    counts: dict[str, int] = {}
    with (p / fname).open("wb") as f:
        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
        mw = McapWriter(f, chunk_size=chunk_size, compression=comp, enable_crcs=True)
        mw.start(profile="ros2", library="comfort_nodes.testbags")
        chans = {}
        for topic, typ, *_ in streams:
            sid = mw.register_schema(name=typ, encoding="ros2msg", data=ts.generate_msgdef(typ)[0].encode())
            chans[topic] = mw.register_channel(topic=topic, message_encoding="cdr", schema_id=sid,
                                               metadata={"offered_qos_profiles": QOS_SENSOR})
        for seq, (topic, _typ, t_i, data) in enumerate(_interleave(streams)):
            mw.add_message(chans[topic], log_time=t_i, data=data, publish_time=t_i, sequence=seq)
            counts[topic] = counts.get(topic, 0) + 1
        mw.finish()
    _write_metadata(p, fname, streams, counts)
    return p


def _write_metadata(p: Path, fname: str, streams: Sequence[tuple[str, str, npt.NDArray[np.int64], list[bytes]]],
                    counts: dict[str, int]) -> None:
    import yaml

    t0 = min(int(s[2][0]) for s in streams if s[2].size)
    t1 = max(int(s[2][-1]) for s in streams if s[2].size)
    meta = {"rosbag2_bagfile_information": {
        "version": 9, "storage_identifier": "mcap", "relative_file_paths": [fname],
        "duration": {"nanoseconds": t1 - t0}, "starting_time": {"nanoseconds_since_epoch": t0},
        "message_count": sum(counts.values()),
        "topics_with_message_count": [
            {"topic_metadata": {"name": s[0], "type": s[1], "serialization_format": "cdr",
                                "offered_qos_profiles": QOS_SENSOR, "type_description_hash": ""},
             "message_count": counts.get(s[0], 0)} for s in streams],
        "compression_format": "", "compression_mode": "", "custom_data": {}, "ros_distro": "jazzy",
        "files": [{"path": fname, "starting_time": {"nanoseconds_since_epoch": t0},
                   "duration": {"nanoseconds": t1 - t0}, "message_count": sum(counts.values())}],
    }}
    (p / "metadata.yaml").write_text(yaml.safe_dump(meta, sort_keys=False))


def standard_bag(path: str | os.PathLike[str], duration_s: float = 60.0, fs_hz: float = 200.0,
                 positions: Sequence[str] = ("front_bogie", "centre", "rear_bogie"), writer: str = "mcap",
                 storage: str = "mcap", speed_mps: float = 40.0, odom_hz: float = 10.0,
                 seed: int = 0, extra_topics: bool = True, chunk_size: int = 4 << 20, compression: str = "zstd") -> Path:
    """A bag with ``/imu/<position>`` topics (frame ``imu_<position>``) and ``/train/odom``
    (``chunk_size`` and ``compression``: the mcap writer's, see :func:`write_bag`)."""
    imus = []
    for i, pos in enumerate(positions):
        t, a = synth_signal(duration_s, fs_hz, seed=seed + i)
        imus.append(ImuSeries(f"/imu/{pos}", f"imu_{pos}", t, a))
    t0 = int(imus[0].t_ns[0]) if imus else 1_700_000_000_000_000_000
    n_o = int(duration_s * odom_hz)
    ot = t0 + (np.arange(n_o) * (1e9 / odom_hz)).round().astype(np.int64)
    odom = (ot, speed_mps * (ot - t0) / 1e9, np.full(n_o, speed_mps)) if odom_hz > 0 else None
    return write_bag(path, imus, odom, storage=storage, writer=writer, extra_topics=extra_topics, chunk_size=chunk_size,
                     compression=compression)
