"""Short CI version of the fault campaign (benchmarks/bench_faults.py) with real processes over
localhost-only DDS: one recorder SIGKILL and recovery, a stale topic, clock jumps, a short flood.

Oracles: the brief's goals (a killed recorder loses at most the last second; STALE within 2 s of
the last message; windows across a clock jump flagged; bounded memory and counted drops under a
10x flood). The step functions are the benchmark's own (same code, shorter runs).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from conftest import ROOT

sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_faults as bf  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]


def _domain(env: dict[str, str]) -> int:
    return int(env["ROS_DOMAIN_ID"])


def test_recorder_sigkill_bag_recovered(tmp_path: Path, ros_env: dict[str, str]) -> None:
    _, runs = bf.recorder_kills(tmp_path, 1, seed=7, domain=_domain(ros_env))
    r = runs[0]
    assert r["subscribed"], "the recorder never subscribed to the IMU topics"
    assert r["receiving"], "the recorder logged no first message on every IMU topic"
    assert r["recovered"] and r["messages"] > 0, r
    assert r["lost_s"] <= 1.0, r
    assert r["holes"] == 0, r
    assert r["ok"], r


def test_stale_topic_reported(tmp_path: Path, ros_env: dict[str, str]) -> None:
    # stale_timeout_s 1 s, diagnostics every 0.25 s: STALE is due 1.0-1.25 s after the last message
    res = bf.stale_topic(tmp_path, 1.0, domain=_domain(ros_env), pause_at_s=7.0, pause_s=4.0,
                         diagnostics_period_s=0.25)
    assert res["stale_latency_s"] is not None, "no STALE status while the publisher was stopped"
    assert res["stale_latency_s"] <= 2.0, res
    assert res["recovery_latency_s"] is not None and res["recovery_latency_s"] <= 2.0, res


def test_clock_jumps_flagged(tmp_path: Path, ros_env: dict[str, str]) -> None:
    rows, info = bf.clock_jumps(tmp_path, domain=_domain(ros_env))
    by = {r["figure"]: r for r in rows}
    assert info["windows"] > 0, info
    assert by["clock jump: windows across a jump flagged invalid"]["pass"], info
    assert by["clock jump: valid windows spanning a jump"]["pass"], info
    assert by["clock jump: jumps counted in /diagnostics (per topic)"]["pass"], info


def test_short_flood_bounded(tmp_path: Path, ros_env: dict[str, str]) -> None:
    rows, info = bf.flood(tmp_path, 6.0, domain=_domain(ros_env))
    assert info["published"] > 0 and info["received"] > 0.5 * info["published"], info
    assert abs(info["unaccounted"]) <= 0.001 * info["published"], info  # every message received or counted lost
    assert info["rss_growth"] < 0.10, info  # plateau: 2nd half peaks < 10 % above the 1st half
