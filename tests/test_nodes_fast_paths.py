"""The monitor's fast paths equal the definitions they replace (no DDS; ~5 s).

* ``string_cdr`` == ``rclpy.serialization.serialize_message(std_msgs/String)`` byte for byte;
* ``to_record`` == ``_plain(analysis.offline.record(o))`` (the previous definition) on every output
  of a pipeline run with NaN, saturation, a gap and many events, plus dicts with non-finite values;
* ``Health.update``'s vectorised DDS sequence bookkeeping == the per-message loop it replaced.
* ``Health.update``'s fast paths (NaN/saturation, clock jumps/gaps, consecutive sequences) == the
  full per-sample tests.
"""

from __future__ import annotations

import json
import random

import numpy as np


def test_string_cdr_matches_rclpy() -> None:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from comfort_nodes.nodes.conversions import string_cdr

    for text in ["", "a", "ab", "abc", "abcd", "é", '{"x": 1}', "x" * 1001, json.dumps({"k": [1.5, None]})]:
        assert string_cdr(text) == serialize_message(String(data=text))


def test_to_record_equals_the_generic_normalisation() -> None:
    from comfort_nodes.analysis.offline import load_core, record
    from comfort_nodes.nodes import conversions as cv

    make, _ = load_core()
    pipe = make({"fs_hz": 200})
    rng = np.random.default_rng(3)
    n = 200 * 320
    t = 1_000_000_000 + np.arange(n, dtype=np.int64) * 5_000_000
    t[30000:] += 2_000_000_000  # a gap
    acc = 0.4 * rng.standard_normal((n, 3))
    acc[:, 2] += 9.80665
    acc[5000:5100] = np.nan
    acc[9000, 1] = np.inf
    acc[12000:12010, 0] = 400.0  # saturated
    outs: list = []
    for a in range(0, n, 137):
        outs += pipe.push("p1", t[a:a + 137], acc[a:a + 137], kind="P")
    outs += pipe.flush()
    outs.append(pipe.summary())
    outs += [{"x": float("nan"), "y": [1.0, float("inf")], "type": "dictrec"}, {"a": np.float64(-np.inf)}]
    assert {type(o).__name__ for o in outs} >= {"ComfortWindow", "DiscreteEvent", "NmvBlock", "QualityIssue"}
    for o in outs:
        old, new = cv._plain(record(o)), cv.to_record(o)
        assert list(old) == list(new)
        assert json.dumps(old, sort_keys=True) == json.dumps(new, sort_keys=True)
        assert cv.dumps(new) == json.dumps(new, sort_keys=True, allow_nan=False)


def test_sequence_bookkeeping_equals_the_loop() -> None:
    from comfort_nodes.nodes.monitor_node import Health

    def loop(state: list, seqs: list) -> None:  # the previous per-message definition
        for s in seqs:
            if s is None:
                continue
            if state[1] is not None and s > state[1] + 1:
                state[0] += s - state[1] - 1
            state[1] = s if state[1] is None or s > state[1] else state[1]

    rng = random.Random(5)
    for _ in range(1500):
        h, ref, t0 = Health("t"), [0, None], 0
        for _ in range(rng.randint(1, 5)):
            n = rng.randint(1, 30)
            if rng.random() < 0.5:
                base = rng.randint(1, 100)
                seqs = sorted({base + k for k in range(n) if rng.random() > 0.2}) or [base]
            else:
                seqs = [None if rng.random() < 0.05 else rng.randint(1, 60) for _ in range(n)]
            t = np.arange(len(seqs), dtype=np.int64) * 5_000_000 + t0
            t0 = int(t[-1]) + 5_000_000
            h.update(t, np.zeros((len(seqs), 3)), seqs, 150.0, 1.5, 10**9)
            loop(ref, seqs)
            assert (h.lost, h.last_seq) == (ref[0], ref[1]), seqs


def test_health_counts_equal_the_full_tests() -> None:
    """Health.update's one-reduction fast paths (finite and far below saturation; steps inside
    (0, gap]) give the counts of the full per-sample tests they skip."""
    from comfort_nodes.nodes.monitor_node import Health

    def full(state: dict, t: np.ndarray, acc: np.ndarray, sat: float, gap: float, jump: int) -> None:
        finite = np.isfinite(acc)
        state["nan"] += int(np.count_nonzero(~finite.all(axis=1)))
        state["sat"] += int(np.count_nonzero(np.linalg.norm(np.where(finite, acc, 0.0), axis=1) >= sat))
        stamps = t if state["last"] is None else np.concatenate(([state["last"]], t))
        steps = np.diff(stamps)
        state["jumps"] += int(np.count_nonzero((steps <= 0) | (steps > jump)))
        state["gaps"] += int(np.count_nonzero((steps > gap * 5_000_000) & (steps <= jump)))
        state["last"] = int(t[-1])

    rng = np.random.default_rng(11)
    for _ in range(300):
        h = Health("t")
        h.median_step_ns, h.steps = 5_000_000.0, [5_000_000] * 200  # rate known
        ref = {"nan": 0, "sat": 0, "jumps": 0, "gaps": 0, "last": None}
        t0 = 0
        for _ in range(int(rng.integers(1, 6))):
            n = int(rng.integers(1, 40))
            t = t0 + np.cumsum(rng.choice([5_000_000, 5_000_000, 5_000_000, 0, -1, 8_000_000, 2_000_000_000],
                                          size=n, p=[0.7, 0.1, 0.1, 0.03, 0.02, 0.03, 0.02])).astype(np.int64)
            t0 = int(t[-1])
            acc = rng.normal(0.0, 1.0, (n, 3)) * rng.choice([1.0, 60.0, 100.0])
            if rng.random() < 0.2:
                acc[rng.integers(0, n), rng.integers(0, 3)] = rng.choice([np.nan, np.inf, -np.inf])
            h.update(t, acc, [None] * n, 156.9, 1.5, 10**9)
            full(ref, t, acc, 156.9, 1.5, 10**9)
            assert (h.nan, h.saturated, h.clock_jumps, h.gaps) == (ref["nan"], ref["sat"], ref["jumps"], ref["gaps"])


def test_discrete_events_are_published_but_not_kept_as_latest_comfort_values() -> None:
    """A DiscreteEvent goes out on /comfort/events as its JSON (the bytes rclpy would make for a
    std_msgs/String) and does not overwrite the per-position comfort values shown in /diagnostics."""
    from types import SimpleNamespace

    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from comfort_nodes.nodes.monitor_node import ComfortMonitor

    mon = ComfortMonitor.__new__(ComfortMonitor)   # only the state _publish_record touches
    sent: list[bytes] = []
    mon.events_pub = SimpleNamespace(publish=sent.append)
    mon.latest = {"centre": {"cc_y": 0.21}}
    rec = {"type": "DiscreteEvent", "position": "centre", "axis": "y", "value": 0.62, "t_peak_ns": 7}
    text = mon._publish_record(rec)
    assert json.loads(text) == rec
    assert sent == [serialize_message(String(data=text))]
    assert mon.latest == {"centre": {"cc_y": 0.21}}
