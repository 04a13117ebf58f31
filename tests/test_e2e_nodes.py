"""End to end over real DDS (localhost only): simulator -> monitor + recorder, player -> monitor,
offline analysis of the same bag; and a recorder killed with SIGKILL leaves a recoverable bag.

Oracles: the simulator's known sample count (duration x rate per IMU), two independent bag readers
(rosbags and the mcap library) for the recorded messages and timestamps, and the identity of the
three result sets (live, replay, offline) to 1e-9.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DEPTH = 100_000
DURATION_S = 25.0
FS_HZ = 200.0


def _start(module: str, params: dict, env: dict[str, str], log: Path) -> subprocess.Popen:
    from comfort_nodes.launcher import _param_value

    cmd = [sys.executable, "-m", module, "--ros-args"]
    for k, v in params.items():
        cmd += ["-p", f"{k}:={_param_value(v)}"]
    fh = log.open("wb")
    return subprocess.Popen(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT)


def _stop(proc: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 20.0) -> int:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)
        raise


def _read_jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def test_live_replay_offline_identical(tmp_path: Path, ros_env: dict[str, str]) -> None:
    from comfort_nodes.analysis.offline import analyze_bag
    from comfort_nodes.cli.demo import compare

    mon = {"reliable": True, "qos_depth": DEPTH, "summary_period_s": 0.0, "drain_on_exit_s": 8.0}
    live = _start("comfort_nodes.nodes.monitor_node",
                  {**mon, "output_file": str(tmp_path / "live.jsonl"), "summary_file": str(tmp_path / "live.json")},
                  ros_env, tmp_path / "monitor_live.log")
    rec = _start("comfort_nodes.nodes.recorder_node",
                 {"output_dir": str(tmp_path), "bag_name": "run", "qos_depth": DEPTH, "drain_on_exit_s": 8.0,
                  "exclude_topics": ["/rosout", "/parameter_events", "/diagnostics", "/comfort/.*"]},
                 ros_env, tmp_path / "recorder.log")
    sim = _start("track_sim.nodes.sim_node",
                 {"duration_s": DURATION_S, "rate_factor": 5.0, "reliable": True, "qos_depth": DEPTH,
                  "wait_for_subscribers": 2, "wait_timeout_s": 120.0}, ros_env, tmp_path / "sim.log")
    try:
        assert sim.wait(150) == 0, (tmp_path / "sim.log").read_text()[-2000:]
        time.sleep(2.0)
    finally:
        for p in (live, rec, sim):
            _stop(p)
    bag = tmp_path / "run"
    assert (bag / "metadata.yaml").is_file(), (tmp_path / "recorder.log").read_text()[-2000:]
    summary = json.loads((tmp_path / "live.json").read_text())
    imu_topics = sorted(summary["health"])
    assert imu_topics, "the monitor saw no IMU topic"
    expected = int(DURATION_S * FS_HZ)
    for topic in imu_topics:
        h = summary["health"][topic]
        assert h["received"] == expected and h["lost"] == 0, (topic, h)

    # two independent readers: every IMU message, with both timestamps
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        counts_rb = {c.topic: 0 for c in reader.connections}
        for conn, _, _ in reader.messages():
            counts_rb[conn.topic] += 1
    counts_mc: dict[str, int] = {}
    for f in sorted(bag.glob("*.mcap")):
        with f.open("rb") as fh:
            for _, channel, message in make_reader(fh).iter_messages():
                counts_mc[channel.topic] = counts_mc.get(channel.topic, 0) + 1
                assert message.log_time > 0 and message.publish_time > 0
                # publish time = DDS source timestamp, log time = reception: same host clock
                assert message.publish_time <= message.log_time + 1_000_000
    for topic in imu_topics:
        assert counts_rb[topic] == counts_mc[topic] == expected, topic

    # replay into a second monitor
    replay = _start("comfort_nodes.nodes.monitor_node", {**mon, "output_file": str(tmp_path / "replay.jsonl")},
                    ros_env, tmp_path / "monitor_replay.log")
    player = _start("comfort_nodes.nodes.player_node",
                    {"bag": str(bag), "qos_depth": DEPTH, "wait_for_subscribers": 1, "wait_timeout_s": 120.0,
                     "topics": [*imu_topics, "/train/odom"]}, ros_env, tmp_path / "player.log")
    try:
        assert player.wait(120) == 0, (tmp_path / "player.log").read_text()[-2000:]
        time.sleep(2.0)
    finally:
        for p in (replay, player):
            _stop(p)

    res = analyze_bag(bag)
    offline = [*res.windows, *res.blocks, *res.events, *res.core_quality]
    live_recs = _read_jsonl(tmp_path / "live.jsonl")
    replay_recs = _read_jsonl(tmp_path / "replay.jsonl")
    n_windows = sum(1 for r in live_recs if r.get("type") == "ComfortWindow")
    assert n_windows >= len(imu_topics) * 15, n_windows
    for name, other in (("replay", replay_recs), ("offline", offline)):
        cmp = compare(live_recs, other, tol=1e-9)
        for cat, c in cmp.items():
            assert c["agree"], f"live vs {name}, {cat}: {c}"


def test_recorder_sigkill_leaves_a_recoverable_bag(tmp_path: Path, ros_env: dict[str, str]) -> None:
    from comfort_nodes.io.bag_reader import open_bag
    from comfort_nodes.io.recover import recover_bag

    rec = _start("comfort_nodes.nodes.recorder_node",
                 {"output_dir": str(tmp_path), "bag_name": "killed", "topics": ["/imu/centre", "/train/odom"]},
                 ros_env, tmp_path / "recorder.log")
    sim = _start("track_sim.nodes.sim_node", {"duration_s": 120.0, "rate_factor": 2.0, "wait_for_subscribers": 1,
                                                  "wait_timeout_s": 120.0},
                 ros_env, tmp_path / "sim.log")
    try:
        bag = tmp_path / "killed"
        deadline = time.monotonic() + 150  # the first batch takes ~5 s idle, a minute at load 15
        while time.monotonic() < deadline and not any(f.stat().st_size > 200_000 for f in bag.glob("*.mcap")):
            time.sleep(0.2)
        time.sleep(2.0)
        killed_at_ns = time.time_ns()
        rec.send_signal(signal.SIGKILL)
        rec.wait(10)
    finally:
        _stop(sim)
        if rec.poll() is None:
            rec.kill()
    assert not (bag / "metadata.yaml").exists()  # the recorder had no chance to finish the bag
    report = recover_bag(bag)
    assert report.messages > 0, str(report)
    with open_bag(bag) as b:
        msgs = list(b.messages(topics=["/imu/centre"]))
    assert len(msgs) > 100
    last_log_ns = max(m.log_time_ns for m in msgs)
    # at most about one second is lost (writer flush interval 0.5 s, plus process teardown)
    assert killed_at_ns - last_log_ns < 1.5e9, (killed_at_ns - last_log_ns) / 1e9
    stamps = [int.from_bytes(m.data[4:8], "little") * 10**9 + int.from_bytes(m.data[8:12], "little") for m in msgs]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
