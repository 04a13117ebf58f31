"""Static checks run as tests: ruff on the whole tree, mypy on the plain-Python core modules."""

from __future__ import annotations

import subprocess
import sys

from conftest import ROOT

CORE = [
    "src/comfort_nodes/comfort_nodes/weighting",
    "src/comfort_nodes/comfort_nodes/statistics",
    "src/comfort_nodes/comfort_nodes/quality",
    "src/comfort_nodes/comfort_nodes/events",
    "src/comfort_nodes/comfort_nodes/io",
    "src/comfort_nodes/comfort_nodes/diagnosis",
    "src/track_sim/track_sim/track",
    "src/track_sim/track_sim/wheels",
    "src/track_sim/track_sim/vehicle",
    "src/track_sim/track_sim/sensors",
]


def test_ruff_clean() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "ruff", "check", "src", "tests", "benchmarks"],
        cwd=ROOT, capture_output=True, text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_core() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "mypy", "--no-error-summary", *CORE],
        cwd=ROOT, capture_output=True, text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_core_never_imports_rclpy() -> None:
    """Functional core, ROS shell: no core module may import rclpy."""
    offenders = []
    for folder in CORE:
        for path in (ROOT / folder).rglob("*.py"):
            text = path.read_text()
            if "import rclpy" in text or "from rclpy" in text:
                offenders.append(str(path.relative_to(ROOT)))
    assert not offenders, offenders
