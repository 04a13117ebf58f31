"""Bag reading and CDR decoding checked against rosbags (an independent reader and deserialiser)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from comfort_nodes.analysis import testbags as tb
from comfort_nodes.io.bag_reader import ImuBatch, open_bag
from comfort_nodes.io.imu_cdr import (
    ALL_FIELDS,
    decode_imu_messages,
    decode_imu_rosbags,
    decode_odometry_buffer,
)

TS = get_typestore(Stores.ROS2_JAZZY)
T = TS.types


def _random_imu(rng: np.random.Generator, n: int) -> list[bytes]:
    out = []
    for i in range(n):
        r = rng.standard_normal(37) * 10.0 ** rng.integers(-3, 4)
        frame = "".join(chr(c) for c in rng.integers(97, 123, int(rng.integers(0, 23))))
        m = T["sensor_msgs/msg/Imu"](
            header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                sec=int(rng.integers(0, 2**31)), nanosec=int(rng.integers(0, 10**9))), frame_id=frame),
            orientation=T["geometry_msgs/msg/Quaternion"](x=r[0], y=r[1], z=r[2], w=r[3]),
            orientation_covariance=r[4:13], angular_velocity=T["geometry_msgs/msg/Vector3"](x=r[13], y=r[14], z=r[15]),
            angular_velocity_covariance=r[16:25],
            linear_acceleration=T["geometry_msgs/msg/Vector3"](x=r[25], y=r[26], z=r[27]),
            linear_acceleration_covariance=r[28:37])
        out.append(bytes(TS.serialize_cdr(m, "sensor_msgs/msg/Imu", little_endian=bool(i % 3))))
    return out


def test_imu_decode_equals_rosbags_random_messages() -> None:
    """Every field of 400 random messages (frame_id lengths 0-22, both byte orders) equals rosbags'."""
    rng = np.random.default_rng(7)
    datas = _random_imu(rng, 400)
    fast = decode_imu_messages(datas, ALL_FIELDS)
    ref = decode_imu_rosbags(datas)
    assert len(fast) == 400 and fast.bad_index.size == 0
    for f in ("t_ns", *ALL_FIELDS):
        np.testing.assert_array_equal(getattr(fast, f), getattr(ref, f), err_msg=f)


def test_imu_decode_rejects_malformed_messages() -> None:
    rng = np.random.default_rng(8)
    datas = _random_imu(rng, 6)
    bad = [datas[0][:40], b"\x00\x07\x00\x00" + datas[1][4:], b"", datas[2][:-1]]
    res = decode_imu_messages([*bad, datas[3]])
    assert res.bad_index.tolist() == [0, 1, 2, 3]
    np.testing.assert_array_equal(res.linear_acceleration, decode_imu_rosbags([datas[3]]).linear_acceleration)


def test_odometry_decode_equals_rosbags() -> None:
    rng = np.random.default_rng(9)
    datas = []
    ref = []
    for i in range(60):
        c, v = rng.uniform(0, 1e5), rng.uniform(0, 90)
        t = int(rng.integers(0, 2**31 - 1)) * 10**9 + int(rng.integers(0, 10**9))
        msg = tb.serialize_odom(np.array([t]), np.array([c]), np.array([v]))[0]
        if i % 2:  # other frame ids and byte order through rosbags
            m = TS.deserialize_cdr(msg, "nav_msgs/msg/Odometry")
            m.header.frame_id = "x" * int(rng.integers(0, 9))
            m.child_frame_id = "y" * int(rng.integers(0, 9))
            msg = bytes(TS.serialize_cdr(m, "nav_msgs/msg/Odometry", little_endian=bool(i % 4 == 1)))
        datas.append(msg)
        m = TS.deserialize_cdr(msg, "nav_msgs/msg/Odometry")
        ref.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m.pose.pose.position.x, m.twist.twist.linear.x))
    lens = np.array([len(d) for d in datas])
    offs = np.concatenate([[0], np.cumsum(lens)[:-1]])
    od = decode_odometry_buffer(b"".join(datas), offs, lens)
    assert od.bad_index.size == 0
    np.testing.assert_array_equal(od.t_ns, [r[0] for r in ref])
    np.testing.assert_array_equal(od.chainage_m, [r[1] for r in ref])
    np.testing.assert_array_equal(od.speed_mps, [r[2] for r in ref])


