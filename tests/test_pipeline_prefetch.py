"""ComfortPipeline prefetch (filtering held samples before their segment completes): the outputs of
every push, their order, ``flush`` and the final summary are bit-identical with and without
prefetching, for random split points and random prefetch points, over streams with filter
restarts (NaN, saturation), time faults (gap, backwards step, duplicate stamp), discrete events,
odometry, and P/A/D channels (N_VA).

Oracle: the same pipeline without prefetch (``repr`` of every output and of the summary, so floats
are compared to the last bit: the split-invariance the pipeline's module docstring claims is
exact, not approximate).
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from comfort_nodes.pipeline import (
    ComfortPipeline,
    ComfortWindow,
    DiscreteEvent,
    PipelineConfig,
    QualityIssue,
)

FS = 200.0
T_NS = 5_000_000
CFG = PipelineConfig(fs_hz=FS, block_windows=2, settle_s=1.0)


def _stream(seconds: float, seed: int, faults: bool = True) -> tuple[np.ndarray, np.ndarray]:
    n = int(FS * seconds)
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    t = 1_700_000_000_000_000_000 + k * T_NS
    acc = 0.15 * rng.standard_normal((n, 3))
    acc[:, 1] += 0.55 * np.sin(2 * np.pi * 0.7 * k / FS)  # lateral runs beyond 0.45 m/s²: events
    acc[:, 2] += 9.80665
    if faults:
        acc[int(FS * 6.3):int(FS * 6.3) + 5, 0] = np.nan  # restart after a non-finite run
        acc[int(FS * 9.1):int(FS * 9.1) + 2, 2] = 400.0  # saturation
        acc[int(FS * 11.5) - 30:int(FS * 11.5) + 30, 1] += 1.2  # an event open across the gap below
        t = t + np.where(k >= int(FS * 11.5), 37_000_000, 0)  # gap (off the hop grid)
        t = t + np.where(k >= int(FS * 17.27), -3_000_000_000, 0)  # backwards step
        t[int(FS * 21.4)] = t[int(FS * 21.4) - 1]  # duplicate stamp
    return t.astype(np.int64), acc


def _drive(streams: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]], cuts: list[int],
           prefetch: list[int] | None, mode: str) -> tuple[list[str], str]:
    """Push the streams interleaved in blocks of ``cuts`` (cycled) samples; with ``prefetch``, the
    block numbers after which held samples are filtered early (``mode``: "call" = prefetch() of
    that channel, "all" = prefetch() of every channel, "push" = that push with hold=False).
    Returns the repr of every push's outputs (one string per push) and of flush + summary."""
    pipe = ComfortPipeline(CFG)
    pos = {key: 0 for key in streams}
    per_push: list[str] = []
    j = 0
    odo_t = -(2**62)
    while any(pos[k] < streams[k][0].shape[0] for k in streams):
        for key, (t, acc) in streams.items():
            i = pos[key]
            if i >= t.shape[0]:
                continue
            c = cuts[j % len(cuts)]
            early = prefetch is not None and j in prefetch
            hold = not (early and mode == "push")
            out = pipe.push(key[0], t[i:i + c], acc[i:i + c], kind=key[1], hold=hold)
            per_push.append(repr(out))
            if early and mode == "call":
                pipe.prefetch(key[0], key[1])
            elif early and mode == "all":
                pipe.prefetch()
            pos[key] = i + c
            j += 1
            if key[1] == "P" and t[i] > odo_t + 2_500_000_000:
                # sparse odometry between pushes, accelerating: an event's chainage is extrapolated
                # from the odometry received before its release, so an early release would show
                odo_t = int(t[i])
                pipe.push_odometry(np.array([odo_t]), np.array([0.4 * (i / FS) ** 2]))
    final = repr(pipe.flush()) + repr(pipe.summary())
    return per_push, final


def _check(streams: dict[tuple[str, str], tuple[np.ndarray, np.ndarray]], cuts: list[int], prefetch: list[int],
           mode: str) -> list[str]:
    ref, ref_final = _drive(streams, cuts, None, mode)
    got, got_final = _drive(streams, cuts, prefetch, mode)
    assert len(got) == len(ref)
    for k, (a, b) in enumerate(zip(got, ref, strict=True)):
        assert a == b, f"push {k} differs with prefetch"
    assert got_final == ref_final
    return ref


def test_prefetch_every_push_identical_one_stream() -> None:
    """hold=False on every push (the most prefetching possible), blocks of 1..37 samples."""
    streams = {("centre", "P"): _stream(26, seed=1)}
    cuts = [1, 7, 2, 37, 13, 5, 24, 3]
    ref = _check(streams, cuts, list(range(10_000)), "push")
    outs = "".join(ref)
    for cls in (ComfortWindow, QualityIssue, DiscreteEvent):
        assert cls.__name__ in outs


def test_prefetch_then_push_processes_only_the_new_samples() -> None:
    """After prefetch() nothing is held; the next (segment-completing) push filters its own samples."""
    t, acc = _stream(8, seed=2, faults=False)
    pipe = ComfortPipeline(CFG)
    assert pipe.push("c", t[:190], acc[:190]) == []
    assert pipe.held_samples("c") == 190
    assert pipe.prefetch("c") == 190
    assert pipe.held_samples("c") == 0
    assert pipe.prefetch("c") == 0
    ref = ComfortPipeline(CFG)
    assert ref.push("c", t[:190], acc[:190]) == []
    a, b = pipe.push("c", t[190:1000], acc[190:1000]), ref.push("c", t[190:1000], acc[190:1000])
    assert repr(a) == repr(b) and any(isinstance(o, ComfortWindow) for o in a)
    assert pipe.held_samples("c") == 0
    assert pipe.push("unknown-never-pushed", t[:0], acc[:0]) == []
    assert pipe.prefetch("nobody") == 0


def test_prefetch_with_fault_inside_the_prefetched_samples() -> None:
    """A gap inside prefetched samples cuts a segment and windows early; those outputs still come
    from the push that returns them without prefetch (not earlier, not later)."""
    t, acc = _stream(24, seed=3)
    gap = int(FS * 11.5)
    streams = {("c", "P"): (t, acc)}
    cuts = [gap - 3, 2, 5, 190, 200, 1, 400]
    for p in ([1], [1, 2], [0, 1, 2, 3]):
        ref = _check(streams, cuts, p, "call")
    assert any("QualityIssue" in r for r in ref)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cuts=st.lists(st.integers(1, 420), min_size=1, max_size=25),
       prefetch=st.sets(st.integers(0, 400), max_size=200),
       mode=st.sampled_from(["call", "all", "push"]))
def test_random_splits_and_prefetch_points_identical(cuts: list[int], prefetch: set[int], mode: str) -> None:
    """Random split points and prefetch points over P, A and D channels of one position plus a
    second floor position, interleaved (N_VA, events, every fault kind)."""
    streams = {("seat1", "P"): _stream(24, seed=4), ("seat1", "A"): _stream(24, seed=5, faults=False),
               ("seat1", "D"): _stream(24, seed=6, faults=False), ("rear", "P"): _stream(24, seed=7)}
    ref = _check(streams, cuts, sorted(prefetch), mode)
    assert "NvaBlock" in "".join(ref)
