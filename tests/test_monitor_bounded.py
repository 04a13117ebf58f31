"""The monitor's input side stays bounded when messages arrive faster than it takes them
(docs/notes/reliability.md, session 6: draining a queue "until empty" grew the pending list without
limit under a slowed monitor, and the largest batch ever taken set the Python heap's high-water mark).

No DDS: the ComfortMonitor is driven with stand-in node / subscription objects whose queues hold
real ``sensor_msgs/Imu`` CDR (track_sim's encoder, checked against rclpy in test_nodes_conversions).
Oracles: the cap itself (a structure's size, not a timing), and the outputs of the same stream taken
in one go, which the bounded take must reproduce exactly (the pipeline is split-invariant).
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np
import pytest

FS_HZ = 200.0
STEP_NS = 5_000_000


def _messages(n: int, t0_ns: int = 10**18) -> list[bytes]:
    from track_sim.nodes.imu_msgs import encode_imu_batch

    rng = np.random.default_rng(2631)
    t = t0_ns + np.arange(n, dtype=np.int64) * STEP_NS
    acc = rng.normal(0.0, 0.3, (n, 3))
    acc[:, 2] += 9.80665
    return [bytes(row) for row in encode_imu_batch("imu_centre", t, acc)]


class _Handle:
    def __init__(self, source: Any) -> None:
        self.source = source
        self.taken = 0

    def __enter__(self) -> _Handle:
        return self

    def __exit__(self, *_: Any) -> None: ...

    def take_message(self, *_: Any) -> tuple[bytes, dict[str, Any]] | None:
        raw = self.source()
        if raw is None:
            return None
        self.taken += 1
        return raw, {"publication_sequence_number": self.taken, "received_timestamp": 0, "source_timestamp": 0}


class _Sub:
    def __init__(self, source: Any) -> None:
        self.handle = _Handle(source)


class _Pub:
    def __init__(self) -> None:
        self.n = 0

    def publish(self, _msg: Any) -> None:
        self.n += 1


class _Node:
    class _Log:
        def info(self, *_: Any) -> None: ...
        def warning(self, *_: Any) -> None: ...
        def error(self, *_: Any) -> None: ...

    def __init__(self, source: Any) -> None:
        self.source = source
        self.subs: list[_Sub] = []

    def get_logger(self) -> Any:
        return self._Log()

    def create_publisher(self, *_: Any, **__: Any) -> _Pub:
        return _Pub()

    def create_subscription(self, *_: Any, **__: Any) -> _Sub:
        sub = _Sub(self.source)
        self.subs.append(sub)
        return sub

    def get_topic_names_and_types(self) -> list[Any]:
        return []


def _monitor(source: Any, **params: Any) -> Any:
    from comfort_nodes.nodes.monitor_node import PARAMS, ComfortMonitor
    from comfort_nodes.nodes.params import defaults

    p = defaults(PARAMS)
    p.update({"topics": ["/imu/centre"], "odom_topic": "", "summary_period_s": 0.0, "prefetch": False, **params})
    node = _Node(source)
    return ComfortMonitor(node, p, node)


def test_endless_queue_poll_returns_with_a_bounded_batch() -> None:
    """A queue that never runs dry (input faster than the take): each poll takes at most
    MAX_TAKE_PER_POLL messages and says more are queued; nothing piles up in the node."""
    from comfort_nodes.nodes import monitor_node as mn

    msgs = _messages(4000)
    i = {"n": 0}

    def endless() -> bytes:
        i["n"] += 1
        return msgs[i["n"] % len(msgs)]

    mon = _monitor(endless)
    for _ in range(5):
        assert mon.poll() == mn.MAX_TAKE_PER_POLL
        assert mon.more_queued
        assert sum(len(v) for v in mon.pending.values()) <= mn.MAX_TAKE_PER_POLL
    assert mon.take_max == mn.MAX_TAKE_PER_POLL and mon.take_capped == 5
    assert mon.health["/imu/centre"].received == 5 * mn.MAX_TAKE_PER_POLL - len(mon.pending["/imu/centre"])


def _drain(n_msgs: int, cap: int, monkeypatch: pytest.MonkeyPatch) -> tuple[Any, list[dict[str, Any]], int]:
    from comfort_nodes.nodes import monitor_node as mn

    monkeypatch.setattr(mn, "MAX_TAKE_PER_POLL", cap)
    queue = deque(_messages(n_msgs))
    mon = _monitor(lambda: queue.popleft() if queue else None)
    recs: list[dict[str, Any]] = []
    real_emit = mon.emit

    def emit(batch: list[dict[str, Any]], position: str, published: Any = None, write: bool = True) -> None:
        recs.extend(batch)
        real_emit(batch, position, published, write)

    mon.emit = emit
    polls = 0
    most_pending = 0
    while mon.poll():
        polls += 1
        most_pending = max(most_pending, sum(len(v) for v in mon.pending.values()))
        assert most_pending <= cap
    mon.close()
    return mon, recs, polls


def test_capped_take_gives_the_outputs_of_one_big_take(monkeypatch: pytest.MonkeyPatch) -> None:
    """12 000 queued messages (60 s at 200 Hz, 56 C_C windows) taken 2048 at a time give exactly the
    records (every value) of taking them in one go, and every message is counted once. (Only the
    interleaving differs: windows are published at once, events at the end of their poll.)"""
    from comfort_nodes.nodes.conversions import dumps

    n = 12_000
    big, recs_big, polls_big = _drain(n, 10**9, monkeypatch)
    capped, recs_capped, polls_capped = _drain(n, 2048, monkeypatch)
    assert polls_big == 1 and polls_capped == -(-n // 2048)
    assert capped.take_max == 2048 and big.take_max == n
    assert capped.health["/imu/centre"].received == big.health["/imu/centre"].received == n
    assert capped.health["/imu/centre"].lost == 0
    windows = [r for r in recs_capped if r.get("type") == "ComfortWindow"]
    assert len(windows) >= 50
    assert [r for r in recs_capped if r.get("type") == "ComfortWindow"] == \
        [r for r in recs_big if r.get("type") == "ComfortWindow"]
    assert sorted(map(dumps, recs_capped)) == sorted(map(dumps, recs_big))