@pytest.mark.parametrize(("writer", "storage"), [("rosbags", "mcap"), ("rosbags", "sqlite3"), ("mcap", "mcap")])
def test_reader_matches_rosbags_reader(tmp_path: Path, writer: str, storage: str) -> None:
    """Every message (topic, log time, bytes) equals what rosbags' AnyReader returns; IMU arrays equal
    rosbags' deserialisation."""
    bag = tb.standard_bag(tmp_path / "bag", duration_s=12, writer=writer, storage=storage)
    ours = [(m.topic, m.log_time_ns, m.data) for m in open_bag(bag).messages()]
    with AnyReader([bag], default_typestore=TS) as r:
        theirs = [(c.topic, t, bytes(d)) for c, t, d in r.messages()]
    assert sorted(ours) == sorted(theirs) and len(ours) == 3 * 2400 + 120 + 50
    src = open_bag(bag)
    topics = {t.name: (t.msgtype, t.message_count) for t in src.topics}
    assert topics["/imu/centre"] == ("sensor_msgs/msg/Imu", 2400)
    assert topics["/train/odom"] == ("nav_msgs/msg/Odometry", 120)
    arr = src.imu_arrays("/imu/centre")
    ref = decode_imu_rosbags([d for tp, _, d in sorted(theirs) if tp == "/imu/centre"])
    order = np.argsort(ref.t_ns)
    np.testing.assert_array_equal(arr.t_ns, ref.t_ns[order])
    np.testing.assert_array_equal(arr.linear_acceleration, ref.linear_acceleration[order])
    assert arr.frame_ids == ("imu_centre",)
    assert not src.issues


def test_bare_mcap_and_missing_metadata(tmp_path: Path) -> None:
    bag = tb.standard_bag(tmp_path / "bag", duration_s=6, writer="mcap")
    (bag / "metadata.yaml").unlink()
    a = open_bag(bag)
    b = open_bag(bag / "bag_0.mcap")
    assert [t.name for t in a.topics] == [t.name for t in b.topics]
    na = sum(len(x.imu) for x in a.iter_batches() if isinstance(x, ImuBatch))
    assert na == 3 * 1200 and not a.issues


def test_project_writer_bags_are_read(tmp_path: Path) -> None:
    """Bags of the project's own recorder writer (H5's BagWriter) read back like any other."""
    try:
        from comfort_nodes.io.mcap_writer import BagWriter
    except ImportError:
        pytest.skip("comfort_nodes.io.mcap_writer not available")
    import inspect

    t, acc = tb.synth_signal(3.0, 200.0)
    datas = tb.serialize_imu(t, acc, "imu_centre")
    try:
        w = BagWriter(tmp_path / "rec")
        params = inspect.signature(w.write).parameters
        add = getattr(w, "add_topic", None)
        if add is None:
            pytest.skip("BagWriter has no add_topic()")
        add("/imu/centre", "sensor_msgs/msg/Imu")
        for ti, d in zip(t.tolist(), datas, strict=True):
            if "publish_time_ns" in params:
                w.write("/imu/centre", d, ti, publish_time_ns=ti)
            else:
                w.write("/imu/centre", d, ti)
        w.close()
    except TypeError as exc:
        pytest.skip(f"BagWriter API differs from the one assumed here: {exc}")
    arr = open_bag(tmp_path / "rec").imu_arrays("/imu/centre")
    np.testing.assert_array_equal(arr.t_ns, t)
    np.testing.assert_array_equal(arr.linear_acceleration, acc)


def test_split_bag_reads_every_file(tmp_path: Path) -> None:
    """A bag split into several .mcap files by the recorder reads back whole and in order."""
    bw = pytest.importorskip("comfort_nodes.io.mcap_writer")
    t, acc = tb.synth_signal(12.0, 200.0)
    w = bw.BagWriter(tmp_path / "split", max_bagfile_duration_s=5.0, flush_thread=False)
    w.add_topic("/imu/centre", "sensor_msgs/msg/Imu")
    for ti, d in zip(t.tolist(), tb.serialize_imu(t, acc, "imu_centre"), strict=True):
        w.write("/imu/centre", d, ti, ti)
    w.close()
    src = open_bag(tmp_path / "split")
    assert len(src.files) >= 3
    arr = src.imu_arrays("/imu/centre")
    np.testing.assert_array_equal(arr.t_ns, t)
    np.testing.assert_array_equal(arr.linear_acceleration, acc)
    assert [t.message_count for t in src.topics] == [2400]


