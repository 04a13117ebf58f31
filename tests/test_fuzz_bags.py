"""Fuzz: random corruption of an MCAP bag (truncation, bit flips, dropped records, zeroed ranges)
never crashes the analyser and never yields a valid-looking wrong C_C (reference: the intact bag).
CI runs 32 cases; ``benchmarks/bench_analyze.py`` runs >= 1000."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from comfort_nodes.analysis import fuzzing as fz
from comfort_nodes.analysis import testbags as tb


def _bag(path: Path, duration_s: float = 24.0) -> Path:
    return tb.standard_bag(path, duration_s, chunk_size=48 * 1024)


def test_corruptions_detected_or_harmless(tmp_path: Path) -> None:
    good = _bag(tmp_path / "good")
    assert len(fz.top_level_records((good / "good_0.mcap").read_bytes())) > 50
    camp = fz.run_campaign(good, tmp_path / "work", n=32, seed=2026)
    assert camp.counts.get("ok", 0) == 32, [vars(c) for c in camp.failures]
    assert {c.kind for c in camp.cases} == set(fz.KINDS)
    assert sum(c.issues > 0 for c in camp.cases) >= 16  # most corruptions are reported, not silently absorbed


def test_corrupt_is_deterministic() -> None:
    data = bytes(range(256)) * 40
    a = fz.corrupt(data, np.random.default_rng(5), "bitflip")
    b = fz.corrupt(data, np.random.default_rng(5), "bitflip")
    assert a == b and a[0] != data