def test_find_bags_expands_folders(tmp_path: Path) -> None:
    from comfort_nodes.io.bag_reader import find_bags

    a = tb.standard_bag(tmp_path / "fleet" / "unit1" / "a", duration_s=2, writer="mcap", extra_topics=False)
    killed = tb.standard_bag(tmp_path / "fleet" / "unit2" / "k", duration_s=2, writer="mcap", extra_topics=False)
    (killed / "metadata.yaml").unlink()
    bare = tmp_path / "fleet" / "loose.mcap"
    bare.write_bytes((a / "a_0.mcap").read_bytes())
    assert find_bags([tmp_path / "fleet"]) == [bare, a, killed]
    assert find_bags([killed]) == [killed] and find_bags([bare]) == [bare]


def _raw_mcap(path: Path, topics: dict[str, list[bytes]], msgtype: str = "sensor_msgs/msg/Imu") -> Path:
    """A bare MCAP file (mcap's own writer, 4 kB chunks) with the given serialized messages, 5 ms apart."""
    from mcap.writer import Writer

    with path.open("wb") as f:
        w = Writer(f, chunk_size=4096)
        w.start()
        sid = w.register_schema(msgtype, "ros2msg", b"")
        for topic, datas in topics.items():
            cid = w.register_channel(topic, "cdr", sid)
            for i, d in enumerate(datas):
                w.add_message(cid, log_time=i * 5_000_000, data=d, publish_time=i * 5_000_000)
        w.finish()
    return path


def test_scanned_imu_equals_rosbags_any_byte_order_and_frame(tmp_path: Path) -> None:
    """The record scan's IMU decode (little-endian messages, record_kernels.scan_records) and its
    fallback (a big-endian message in the batch) both give rosbags' stamps, accelerations and frame ids."""
    rng = np.random.default_rng(11)
    mixed = _random_imu(rng, 300)  # both byte orders, frame_id lengths 0-22
    le = [d for d in _random_imu(rng, 600) if d[1] == 1][:300]  # little-endian only, lengths 0-22
    bag = _raw_mcap(tmp_path / "x.mcap", {"/imu/mixed": mixed, "/imu/le": le})
    src = open_bag(bag)
    for topic, datas in (("/imu/mixed", mixed), ("/imu/le", le)):
        arr = src.imu_arrays(topic)
        ref = decode_imu_rosbags(datas)
        np.testing.assert_array_equal(arr.t_ns, ref.t_ns, err_msg=topic)
        np.testing.assert_array_equal(arr.linear_acceleration, ref.linear_acceleration, err_msg=topic)
        assert set(arr.frame_ids) <= {TS.deserialize_cdr(d, "sensor_msgs/msg/Imu").header.frame_id for d in datas}
    assert not src.issues


def test_scanned_odometry_equals_rosbags(tmp_path: Path) -> None:
    """Odometry decoded by the record scan (little-endian, any frame ids) and by its fallback (a
    big-endian message in the batch) equals rosbags' stamp, pose.position.x and twist.linear.x."""
    rng = np.random.default_rng(12)

    def odom(i: int, big: bool) -> bytes:
        t = int(rng.integers(0, 2**31 - 1)) * 10**9 + int(rng.integers(0, 10**9))
        m = TS.deserialize_cdr(tb.serialize_odom(np.array([t]), np.array([rng.uniform(0, 1e5)]),
                                                 np.array([rng.uniform(0, 90)]))[0], "nav_msgs/msg/Odometry")
        m.header.frame_id = "x" * int(rng.integers(0, 9))
        m.child_frame_id = "y" * int(rng.integers(0, 9))
        return bytes(TS.serialize_cdr(m, "nav_msgs/msg/Odometry", little_endian=not big))

    topics = {"/odom/le": [odom(i, False) for i in range(200)], "/odom/mixed": [odom(i, i % 5 == 0) for i in range(200)]}
    got: dict[str, list] = {}
    src = open_bag(_raw_mcap(tmp_path / "o.mcap", topics, "nav_msgs/msg/Odometry"))
    for item in src.iter_batches():
        if isinstance(item, tuple):
            got.setdefault(item[0], []).append(item[1])
    for topic, datas in topics.items():
        ms = [TS.deserialize_cdr(d, "nav_msgs/msg/Odometry") for d in datas]
        t = np.concatenate([o.t_ns for o in got[topic]])
        np.testing.assert_array_equal(t, [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in ms])
        np.testing.assert_array_equal(np.concatenate([o.chainage_m for o in got[topic]]), [m.pose.pose.position.x for m in ms])
        np.testing.assert_array_equal(np.concatenate([o.speed_mps for o in got[topic]]), [m.twist.twist.linear.x for m in ms])
    assert not src.issues
